// Spectra: eigenvalues in the complex plane coloured by a swept parameter,
// the stability boundary (the imaginary axis) drawn, the unstable half-plane tinted.

#include <algorithm>
#include <cmath>

#include "plots/axes.h"
#include "plots/colormap.h"
#include "plots/error.h"
#include "plots/renderer.h"

namespace imr::plots {

using detail::FigureDrawer;
using detail::Sizes;


RenderedFigure Renderer::render(const SpectrumFigure& figure, const ImageOptions& options) {
  if (figure.series.empty()) throw PlotError("spectrum figure has no series");
  const double scale = options.scale > 0 ? options.scale : 1;
  const int width = static_cast<int>(std::lround((options.width > 0 ? options.width : 900) * scale));
  const int height = static_cast<int>(std::lround((options.height > 0 ? options.height : 700) * scale));

  RenderedFigure result;
  Canvas canvas = this->canvas(width, height, colors::white);
  FigureDrawer d(canvas, result.layout, scale);

  // Ranges: all points, and always Re = 0 so the stability boundary shows.
  double re_low = 0, re_high = 0;
  double im_low = std::numeric_limits<double>::infinity(), im_high = -im_low;
  double p_low = im_low, p_high = -im_low;
  bool coloured = false;
  for (const SpectrumSeries& s : figure.series) {
    if (s.real.size() != s.imag.size())
      throw PlotError("spectrum series '" + s.label + "': real and imag differ in length");
    if (!s.parameter.empty() && s.parameter.size() != s.real.size())
      throw PlotError("spectrum series '" + s.label + "': parameter has the wrong length");
    for (std::size_t i = 0; i < s.real.size(); ++i) {
      if (!std::isfinite(s.real[i]) || !std::isfinite(s.imag[i])) continue;
      re_low = std::min(re_low, s.real[i]), re_high = std::max(re_high, s.real[i]);
      im_low = std::min(im_low, s.imag[i]), im_high = std::max(im_high, s.imag[i]);
      if (!s.parameter.empty() && std::isfinite(s.parameter[i]))
        coloured = true, p_low = std::min(p_low, s.parameter[i]), p_high = std::max(p_high, s.parameter[i]);
    }
  }
  if (!std::isfinite(im_low)) im_low = -1, im_high = 1;
  if (re_high == re_low) re_high = re_low + 1;
  detail::data_range(re_low, re_high, figure.real_axis.min, figure.real_axis.max, 7);
  detail::data_range(im_low, im_high, figure.imag_axis.min, figure.imag_axis.max, 7);

  ColorScale color_scale = figure.color_scale;
  if (color_scale.kind == ColormapKind::categorical) color_scale.kind = ColormapKind::viridis;
  if (std::isfinite(color_scale.min)) p_low = color_scale.min;
  if (std::isfinite(color_scale.max)) p_high = color_scale.max;
  if (color_scale.kind == ColormapKind::diverging) {
    const double extent = std::max(std::abs(p_low), std::abs(p_high));
    p_low = -extent, p_high = extent;
  }
  if (!(p_high > p_low)) p_high = p_low + 1;
  result.layout.color_min = p_low;
  result.layout.color_max = p_high;

  std::vector<FigureDrawer::LegendEntry> legend;
  for (std::size_t k = 0; k < figure.series.size(); ++k) {
    const SpectrumSeries& s = figure.series[k];
    const bool plain = s.parameter.empty();
    if (!s.label.empty())
      legend.push_back({s.label, {}, true, s.marker, plain ? categorical_color(k) : Color(0.55f, 0.55f, 0.55f)});
  }
  for (const PolylineOverlay& l : figure.lines)
    if (!l.label.empty()) legend.push_back({l.label, l.style});

  // ---- Layout. ----
  const double pad = d.px(Sizes::padding);
  const double frame = d.crisp(1), tick = d.px(Sizes::tick_length);
  const double top = pad + d.header_height(figure.title, figure.subtitle) + d.px(14);
  const double bar_width = d.px(18);
  Ticks bar_ticks;
  double right_column = 0;
  if (coloured) {
    bar_ticks = detail::ticks_for(p_low, p_high, height * 0.6, d.px(60));
    right_column = d.px(20) + bar_width + frame + tick + d.px(3) + d.max_tick_label_width(bar_ticks) +
                   (color_scale.label.empty() ? 0 : d.px(10) + d.text_height(color_scale.label, Sizes::axis_label));
  }
  const double x_label_height = figure.real_axis.label.empty() ? 0 : d.text_height(figure.real_axis.label, Sizes::axis_label);
  const double y_label_height = figure.imag_axis.label.empty() ? 0 : d.text_height(figure.imag_axis.label, Sizes::axis_label);
  const double legend_height = legend.empty() ? 0 : d.px(12) + d.legend_row_height(legend, width - 2 * pad);
  const double bottom = height - pad - legend_height - (x_label_height > 0 ? x_label_height + d.px(6) : 0) -
                        d.text_height("0", Sizes::tick_label) - d.px(2) - tick - frame;
  if (bottom - top < d.px(60)) throw PlotError("spectrum image is too small for its labels");
  const Ticks y_ticks = detail::ticks_for(im_low, im_high, bottom - top, d.px(55));
  const double left = pad + (y_label_height > 0 ? y_label_height + d.px(10) : 0) + d.max_tick_label_width(y_ticks) +
                      d.px(3) + tick + frame;
  const double right = width - pad - right_column;
  if (right - left < d.px(60)) throw PlotError("spectrum image is too narrow for its labels");
  const Ticks x_ticks = detail::ticks_for(re_low, re_high, right - left, d.px(85));

  PlotArea area;
  area.rect = {std::round(left), std::round(top), std::round(right), std::round(bottom)};
  area.x = {re_low, re_high, area.rect.x0, area.rect.x1};
  area.y = {im_low, im_high, area.rect.y1, area.rect.y0};
  result.layout.plots.push_back(area);

  // ---- Drawing. ----
  d.draw_header(figure.title, figure.subtitle, pad, pad);
  d.draw_grid_lines(area, x_ticks, y_ticks);
  canvas.set_clip(area.rect);
  if (figure.tint_unstable_half_plane && re_high > 0) {
    const double x0 = std::max(area.rect.x0, area.x.to_pixel(0));
    canvas.fill_rect({x0, area.rect.y0, area.rect.x1, area.rect.y1}, Color(0.85f, 0.2f, 0.15f, 0.07f));
  }
  if (im_low < 0 && im_high > 0)
    d.draw_line({area.to_pixel(re_low, 0), area.to_pixel(re_high, 0)}, {Color(0.5f, 0.5f, 0.5f), 1, Dash::solid, std::nullopt});
  d.draw_line({area.to_pixel(0, im_low), area.to_pixel(0, im_high)}, {colors::axis, 1.6, Dash::solid, std::nullopt});
  for (const PolylineOverlay& l : figure.lines) {
    std::vector<Point> points;
    for (std::size_t i = 0; i < std::min(l.x.size(), l.y.size()); ++i) points.push_back(area.to_pixel(l.x[i], l.y[i]));
    d.draw_line(points, l.style);
  }
  for (std::size_t k = 0; k < figure.series.size(); ++k) {
    const SpectrumSeries& s = figure.series[k];
    std::vector<Point> centres;
    std::vector<Color> fills;
    for (std::size_t i = 0; i < s.real.size(); ++i) {
      centres.push_back(area.to_pixel(s.real[i], s.imag[i]));
      const bool has_parameter = !s.parameter.empty() && std::isfinite(s.parameter[i]);
      fills.push_back(has_parameter ? color_for_value(color_scale, p_low, p_high, s.parameter[i]) : categorical_color(k));
    }
    canvas.markers(centres, fills, d.px(figure.marker_radius), s.marker, colors::black.with_alpha(0.55f), d.px(0.7));
  }
  canvas.clear_clip();
  d.draw_frame(area.rect);
  d.draw_x_ticks(area, x_ticks, true);
  d.draw_y_ticks(area, y_ticks, true);
  if (re_high > 0 && re_low < 0)
    d.text("unstable", Sizes::legend, Color(0.6f, 0.15f, 0.1f),
           {{area.rect.x1 - d.px(6), area.rect.y0 + d.px(6)}, HorizontalAlign::right, VerticalAlign::top});
  if (x_label_height > 0)
    d.text(figure.real_axis.label, Sizes::axis_label, colors::text,
           {{area.rect.centre().x, area.rect.y1 + frame + tick + d.px(2) + d.text_height("0", Sizes::tick_label) + d.px(6)},
            HorizontalAlign::centre, VerticalAlign::top});
  if (y_label_height > 0)
    d.text(figure.imag_axis.label, Sizes::axis_label, colors::text,
           {{pad, area.rect.centre().y}, HorizontalAlign::left, VerticalAlign::middle, TextDirection::vertical_up});

  if (coloured) {
    const Rect bar{std::round(area.rect.x1 + frame + d.px(20)), area.rect.y0,
                   std::round(area.rect.x1 + frame + d.px(20) + bar_width), area.rect.y1};
    result.layout.color_bar = bar;
    std::vector<ColoredRect> strips;
    for (int i = 0; i < 256; ++i)
      strips.push_back({{bar.x0, bar.y1 - bar.height() * (i + 1) / 256, bar.x1, bar.y1 - bar.height() * i / 256},
                        color_for_value(color_scale, 0, 1, (i + 0.5) / 256)});
    canvas.fill_rects(strips);
    d.draw_frame(bar);
    std::vector<ColoredRect> marks;
    double label_right = bar.x1 + frame + tick + d.px(3);
    for (double v : bar_ticks.values) {
      const double y = std::round(bar.y1 - (v - p_low) / (p_high - p_low) * bar.height() - frame / 2);
      marks.push_back({{bar.x1 + frame, y, bar.x1 + frame + tick, y + frame}, colors::axis});
      label_right = std::max(label_right, d.text(format_tick(v, bar_ticks.step), Sizes::tick_label, colors::text,
                                                 {{bar.x1 + frame + tick + d.px(3), y + frame / 2},
                                                  HorizontalAlign::left, VerticalAlign::middle})
                                              .x1);
    }
    canvas.fill_rects(marks);
    if (!color_scale.label.empty())
      d.text(color_scale.label, Sizes::axis_label, colors::text,
             {{label_right + d.px(10), bar.centre().y}, HorizontalAlign::left, VerticalAlign::middle,
              TextDirection::vertical_up});
  }
  if (!legend.empty())
    d.draw_legend_row(legend, area.rect.centre().x, height - pad - legend_height + d.px(12), width - 2 * pad);

  result.image = canvas.finish();
  return result;
}

}  // namespace imr::plots
