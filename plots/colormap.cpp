#include "plots/colormap.h"

#include <algorithm>
#include <cmath>

namespace imr::plots {

Colormap::Colormap(const std::array<Rgb, 256>& table, bool reversed) : table_(table) {
  if (reversed) std::reverse(table_.begin(), table_.end());
}

const Colormap& Colormap::viridis() {
  static const Colormap map(detail::viridis_table, false);
  return map;
}

const Colormap& Colormap::cividis() {
  static const Colormap map(detail::cividis_table, false);
  return map;
}

const Colormap& Colormap::diverging() {
  // Reversed so that negative (stable) is blue and positive (unstable) red.
  static const Colormap map(detail::rdbu_table, true);
  return map;
}

Rgb Colormap::at(double t) const {
  if (!(t >= 0)) t = 0;  // also catches NaN
  if (t > 1) t = 1;
  const double position = t * (table_.size() - 1);
  const std::size_t below = std::min<std::size_t>(static_cast<std::size_t>(position), table_.size() - 2);
  const float f = static_cast<float>(position - below);
  const Rgb& a = table_[below];
  const Rgb& b = table_[below + 1];
  return {a.r + (b.r - a.r) * f, a.g + (b.g - a.g) * f, a.b + (b.b - a.b) * f};
}

Color categorical_color(std::size_t index) {
  // Okabe & Ito (2008), ordered so the first few are the most distinct.
  static constexpr std::array<std::uint32_t, 8> palette = {
      0x0072B2, 0xE69F00, 0x009E73, 0xCC79A7, 0x56B4E9, 0xD55E00, 0xF0E442, 0x000000};
  return Color::from_hex(palette[index % palette.size()]);
}

}  // namespace imr::plots
