#pragma once
// Drawing primitives in pixel space on a GL framebuffer. A Canvas is one
// frame: get it from Renderer::canvas(), draw, then finish() to read the
// pixels back. Figures are built from these; tests use them directly.

#include <span>
#include <string_view>
#include <vector>

#include "plots/color.h"
#include "plots/geometry.h"
#include "plots/image.h"

namespace imr::plots {

class Font;
namespace detail {
struct GpuState;
}

enum class HorizontalAlign { left, centre, right };
enum class VerticalAlign { top, middle, baseline, bottom };
// vertical_up reads from bottom to top, tops of the letters to the left, as
// y-axis labels do.
enum class TextDirection { horizontal, vertical_up };
enum class MarkerShape { circle, square, diamond, triangle };

struct Stroke {
  Color color = colors::black;
  double width = 1.5;     // pixels
  double dash_on = 0;     // pixels; 0 means a solid line
  double dash_off = 0;
};

struct TextPlacement {
  Point anchor;
  HorizontalAlign horizontal = HorizontalAlign::left;
  VerticalAlign vertical = VerticalAlign::baseline;
  TextDirection direction = TextDirection::horizontal;
};

struct ColoredRect {
  Rect rect;
  Color color;
};

class Canvas {
 public:
  Canvas(detail::GpuState& gpu, Font& font, int width, int height, Color background);
  Canvas(Canvas&&) noexcept;
  ~Canvas();

  int width() const { return width_; }
  int height() const { return height_; }

  // Everything drawn afterwards is clipped to this rectangle (until cleared).
  void set_clip(const Rect& clip);
  void clear_clip();

  void fill_rect(const Rect& rect, Color color);
  // Many rectangles in one draw call (heatmap cells, colour bar strips).
  void fill_rects(std::span<const ColoredRect> rects);
  // A convex polygon, as a triangle fan.
  void fill_convex_polygon(std::span<const Point> corners, Color color);

  // Anti-aliased polyline with round joins and caps, each pixel covered once
  // however many segments pass through it. Non-finite points break the line.
  void stroke_polyline(std::span<const Point> points, const Stroke& stroke);
  void stroke_rect(const Rect& rect, const Stroke& stroke);

  void markers(std::span<const Point> centres, std::span<const Color> fills, double radius,
               MarkerShape shape, Color edge, double edge_width);

  // Draws text (see text.h for the markup) and returns the box it occupies:
  // the full line height and every glyph's ink lie inside it.
  Rect text(std::string_view markup, double pixel_size, Color color, const TextPlacement& place);
  // The box text() would return, without drawing.
  Rect measure_text(std::string_view markup, double pixel_size, const TextPlacement& place);

  // Resolves multisampling and reads the frame back, top row first.
  Image finish();

 private:
  Rect active_clip() const;

  detail::GpuState* gpu_;
  Font* font_;
  int width_, height_;
  bool has_clip_ = false;
  Rect clip_;
};

}  // namespace imr::plots
