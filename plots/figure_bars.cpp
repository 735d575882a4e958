// Bars: categories as rows, a bar per series in each, intervals as
// whiskers, the value axis below, the legend above the plot.

#include <algorithm>
#include <cmath>

#include "plots/axes.h"
#include "plots/colormap.h"
#include "plots/error.h"
#include "plots/renderer.h"

namespace imr::plots {

using detail::FigureDrawer;
using detail::Sizes;

RenderedFigure Renderer::render(const BarFigure& figure, const ImageOptions& options) {
  if (figure.rows.empty()) throw PlotError("bar figure has no rows");
  if (figure.series.empty()) throw PlotError("bar figure has no series");
  const std::size_t n_rows = figure.rows.size(), n_series = figure.series.size();
  for (const BarSeries& s : figure.series) {
    if (s.values.size() != n_rows)
      throw PlotError("bar series '" + s.label + "': " + std::to_string(s.values.size()) + " values for " +
                      std::to_string(n_rows) + " rows");
    if ((!s.low.empty() && s.low.size() != n_rows) || s.low.size() != s.high.size())
      throw PlotError("bar series '" + s.label + "': its interval does not have one low and one high per row");
  }
  const double scale = options.scale > 0 ? options.scale : 1;
  const int width = static_cast<int>(std::lround((options.width > 0 ? options.width : 900) * scale));
  const int height = static_cast<int>(
      std::lround((options.height > 0 ? options.height : 190 + double(n_rows) * (22 + 16 * double(n_series))) * scale));

  RenderedFigure result;
  Canvas canvas = this->canvas(width, height, colors::white);
  FigureDrawer d(canvas, result.layout, scale);

  // The value range: every bar, every interval, and 0 (bars start there).
  double low = 0, high = 0;
  for (const BarSeries& s : figure.series)
    for (std::size_t r = 0; r < n_rows; ++r)
      for (double v : {s.values[r], s.low.empty() ? s.values[r] : s.low[r], s.high.empty() ? s.values[r] : s.high[r]})
        if (std::isfinite(v)) low = std::min(low, v), high = std::max(high, v);
  if (!(high > low)) high = low + 1;

  std::vector<FigureDrawer::LegendEntry> legend;
  std::vector<Color> colours;
  for (std::size_t k = 0; k < n_series; ++k) {
    colours.push_back(figure.series[k].color.value_or(categorical_color(k)));
    legend.push_back({figure.series[k].label, {colours.back(), 8, Dash::solid, std::nullopt}});
  }

  // ---- Layout. ----
  const double pad = d.px(Sizes::padding);
  const double frame = d.crisp(1), tick = d.px(Sizes::tick_length);
  double label_width = 0;
  for (const std::string& r : figure.rows) label_width = std::max(label_width, d.text_width(r, Sizes::tick_label));
  const double left = pad + label_width + d.px(10);
  const double right = width - pad;
  if (right - left < d.px(80)) throw PlotError("bar image is too narrow for its labels");
  const double header = pad + d.header_height(figure.title, figure.subtitle, width - 2 * pad);
  const double legend_height = d.legend_row_height(legend, right - left);
  const double top = header + d.px(8) + legend_height + d.px(10);
  const double x_label_height = figure.value_axis.label.empty() ? 0 : d.text_height(figure.value_axis.label, Sizes::axis_label);
  const double bottom = height - pad - (x_label_height > 0 ? x_label_height + d.px(6) : 0) -
                        d.text_height("0", Sizes::tick_label) - d.px(2) - tick - frame;
  if (bottom - top < d.px(20) * double(n_rows)) throw PlotError("bar image is too small for its rows");
  detail::data_range(low, high, figure.value_axis.min, figure.value_axis.max, 6);
  const Ticks ticks = detail::ticks_for(low, high, right - left, d.px(85));

  PlotArea area;
  area.rect = {std::round(left), std::round(top), std::round(right), std::round(bottom)};
  area.x = {low, high, area.rect.x0, area.rect.x1};
  area.y = {double(n_rows), 0, area.rect.y1, area.rect.y0};  // row r spans [r, r + 1] from the top
  result.layout.plots.push_back(area);

  // ---- Drawing. ----
  d.draw_header(figure.title, figure.subtitle, pad, pad, width - 2 * pad);
  d.draw_legend_row(legend, (left + right) / 2, header + d.px(8), right - left);
  d.draw_grid_lines(area, ticks, Ticks{});
  canvas.set_clip(area.rect);
  const double row_px = (area.rect.y1 - area.rect.y0) / double(n_rows);
  const double bar_px = std::min(d.px(16), 0.7 * row_px / double(n_series));
  const LineStyle whisker{colors::text, 1.4, Dash::solid, std::nullopt};
  for (std::size_t r = 0; r < n_rows; ++r) {
    const double row_top = area.rect.y0 + row_px * double(r) + (row_px - bar_px * double(n_series)) / 2;
    for (std::size_t k = 0; k < n_series; ++k) {
      const BarSeries& s = figure.series[k];
      const double y0 = row_top + bar_px * double(k), y1 = y0 + bar_px, ym = (y0 + y1) / 2;
      if (std::isfinite(s.values[r])) {
        const double xa = area.x.to_pixel(0), xb = area.x.to_pixel(s.values[r]);
        canvas.fill_rect({std::min(xa, xb), y0, std::max(xa, xb), y1}, colours[k]);
      }
      if (!s.low.empty() && std::isfinite(s.low[r]) && std::isfinite(s.high[r])) {
        const double xl = area.x.to_pixel(s.low[r]), xh = area.x.to_pixel(s.high[r]), cap = bar_px * 0.3;
        d.draw_line({{xl, ym}, {xh, ym}}, whisker);
        d.draw_line({{xl, ym - cap}, {xl, ym + cap}}, whisker);
        d.draw_line({{xh, ym - cap}, {xh, ym + cap}}, whisker);
      }
    }
  }
  if (low < 0 && high > 0)
    d.draw_line({{area.x.to_pixel(0), area.rect.y0}, {area.x.to_pixel(0), area.rect.y1}}, {colors::text, 1, Dash::solid, std::nullopt});
  canvas.clear_clip();
  d.draw_frame(area.rect);
  d.draw_x_ticks(area, ticks, true);
  for (std::size_t r = 0; r < n_rows; ++r)
    d.text(figure.rows[r], Sizes::tick_label, colors::text,
           {{area.rect.x0 - frame - d.px(6), area.rect.y0 + row_px * (double(r) + 0.5)}, HorizontalAlign::right,
            VerticalAlign::middle});
  if (x_label_height > 0)
    d.text(figure.value_axis.label, Sizes::axis_label, colors::text,
           {{area.rect.centre().x, area.rect.y1 + frame + tick + d.px(2) + d.text_height("0", Sizes::tick_label) + d.px(6)},
            HorizontalAlign::centre, VerticalAlign::top});
  result.image = canvas.finish();
  return result;
}

}  // namespace imr::plots
