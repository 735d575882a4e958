#pragma once
// Pixel-space geometry: x to the right, y downwards, origin at the image's
// top-left corner, as in the PNG.

#include <algorithm>

namespace imr::plots {

struct Point {
  double x = 0, y = 0;
};

struct Rect {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // x0 <= x1, y0 <= y1

  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  Point centre() const { return {(x0 + x1) / 2, (y0 + y1) / 2}; }
  bool contains(Point p) const { return p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1; }
  Rect inflated(double by) const { return {x0 - by, y0 - by, x1 + by, y1 + by}; }
  Rect intersected(const Rect& other) const {
    return {std::max(x0, other.x0), std::max(y0, other.y0), std::min(x1, other.x1),
            std::min(y1, other.y1)};
  }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
};

}  // namespace imr::plots
