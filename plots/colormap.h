#pragma once
// Colour maps. viridis and cividis are perceptually uniform and readable in
// greyscale and by colour-blind readers (cividis especially); the diverging
// map is ColorBrewer's RdBu reversed, blue below zero and red above, centred
// on zero; the categorical palette is Okabe and Ito's colour-blind-safe set.

#include <array>
#include <cstddef>
#include <span>

#include "plots/color.h"

namespace imr::plots {

namespace detail {
extern const std::array<Rgb, 256> viridis_table;
extern const std::array<Rgb, 256> cividis_table;
extern const std::array<Rgb, 256> rdbu_table;  // red (low) to blue (high), as ColorBrewer lists it
}  // namespace detail

class Colormap {
 public:
  static const Colormap& viridis();
  static const Colormap& cividis();
  static const Colormap& diverging();

  // t in [0, 1] (clamped), interpolated linearly between the 256 entries.
  Rgb at(double t) const;
  std::span<const Rgb, 256> table() const { return table_; }

 private:
  explicit Colormap(const std::array<Rgb, 256>& table, bool reversed);
  std::array<Rgb, 256> table_;
};

// The i-th colour of the categorical palette (cycles after 8).
Color categorical_color(std::size_t index);

}  // namespace imr::plots
