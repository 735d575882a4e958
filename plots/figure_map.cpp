// Maps: heatmap cells at their true positions, contours and polylines on
// top, a colour bar (or a class legend), and several panels on one scale.

#include <algorithm>
#include <cmath>
#include <map>

#include "plots/axes.h"
#include "plots/colormap.h"
#include "plots/contour.h"
#include "plots/error.h"
#include "plots/renderer.h"

namespace imr::plots {

using detail::FigureDrawer;
using detail::Sizes;

Color color_for_value(const ColorScale& scale, double min, double max, double value) {
  if (!std::isfinite(value)) return colors::missing;
  switch (scale.kind) {
    case ColormapKind::categorical: {
      const double k = std::round(value);
      if (k < 0 || k >= static_cast<double>(scale.categories.size())) return colors::missing;
      const Category& c = scale.categories[static_cast<std::size_t>(k)];
      if (c.infeasible) return colors::infeasible;
      return c.color ? *c.color : categorical_color(static_cast<std::size_t>(k));
    }
    case ColormapKind::viridis:
    case ColormapKind::cividis:
    case ColormapKind::diverging: {
      const Colormap& map = scale.kind == ColormapKind::viridis   ? Colormap::viridis()
                            : scale.kind == ColormapKind::cividis ? Colormap::cividis()
                                                                  : Colormap::diverging();
      return Color(map.at((value - min) / (max - min)));
    }
  }
  return colors::missing;
}

namespace {

struct Limits {
  double min = auto_limit, max = auto_limit;
};

Limits resolve_color_limits(const ColorScale& scale, const std::vector<MapPanel>& panels) {
  if (scale.kind == ColormapKind::categorical)
    return {0, std::max(1.0, static_cast<double>(scale.categories.size()) - 1)};
  double low = std::numeric_limits<double>::infinity(), high = -low;
  for (const MapPanel& panel : panels)
    for (double v : panel.field.values)
      if (std::isfinite(v)) low = std::min(low, v), high = std::max(high, v);
  if (!std::isfinite(low)) low = 0, high = 1;  // nothing but missing cells
  if (std::isfinite(scale.min)) low = scale.min;
  if (std::isfinite(scale.max)) high = scale.max;
  if (scale.kind == ColormapKind::diverging) {
    // Symmetric, so white sits exactly on zero.
    const double extent = std::max(std::abs(low), std::abs(high));
    low = -extent, high = extent;
  }
  if (!(high > low)) {
    const double pad = low == 0 ? 1 : std::abs(low) * 0.05;
    low -= pad, high += pad;
  }
  return {low, high};
}

void check_field(const GridField& field, std::size_t index) {
  if (field.values.size() != field.x.size() * field.y.size())
    throw PlotError("map panel " + std::to_string(index) + ": " + std::to_string(field.values.size()) +
                    " values for a " + std::to_string(field.x.size()) + "x" +
                    std::to_string(field.y.size()) + " grid");
}

std::vector<Point> to_pixels(const PlotArea& area, const std::vector<double>& x,
                             const std::vector<double>& y) {
  if (x.size() != y.size()) throw PlotError("polyline: x and y differ in length");
  std::vector<Point> points(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) points[i] = area.to_pixel(x[i], y[i]);
  return points;
}

}  // namespace

RenderedFigure Renderer::render(const MapFigure& figure, const ImageOptions& options) {
  if (figure.panels.empty()) throw PlotError("map figure has no panels");
  for (std::size_t i = 0; i < figure.panels.size(); ++i) check_field(figure.panels[i].field, i);
  if (figure.color_scale.kind == ColormapKind::categorical && figure.color_scale.categories.empty())
    throw PlotError("categorical map needs ColorScale::categories");

  const int panel_count = static_cast<int>(figure.panels.size());
  if (figure.columns < 0) throw PlotError("map figure: columns must be >= 0 (0: one row)");
  const int columns = figure.columns == 0 ? panel_count : std::min(figure.columns, panel_count);
  const int rows = (panel_count + columns - 1) / columns;
  const double scale = options.scale > 0 ? options.scale : 1;
  const int logical_width = options.width > 0 ? options.width : (panel_count == 1 ? 980 : 150 + 440 * columns);
  const int logical_height = options.height > 0 ? options.height : (panel_count == 1 ? 700 : 620 + 520 * (rows - 1));
  const int width = static_cast<int>(std::lround(logical_width * scale));
  const int height = static_cast<int>(std::lround(logical_height * scale));

  RenderedFigure result;
  Canvas canvas = this->canvas(width, height, colors::white);
  FigureDrawer d(canvas, result.layout, scale);
  const ColorScale& color_scale = figure.color_scale;
  const Limits color_limits = resolve_color_limits(color_scale, figure.panels);
  result.layout.color_min = color_limits.min;
  result.layout.color_max = color_limits.max;

  // Data extent: every panel's cells, unless the axes say otherwise.
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
  double y_min = x_min, y_max = -x_min;
  std::vector<std::vector<double>> x_edges, y_edges;
  bool any_missing = false;
  for (const MapPanel& panel : figure.panels) {
    x_edges.push_back(detail::cell_edges(panel.field.x, "x"));
    y_edges.push_back(detail::cell_edges(panel.field.y, "y"));
    x_min = std::min(x_min, x_edges.back().front()), x_max = std::max(x_max, x_edges.back().back());
    y_min = std::min(y_min, y_edges.back().front()), y_max = std::max(y_max, y_edges.back().back());
    for (double v : panel.field.values) any_missing |= !std::isfinite(v);
  }
  if (std::isfinite(figure.x_axis.min)) x_min = figure.x_axis.min;
  if (std::isfinite(figure.x_axis.max)) x_max = figure.x_axis.max;
  if (std::isfinite(figure.y_axis.min)) y_min = figure.y_axis.min;
  if (std::isfinite(figure.y_axis.max)) y_max = figure.y_axis.max;
  if (!(x_max > x_min) || !(y_max > y_min)) throw PlotError("map axis limits are empty");

  // Legend entries for overlays, once per label across panels.
  std::vector<FigureDrawer::LegendEntry> legend;
  {
    std::map<std::string, bool> seen;
    for (const MapPanel& panel : figure.panels) {
      for (const ContourOverlay& c : panel.contours)
        if (!c.label.empty() && !seen[c.label]) seen[c.label] = true, legend.push_back({c.label, c.style});
      for (const PolylineOverlay& l : panel.lines)
        if (!l.label.empty() && !seen[l.label]) seen[l.label] = true, legend.push_back({l.label, l.style});
    }
  }
  std::vector<FigureDrawer::LegendEntry> class_legend;
  if (color_scale.kind == ColormapKind::categorical) {
    for (std::size_t k = 0; k < color_scale.categories.size(); ++k)
      class_legend.push_back({color_scale.categories[k].label, {}, true, MarkerShape::square,
                              color_for_value(color_scale, 0, 1, static_cast<double>(k))});
    if (any_missing) class_legend.push_back({color_scale.missing, {}, true, MarkerShape::square, colors::missing});
  } else if (any_missing) {
    legend.push_back({color_scale.missing, {}, true, MarkerShape::square, colors::missing});
  }

  // ---- Layout, outside in. ----
  const double pad = d.px(Sizes::padding);
  const double frame = d.crisp(1);
  const double tick = d.px(Sizes::tick_length);
  const double tick_label_height = d.text_height("0", Sizes::tick_label);
  const bool has_panel_titles =
      std::any_of(figure.panels.begin(), figure.panels.end(), [](const MapPanel& p) { return !p.title.empty(); });

  const double title_band = has_panel_titles ? d.text_height("Ag", Sizes::panel_title) + d.px(6) : 0;
  const double top = pad + d.header_height(figure.title, figure.subtitle, width - 2 * pad) + d.px(14) + title_band;

  Ticks bar_ticks;
  double right_column = 0;
  const double bar_width = d.px(18);
  if (color_scale.kind == ColormapKind::categorical) {
    right_column = d.px(18) + std::max(d.legend_column_width(class_legend),
                                       color_scale.label.empty() ? 0.0 : d.text_width(color_scale.label, Sizes::legend));
  } else {
    bar_ticks = detail::ticks_for(color_limits.min, color_limits.max, height * 0.6, d.px(60));
    right_column = d.px(20) + bar_width + frame + tick + d.px(3) + d.max_tick_label_width(bar_ticks) +
                   (color_scale.label.empty() ? 0 : d.px(10) + d.text_height(color_scale.label, Sizes::axis_label));
  }

  const double x_label_height = figure.x_axis.label.empty() ? 0 : d.text_height(figure.x_axis.label, Sizes::axis_label);
  const double y_label_height = figure.y_axis.label.empty() ? 0 : d.text_height(figure.y_axis.label, Sizes::axis_label);
  const double span_estimate = width - 2 * pad - right_column - d.px(80);
  const double legend_height = legend.empty() ? 0 : d.px(12) + d.legend_row_height(legend, span_estimate);
  // Below each row of panels: its tick labels and x label; above the next
  // row: a gap and that row's panel titles.
  const double below_band = (x_label_height > 0 ? x_label_height + d.px(6) : 0) + tick_label_height + d.px(2) + tick + frame;
  const double row_step_extra = below_band + d.px(18) + title_band;
  const double bottom = height - pad - legend_height - below_band;
  const double panel_height = (bottom - top - row_step_extra * (rows - 1)) / rows;
  if (panel_height < d.px(60)) throw PlotError("map image is too small for its labels");

  const Ticks y_ticks = detail::ticks_for(y_min, y_max, panel_height, d.px(55));
  const double left = pad + (y_label_height > 0 ? y_label_height + d.px(10) : 0) + d.max_tick_label_width(y_ticks) +
                      d.px(3) + tick + frame;
  const double right = width - pad - right_column;
  // The panels end at their grids' ends, where ticks often fall: the gap
  // between two panels holds half of each one's end label (the widest).
  double panel_gap = d.px(26);
  if (columns > 1) {
    const double estimate = (right - left - panel_gap * (columns - 1)) / columns;
    panel_gap = std::max(panel_gap, d.max_tick_label_width(detail::ticks_for(x_min, x_max, estimate, d.px(85))) + d.px(10));
  }
  const double panel_width = (right - left - panel_gap * (columns - 1)) / columns;
  if (panel_width < d.px(60)) throw PlotError("map image is too narrow for its panels");
  const Ticks x_ticks = detail::ticks_for(x_min, x_max, panel_width, d.px(85));

  // ---- Drawing. ----
  d.draw_header(figure.title, figure.subtitle, pad, pad, width - 2 * pad);

  for (int p = 0; p < panel_count; ++p) {
    const MapPanel& panel = figure.panels[static_cast<std::size_t>(p)];
    const int column = p % columns, row = p / columns;
    const double row_top = top + row * (panel_height + row_step_extra);
    PlotArea area;
    area.rect = {std::round(left + column * (panel_width + panel_gap)), std::round(row_top),
                 std::round(left + column * (panel_width + panel_gap) + panel_width), std::round(row_top + panel_height)};
    area.x = {x_min, x_max, area.rect.x0, area.rect.x1};
    area.y = {y_min, y_max, area.rect.y1, area.rect.y0};
    result.layout.plots.push_back(area);

    canvas.fill_rect(area.rect, colors::missing);
    canvas.set_clip(area.rect);
    const auto& xe = x_edges[static_cast<std::size_t>(p)];
    const auto& ye = y_edges[static_cast<std::size_t>(p)];
    const std::size_t nx = panel.field.x.size(), ny = panel.field.y.size();
    std::vector<ColoredRect> cells;
    cells.reserve(nx * ny);
    for (std::size_t iy = 0; iy < ny; ++iy) {
      const double y_top = area.y.to_pixel(ye[iy + 1]), y_bottom = area.y.to_pixel(ye[iy]);
      for (std::size_t ix = 0; ix < nx; ++ix) {
        cells.push_back({{area.x.to_pixel(xe[ix]), y_top, area.x.to_pixel(xe[ix + 1]), y_bottom},
                         color_for_value(color_scale, color_limits.min, color_limits.max,
                                         panel.field.values[iy * nx + ix])});
      }
    }
    canvas.fill_rects(cells);

    for (const ContourOverlay& overlay : panel.contours) {
      const std::vector<double>& values = overlay.values.empty() ? panel.field.values : overlay.values;
      if (values.size() != nx * ny)
        throw PlotError("contour '" + overlay.label + "': values do not match the panel's grid");
      for (const Polyline& line : contour_lines(panel.field.x, panel.field.y, values, overlay.level))
        d.draw_line(to_pixels(area, line.x, line.y), overlay.style);
    }
    for (const PolylineOverlay& overlay : panel.lines)
      d.draw_line(to_pixels(area, overlay.x, overlay.y), overlay.style);
    canvas.clear_clip();

    d.draw_frame(area.rect);
    d.draw_x_ticks(area, x_ticks, true);
    d.draw_y_ticks(area, y_ticks, column == 0);
    if (!panel.title.empty())
      d.text(panel.title, Sizes::panel_title, colors::text,
             {{area.rect.centre().x, area.rect.y0 - frame - d.px(6)}, HorizontalAlign::centre, VerticalAlign::bottom});
    if (!figure.x_axis.label.empty())
      d.text(figure.x_axis.label, Sizes::axis_label, colors::text,
             {{area.rect.centre().x, area.rect.y1 + frame + tick + d.px(2) + tick_label_height + d.px(6)},
              HorizontalAlign::centre, VerticalAlign::top});
  }

  // The colour bar and legend span the grid: from the first row's top to the
  // last row's bottom, right of the widest row.
  const PlotArea& first = result.layout.plots.front();
  const Rect grid{first.rect.x0, first.rect.y0, result.layout.plots[std::size_t(columns - 1)].rect.x1,
                  result.layout.plots.back().rect.y1};
  if (!figure.y_axis.label.empty())
    d.text(figure.y_axis.label, Sizes::axis_label, colors::text,
           {{pad, grid.centre().y}, HorizontalAlign::left, VerticalAlign::middle, TextDirection::vertical_up});

  if (color_scale.kind == ColormapKind::categorical) {
    double y = grid.y0;
    const double x = grid.x1 + frame + d.px(18);
    if (!color_scale.label.empty())
      y = d.text(color_scale.label, Sizes::legend, colors::text, {{x, y}, HorizontalAlign::left, VerticalAlign::top}).y1 +
          d.px(6);
    d.draw_legend_column(class_legend, x - d.px(8), y);
  } else {
    const Rect bar{std::round(grid.x1 + frame + d.px(20)), grid.y0, std::round(grid.x1 + frame + d.px(20) + bar_width),
                   grid.y1};
    result.layout.color_bar = bar;
    const Colormap& map = color_scale.kind == ColormapKind::viridis   ? Colormap::viridis()
                          : color_scale.kind == ColormapKind::cividis ? Colormap::cividis()
                                                                      : Colormap::diverging();
    std::vector<ColoredRect> strips;
    const int strip_count = static_cast<int>(map.table().size());
    for (int i = 0; i < strip_count; ++i) {
      const double y0 = bar.y1 - bar.height() * (i + 1) / strip_count;
      const double y1 = bar.y1 - bar.height() * i / strip_count;
      strips.push_back({{bar.x0, y0, bar.x1, y1}, Color(map.at((i + 0.5) / strip_count))});
    }
    canvas.fill_rects(strips);
    d.draw_frame(bar);
    std::vector<ColoredRect> marks;
    double label_right = bar.x1 + frame + tick + d.px(3);
    for (double v : bar_ticks.values) {
      const double y = std::round(bar.y1 - (v - color_limits.min) / (color_limits.max - color_limits.min) * bar.height() -
                                  frame / 2);
      marks.push_back({{bar.x1 + frame, y, bar.x1 + frame + tick, y + frame}, colors::axis});
      const Rect box = d.text(format_tick(v, bar_ticks.step), Sizes::tick_label, colors::text,
                              {{bar.x1 + frame + tick + d.px(3), y + frame / 2}, HorizontalAlign::left,
                               VerticalAlign::middle});
      label_right = std::max(label_right, box.x1);
    }
    canvas.fill_rects(marks);
    if (!color_scale.label.empty())
      d.text(color_scale.label, Sizes::axis_label, colors::text,
             {{label_right + d.px(10), bar.centre().y}, HorizontalAlign::left, VerticalAlign::middle,
              TextDirection::vertical_up});
  }

  if (!legend.empty()) {
    const double legend_top = height - pad - legend_height + d.px(12);
    d.draw_legend_row(legend, (grid.x0 + grid.x1) / 2, legend_top, grid.x1 - grid.x0);
  }

  result.image = canvas.finish();
  return result;
}

}  // namespace imr::plots
