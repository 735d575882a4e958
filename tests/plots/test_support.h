#pragma once
// Helpers for looking at rendered pixels.

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "plots/color.h"
#include "plots/geometry.h"
#include "plots/image.h"

namespace imr::plots::testing {

inline Rgba8 to_rgba8(Color c) {
  const auto channel = [](float v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255)); };
  return {channel(c.r), channel(c.g), channel(c.b), 255};
}

inline int max_channel_difference(Rgba8 a, Rgba8 b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

inline bool is_ink(Rgba8 p) { return p.r < 160 && p.g < 160 && p.b < 160; }
inline bool is_white(Rgba8 p) { return p.r == 255 && p.g == 255 && p.b == 255; }

// Dark pixels in [x0, x1) x [y0, y1), clipped to the image.
inline int count_ink(const Image& image, const Rect& r) {
  int count = 0;
  for (int y = std::max(0, int(std::floor(r.y0))); y < std::min(image.height, int(std::ceil(r.y1))); ++y)
    for (int x = std::max(0, int(std::floor(r.x0))); x < std::min(image.width, int(std::ceil(r.x1))); ++x)
      count += is_ink(image.pixel(x, y));
  return count;
}

inline Rgba8 pixel_at(const Image& image, Point p) {
  return image.pixel(static_cast<int>(std::floor(p.x)), static_cast<int>(std::floor(p.y)));
}

// Sets an environment variable for one scope and restores it afterwards.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) had_value_ = true, old_value_ = old;
    if (value)
      ::setenv(name, value, 1);
    else
      ::unsetenv(name);
  }
  ~ScopedEnvironment() {
    if (had_value_)
      ::setenv(name_.c_str(), old_value_.c_str(), 1);
    else
      ::unsetenv(name_.c_str());
  }

 private:
  std::string name_;
  bool had_value_ = false;
  std::string old_value_;
};

inline std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("imrobust_plots_" + std::to_string(::getpid()) + "_" + name);
}

}  // namespace imr::plots::testing
