// Traces: time series stacked in panels that share the time axis, each
// panel with its own y axis and a legend beside it.

#include <algorithm>
#include <cmath>

#include "plots/axes.h"
#include "plots/colormap.h"
#include "plots/error.h"
#include "plots/renderer.h"

namespace imr::plots {

using detail::FigureDrawer;
using detail::Sizes;

namespace {

const std::vector<double>& time_of(const TraceCurve& curve, const TraceFigure& figure) {
  return curve.time.empty() ? figure.time : curve.time;
}

// Long traces have far more samples than pixels; keeping each pixel
// column's first, minimum, maximum and last sample draws the same picture.
std::vector<Point> decimate(const std::vector<Point>& points, double column_width) {
  if (points.size() < 4000) return points;
  std::vector<Point> kept;
  std::size_t i = 0;
  while (i < points.size()) {
    if (!std::isfinite(points[i].x) || !std::isfinite(points[i].y)) {
      kept.push_back(points[i++]);
      continue;
    }
    const double column = std::floor(points[i].x / column_width);
    std::size_t first = i, low = i, high = i, last = i;
    while (i < points.size() && std::isfinite(points[i].x) && std::isfinite(points[i].y) &&
           std::floor(points[i].x / column_width) == column) {
      if (points[i].y < points[low].y) low = i;
      if (points[i].y > points[high].y) high = i;
      last = i++;
    }
    std::size_t order[4] = {first, std::min(low, high), std::max(low, high), last};
    std::size_t previous = static_cast<std::size_t>(-1);
    for (std::size_t k : order)
      if (k != previous) kept.push_back(points[k]), previous = k;
  }
  return kept;
}

}  // namespace

RenderedFigure Renderer::render(const TraceFigure& figure, const ImageOptions& options) {
  if (figure.panels.empty()) throw PlotError("trace figure has no panels");
  const int panel_count = static_cast<int>(figure.panels.size());
  const double scale = options.scale > 0 ? options.scale : 1;
  const int width = static_cast<int>(std::lround((options.width > 0 ? options.width : 1000) * scale));
  const int height =
      static_cast<int>(std::lround((options.height > 0 ? options.height : 140 + 190 * panel_count) * scale));

  RenderedFigure result;
  Canvas canvas = this->canvas(width, height, colors::white);
  FigureDrawer d(canvas, result.layout, scale);

  double t_low = std::numeric_limits<double>::infinity(), t_high = -t_low;
  for (const TracePanel& panel : figure.panels)
    for (const TraceCurve& curve : panel.curves) {
      const auto& t = time_of(curve, figure);
      if (t.size() != curve.values.size())
        throw PlotError("trace '" + curve.label + "': " + std::to_string(curve.values.size()) + " values for " +
                        std::to_string(t.size()) + " times");
      for (double v : t)
        if (std::isfinite(v)) t_low = std::min(t_low, v), t_high = std::max(t_high, v);
    }
  if (!std::isfinite(t_low)) t_low = 0, t_high = 1;
  if (std::isfinite(figure.time_axis.min)) t_low = figure.time_axis.min;
  if (std::isfinite(figure.time_axis.max)) t_high = figure.time_axis.max;
  if (!(t_high > t_low)) t_high = t_low + 1;

  // Legends: one column per panel, default colours from the palette.
  std::vector<std::vector<LineStyle>> styles(figure.panels.size());
  std::vector<std::vector<FigureDrawer::LegendEntry>> legends(figure.panels.size());
  double legend_width = 0;
  for (std::size_t p = 0; p < figure.panels.size(); ++p) {
    const auto& curves = figure.panels[p].curves;
    for (std::size_t k = 0; k < curves.size(); ++k) {
      styles[p].push_back({curves[k].color.value_or(categorical_color(k)), curves[k].width, curves[k].dash, std::nullopt});
      if (!curves[k].label.empty()) legends[p].push_back({curves[k].label, styles[p].back()});
    }
    legend_width = std::max(legend_width, d.legend_column_width(legends[p]));
  }

  // ---- Layout. ----
  const double pad = d.px(Sizes::padding);
  const double frame = d.crisp(1), tick = d.px(Sizes::tick_length);
  const double top = pad + d.header_height(figure.title, figure.subtitle) + d.px(14);
  const double x_label_height = figure.time_axis.label.empty() ? 0 : d.text_height(figure.time_axis.label, Sizes::axis_label);
  const double bottom = height - pad - (x_label_height > 0 ? x_label_height + d.px(6) : 0) -
                        d.text_height("0", Sizes::tick_label) - d.px(2) - tick - frame;
  const double panel_gap = d.px(14);
  const double panel_height = (bottom - top - panel_gap * (panel_count - 1)) / panel_count;
  if (panel_height < d.px(40)) throw PlotError("trace image is too small for its panels");

  std::vector<double> y_low(figure.panels.size()), y_high(figure.panels.size());
  std::vector<Ticks> y_ticks(figure.panels.size());
  double y_label_width = 0, tick_label_width = 0;
  for (std::size_t p = 0; p < figure.panels.size(); ++p) {
    double low = std::numeric_limits<double>::infinity(), high = -low;
    for (const TraceCurve& curve : figure.panels[p].curves)
      for (double v : curve.values)
        if (std::isfinite(v)) low = std::min(low, v), high = std::max(high, v);
    const int count = std::clamp(static_cast<int>(panel_height / d.px(40)) + 1, 2, 6);
    detail::data_range(low, high, figure.panels[p].y_axis.min, figure.panels[p].y_axis.max, count);
    y_low[p] = low, y_high[p] = high;
    y_ticks[p] = detail::ticks_for(low, high, panel_height, d.px(40));
    tick_label_width = std::max(tick_label_width, d.max_tick_label_width(y_ticks[p]));
    if (!figure.panels[p].y_axis.label.empty())
      y_label_width = std::max(y_label_width, d.text_height(figure.panels[p].y_axis.label, Sizes::axis_label));
  }
  const double left = pad + (y_label_width > 0 ? y_label_width + d.px(10) : 0) + tick_label_width + d.px(3) + tick + frame;
  const double right = width - pad - (legend_width > 0 ? legend_width + d.px(16) : 0);
  if (right - left < d.px(60)) throw PlotError("trace image is too narrow for its labels");
  const Ticks t_ticks = detail::ticks_for(t_low, t_high, right - left, d.px(85));

  // ---- Drawing. ----
  d.draw_header(figure.title, figure.subtitle, pad, pad);
  for (std::size_t p = 0; p < figure.panels.size(); ++p) {
    PlotArea area;
    const double y0 = top + p * (panel_height + panel_gap);
    area.rect = {std::round(left), std::round(y0), std::round(right), std::round(y0 + panel_height)};
    area.x = {t_low, t_high, area.rect.x0, area.rect.x1};
    area.y = {y_low[p], y_high[p], area.rect.y1, area.rect.y0};
    result.layout.plots.push_back(area);

    d.draw_grid_lines(area, t_ticks, y_ticks[p]);
    canvas.set_clip(area.rect);
    if (y_low[p] < 0 && y_high[p] > 0)
      d.draw_line({area.to_pixel(t_low, 0), area.to_pixel(t_high, 0)}, {Color(0.6f, 0.6f, 0.6f), 1, Dash::solid, std::nullopt});
    for (std::size_t k = 0; k < figure.panels[p].curves.size(); ++k) {
      const TraceCurve& curve = figure.panels[p].curves[k];
      const auto& t = time_of(curve, figure);
      std::vector<Point> points(t.size());
      for (std::size_t i = 0; i < t.size(); ++i) points[i] = area.to_pixel(t[i], curve.values[i]);
      d.draw_line(decimate(points, std::max(1.0, d.px(0.5))), styles[p][k]);
    }
    canvas.clear_clip();
    d.draw_frame(area.rect);
    const bool last = p + 1 == figure.panels.size();
    d.draw_x_ticks(area, t_ticks, last);
    d.draw_y_ticks(area, y_ticks[p], true);
    if (!figure.panels[p].y_axis.label.empty())
      d.text(figure.panels[p].y_axis.label, Sizes::axis_label, colors::text,
             {{pad, area.rect.centre().y}, HorizontalAlign::left, VerticalAlign::middle, TextDirection::vertical_up});
    if (!legends[p].empty()) d.draw_legend_column(legends[p], area.rect.x1 + frame + d.px(10), area.rect.y0);
    if (last && x_label_height > 0)
      d.text(figure.time_axis.label, Sizes::axis_label, colors::text,
             {{area.rect.centre().x, area.rect.y1 + frame + tick + d.px(2) + d.text_height("0", Sizes::tick_label) + d.px(6)},
              HorizontalAlign::centre, VerticalAlign::top});
  }
  result.image = canvas.finish();
  return result;
}

}  // namespace imr::plots
