#pragma once
// Colours are sRGB components in [0, 1]; blending happens in sRGB like every
// plotting library does, so colours match what people pick in other tools.

#include <cstdint>

namespace imr::plots {

struct Rgb {
  float r = 0, g = 0, b = 0;
};

struct Color {
  float r = 0, g = 0, b = 0, a = 1;

  constexpr Color() = default;
  constexpr Color(float red, float green, float blue, float alpha = 1)
      : r(red), g(green), b(blue), a(alpha) {}
  constexpr Color(Rgb rgb, float alpha = 1) : r(rgb.r), g(rgb.g), b(rgb.b), a(alpha) {}

  static constexpr Color from_hex(std::uint32_t rrggbb, float alpha = 1) {
    return {((rrggbb >> 16) & 0xff) / 255.0f, ((rrggbb >> 8) & 0xff) / 255.0f,
            (rrggbb & 0xff) / 255.0f, alpha};
  }
  constexpr Color with_alpha(float alpha) const { return {r, g, b, alpha}; }
};

namespace colors {
inline constexpr Color black{0, 0, 0};
inline constexpr Color white{1, 1, 1};
inline constexpr Color text{0.1f, 0.1f, 0.1f};
inline constexpr Color muted_text{0.35f, 0.35f, 0.35f};
inline constexpr Color axis{0.15f, 0.15f, 0.15f};
inline constexpr Color grid{0.88f, 0.88f, 0.88f};
inline constexpr Color missing{0.86f, 0.86f, 0.86f};     // NaN cells
inline constexpr Color infeasible{0.58f, 0.58f, 0.58f};  // categorical "infeasible" class
}  // namespace colors

}  // namespace imr::plots
