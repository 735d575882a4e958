#pragma once
// Layout helpers shared by the figures: sizes in logical pixels, text that
// is recorded in the layout, axes with ticks, legends.

#include <string>
#include <string_view>
#include <vector>

#include "plots/canvas.h"
#include "plots/figure.h"
#include "plots/ticks.h"

namespace imr::plots::detail {

// Font sizes and lengths in logical pixels, before ImageOptions::scale.
struct Sizes {
  static constexpr double title = 21;
  static constexpr double subtitle = 14.5;
  static constexpr double panel_title = 15.5;
  static constexpr double axis_label = 15.5;
  static constexpr double tick_label = 13;
  static constexpr double legend = 13.5;
  static constexpr double padding = 18;
  static constexpr double tick_length = 5;
  static constexpr double gap = 6;
};

class FigureDrawer {
 public:
  FigureDrawer(Canvas& canvas, FigureLayout& layout, double scale)
      : canvas_(canvas), layout_(layout), scale_(scale) {}

  Canvas& canvas() { return canvas_; }
  FigureLayout& layout() { return layout_; }
  double px(double logical) const { return logical * scale_; }
  // A line thickness that stays a whole number of pixels, for crisp frames.
  double crisp(double logical) const;

  Rect text(std::string_view markup, double logical_size, Color color, const TextPlacement& place);
  Rect measure(std::string_view markup, double logical_size,
               const TextPlacement& place = {});
  double text_width(std::string_view markup, double logical_size);
  double text_height(std::string_view markup, double logical_size);

  Stroke stroke(const LineStyle& style) const;
  // Draws a polyline (in pixels) in a style, halo first.
  void draw_line(const std::vector<Point>& points, const LineStyle& style);

  // Frame, outward ticks and their labels. Tick values outside the mapping's
  // range are skipped.
  void draw_frame(const Rect& area);
  void draw_x_ticks(const PlotArea& area, const Ticks& ticks, bool labels);
  void draw_y_ticks(const PlotArea& area, const Ticks& ticks, bool labels);
  void draw_grid_lines(const PlotArea& area, const Ticks& x_ticks, const Ticks& y_ticks);
  double max_tick_label_width(const Ticks& ticks);

  // Title and subtitle (one line per '\n') from the top-left; returns the y
  // below them. A line wider than max_width (pixels; <= 0: any) is broken.
  double draw_header(const std::string& title, const std::string& subtitle, double left, double top,
                     double max_width = 0);
  double header_height(const std::string& title, const std::string& subtitle, double max_width = 0);
  std::vector<std::string> header_lines(std::string_view markup, double logical_size, double max_width);

  struct LegendEntry {
    std::string label;
    LineStyle line;
    bool is_marker = false;
    MarkerShape marker = MarkerShape::circle;
    Color marker_color = colors::black;
  };
  // A row (wrapping when needed) of legend entries centred on centre_x from top.
  double legend_row_height(const std::vector<LegendEntry>& entries, double max_width);
  void draw_legend_row(const std::vector<LegendEntry>& entries, double centre_x, double top,
                       double max_width);
  // A column of entries from the top-left corner; returns its width.
  double legend_column_width(const std::vector<LegendEntry>& entries);
  void draw_legend_column(const std::vector<LegendEntry>& entries, double left, double top);

 private:
  double entry_width(const LegendEntry& entry);
  void draw_entry_sample(const LegendEntry& entry, double left, double centre_y);

  Canvas& canvas_;
  FigureLayout& layout_;
  double scale_;
};

// Cell edges for centres: midpoints between neighbours, and the first and
// last centre at the ends (nothing painted beyond the grid; one centre gets
// a cell of its own around it). Throws PlotError unless centres strictly increase.
std::vector<double> cell_edges(const std::vector<double>& centres, const char* axis_name);

// A data range padded a little and widened to nice steps, unless the axis
// fixes either end. Non-finite low means "no data": [0, 1].
void data_range(double& low, double& high, double requested_min, double requested_max, int ticks);

// Ticks for an axis of a given pixel length, about one per spacing pixels.
Ticks ticks_for(double min, double max, double length_pixels, double spacing_pixels);

}  // namespace imr::plots::detail
