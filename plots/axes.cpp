#include "plots/axes.h"

#include <algorithm>
#include <cmath>

#include "plots/error.h"

namespace imr::plots::detail {

double FigureDrawer::crisp(double logical) const { return std::max(1.0, std::round(px(logical))); }

Rect FigureDrawer::text(std::string_view markup, double logical_size, Color color,
                        const TextPlacement& place) {
  const Rect box = canvas_.text(markup, px(logical_size), color, place);
  layout_.labels.push_back({std::string(markup), box});
  return box;
}

Rect FigureDrawer::measure(std::string_view markup, double logical_size, const TextPlacement& place) {
  return canvas_.measure_text(markup, px(logical_size), place);
}

double FigureDrawer::text_width(std::string_view markup, double logical_size) {
  return measure(markup, logical_size).width();
}

double FigureDrawer::text_height(std::string_view markup, double logical_size) {
  return measure(markup, logical_size).height();
}

Stroke FigureDrawer::stroke(const LineStyle& style) const {
  Stroke stroke{style.color, px(style.width), 0, 0};
  switch (style.dash) {
    case Dash::solid: break;
    case Dash::dashed:
      stroke.dash_on = px(7) + stroke.width;
      stroke.dash_off = px(4) + stroke.width;
      break;
    case Dash::dotted:
      stroke.dash_on = std::max(1.0, stroke.width * 0.8);
      stroke.dash_off = stroke.width * 1.6 + px(1);
      break;
  }
  return stroke;
}

void FigureDrawer::draw_line(const std::vector<Point>& points, const LineStyle& style) {
  if (style.halo) {
    // The halo is solid: a dashed halo would read as a second dashed line.
    Stroke halo{*style.halo, px(style.width) + px(2.5), 0, 0};
    canvas_.stroke_polyline(points, halo);
  }
  canvas_.stroke_polyline(points, stroke(style));
}

void FigureDrawer::draw_frame(const Rect& r) {
  const double t = crisp(1);
  canvas_.fill_rects(std::vector<ColoredRect>{
      {{r.x0 - t, r.y0 - t, r.x1 + t, r.y0}, colors::axis},
      {{r.x0 - t, r.y1, r.x1 + t, r.y1 + t}, colors::axis},
      {{r.x0 - t, r.y0, r.x0, r.y1}, colors::axis},
      {{r.x1, r.y0, r.x1 + t, r.y1}, colors::axis},
  });
}

void FigureDrawer::draw_x_ticks(const PlotArea& area, const Ticks& ticks, bool labels) {
  const double t = crisp(1), length = px(Sizes::tick_length);
  const double low = std::min(area.x.data_min, area.x.data_max);
  const double high = std::max(area.x.data_min, area.x.data_max);
  std::vector<ColoredRect> marks;
  for (double v : ticks.values) {
    if (v < low - 1e-9 * (high - low) || v > high + 1e-9 * (high - low)) continue;
    const double x = std::round(area.x.to_pixel(v) - t / 2);
    marks.push_back({{x, area.rect.y1 + t, x + t, area.rect.y1 + t + length}, colors::axis});
    if (labels)
      text(format_tick(v, ticks.step), Sizes::tick_label, colors::text,
           {{x + t / 2, area.rect.y1 + t + length + px(2)}, HorizontalAlign::centre, VerticalAlign::top});
  }
  canvas_.fill_rects(marks);
}

void FigureDrawer::draw_y_ticks(const PlotArea& area, const Ticks& ticks, bool labels) {
  const double t = crisp(1), length = px(Sizes::tick_length);
  const double low = std::min(area.y.data_min, area.y.data_max);
  const double high = std::max(area.y.data_min, area.y.data_max);
  std::vector<ColoredRect> marks;
  for (double v : ticks.values) {
    if (v < low - 1e-9 * (high - low) || v > high + 1e-9 * (high - low)) continue;
    const double y = std::round(area.y.to_pixel(v) - t / 2);
    marks.push_back({{area.rect.x0 - t - length, y, area.rect.x0 - t, y + t}, colors::axis});
    if (labels)
      text(format_tick(v, ticks.step), Sizes::tick_label, colors::text,
           {{area.rect.x0 - t - length - px(3), y + t / 2}, HorizontalAlign::right,
            VerticalAlign::middle});
  }
  canvas_.fill_rects(marks);
}

void FigureDrawer::draw_grid_lines(const PlotArea& area, const Ticks& x_ticks, const Ticks& y_ticks) {
  const double t = crisp(1);
  std::vector<ColoredRect> lines;
  for (double v : x_ticks.values) {
    const double x = std::round(area.x.to_pixel(v) - t / 2);
    if (x > area.rect.x0 && x + t < area.rect.x1)
      lines.push_back({{x, area.rect.y0, x + t, area.rect.y1}, colors::grid});
  }
  for (double v : y_ticks.values) {
    const double y = std::round(area.y.to_pixel(v) - t / 2);
    if (y > area.rect.y0 && y + t < area.rect.y1)
      lines.push_back({{area.rect.x0, y, area.rect.x1, y + t}, colors::grid});
  }
  canvas_.fill_rects(lines);
}

double FigureDrawer::max_tick_label_width(const Ticks& ticks) {
  double width = 0;
  for (double v : ticks.values)
    width = std::max(width, text_width(format_tick(v, ticks.step), Sizes::tick_label));
  return width;
}

namespace {

// A subtitle's lines as given, one per '\n'.
std::vector<std::string_view> subtitle_lines(std::string_view subtitle) {
  std::vector<std::string_view> lines;
  while (!subtitle.empty()) {
    const std::size_t end = subtitle.find('\n');
    if (end != 0) lines.push_back(subtitle.substr(0, end));
    if (end == std::string_view::npos) break;
    subtitle.remove_prefix(end + 1);
  }
  return lines;
}

// Where a line may break: at each separator outside a markup group (a space
// inside "L_{\\sigma s}" is part of a subscript), an escaped brace no group.
std::vector<std::string_view> split_outside_groups(std::string_view line, std::string_view separator) {
  std::vector<std::string_view> parts;
  int depth = 0;
  std::size_t from = 0;
  for (std::size_t k = 0; k < line.size(); ++k) {
    if (line[k] == '\\') ++k;
    else if (line[k] == '{') ++depth;
    else if (line[k] == '}') --depth;
    else if (depth == 0 && line.compare(k, separator.size(), separator) == 0) {
      parts.push_back(line.substr(from, k - from));
      from = k + separator.size();
      k = from - 1;
    }
  }
  parts.push_back(line.substr(from));
  return parts;
}

}  // namespace

// A header line wider than max_width breaks between its " \u00b7 "-separated
// facts, a fact still too wide between words; a line that fits is drawn as
// given. max_width <= 0: never broken.
std::vector<std::string> FigureDrawer::header_lines(std::string_view markup, double logical_size, double max_width) {
  std::vector<std::string> out;
  const auto fits = [&](const std::string& t) { return max_width <= 0 || text_width(t, logical_size) <= max_width; };
  // Greedy: as many parts as fit on a line, a part that fits nowhere on its own.
  const auto fill = [&](const std::vector<std::string_view>& parts, std::string_view separator, auto&& too_wide) {
    std::string line;
    for (std::string_view part : parts) {
      std::string longer = line.empty() ? std::string(part) : line + std::string(separator) + std::string(part);
      if (fits(longer)) {
        line = std::move(longer);
        continue;
      }
      if (!line.empty()) out.push_back(line);
      line = std::string(part);
      if (!fits(line)) {
        too_wide(line);
        line.clear();
      }
    }
    if (!line.empty()) out.push_back(line);
  };
  const std::string dot = " \u00b7 ";
  for (std::string_view given : subtitle_lines(markup)) {
    if (fits(std::string(given))) {
      out.emplace_back(given);
      continue;
    }
    fill(split_outside_groups(given, dot), dot, [&](const std::string& fact) {
      fill(split_outside_groups(fact, " "), " ", [&](const std::string& word) { out.push_back(word); });
    });
  }
  return out;
}

double FigureDrawer::header_height(const std::string& title, const std::string& subtitle, double max_width) {
  double height = 0;
  for (const std::string& line : header_lines(title, Sizes::title, max_width)) height += text_height(line, Sizes::title);
  for (const std::string& line : header_lines(subtitle, Sizes::subtitle, max_width))
    height += px(2) + text_height(line, Sizes::subtitle);
  return height;
}

double FigureDrawer::draw_header(const std::string& title, const std::string& subtitle, double left, double top,
                                 double max_width) {
  double y = top;
  for (const std::string& line : header_lines(title, Sizes::title, max_width))
    y = text(line, Sizes::title, colors::text, {{left, y}, HorizontalAlign::left, VerticalAlign::top}).y1;
  for (const std::string& line : header_lines(subtitle, Sizes::subtitle, max_width))
    y = text(line, Sizes::subtitle, colors::muted_text, {{left, y + px(2)}, HorizontalAlign::left, VerticalAlign::top})
            .y1;
  return y;
}

double FigureDrawer::entry_width(const LegendEntry& entry) {
  return px(30) + px(Sizes::gap) + text_width(entry.label, Sizes::legend);
}

void FigureDrawer::draw_entry_sample(const LegendEntry& entry, double left, double centre_y) {
  if (entry.is_marker) {
    const Point centre{left + px(15), centre_y};
    canvas_.markers({&centre, 1}, {&entry.marker_color, 1}, px(5), entry.marker,
                    colors::black.with_alpha(0.6f), px(0.8));
  } else {
    draw_line({{left + px(2), centre_y}, {left + px(28), centre_y}}, entry.line);
  }
}

double FigureDrawer::legend_row_height(const std::vector<LegendEntry>& entries, double max_width) {
  if (entries.empty()) return 0;
  const double line_height = text_height("Ag", Sizes::legend);
  int rows = 1;
  double x = 0;
  for (const LegendEntry& e : entries) {
    const double w = entry_width(e);
    if (x > 0 && x + w > max_width) ++rows, x = 0;
    x += w + px(22);
  }
  return rows * line_height + (rows - 1) * px(4);
}

void FigureDrawer::draw_legend_row(const std::vector<LegendEntry>& entries, double centre_x,
                                   double top, double max_width) {
  const double line_height = text_height("Ag", Sizes::legend);
  // Break into rows first so each row can be centred.
  std::vector<std::vector<const LegendEntry*>> rows(1);
  std::vector<double> widths(1, 0);
  for (const LegendEntry& e : entries) {
    const double w = entry_width(e);
    if (widths.back() > 0 && widths.back() + w > max_width) rows.emplace_back(), widths.push_back(0);
    if (widths.back() > 0) widths.back() += px(22);
    rows.back().push_back(&e);
    widths.back() += w;
  }
  double y = top;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    double x = std::round(centre_x - widths[r] / 2);
    for (const LegendEntry* e : rows[r]) {
      draw_entry_sample(*e, x, y + line_height / 2);
      text(e->label, Sizes::legend, colors::text,
           {{x + px(30) + px(Sizes::gap), y + line_height / 2}, HorizontalAlign::left,
            VerticalAlign::middle});
      x += entry_width(*e) + px(22);
    }
    y += line_height + px(4);
  }
}

double FigureDrawer::legend_column_width(const std::vector<LegendEntry>& entries) {
  double width = 0;
  for (const LegendEntry& e : entries) width = std::max(width, entry_width(e));
  return width;
}

void FigureDrawer::draw_legend_column(const std::vector<LegendEntry>& entries, double left, double top) {
  const double line_height = text_height("Ag", Sizes::legend);
  double y = top;
  for (const LegendEntry& e : entries) {
    draw_entry_sample(e, left, y + line_height / 2);
    text(e.label, Sizes::legend, colors::text,
         {{left + px(30) + px(Sizes::gap), y + line_height / 2}, HorizontalAlign::left,
          VerticalAlign::middle});
    y += line_height + px(3);
  }
}

std::vector<double> cell_edges(const std::vector<double>& centres, const char* axis_name) {
  const std::size_t n = centres.size();
  if (n == 0) throw PlotError(std::string("map grid has no ") + axis_name + " coordinates");
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(centres[i]))
      throw PlotError(std::string("map grid ") + axis_name + " coordinate " + std::to_string(i) +
                      " is not finite");
  for (std::size_t i = 1; i < n; ++i)
    if (!(centres[i] > centres[i - 1]))
      throw PlotError(std::string("map grid ") + axis_name +
                      " coordinates must strictly increase (index " + std::to_string(i) + ")");
  std::vector<double> edges(n + 1);
  if (n == 1) {
    const double half = centres[0] == 0 ? 0.5 : std::abs(centres[0]) * 0.5;
    edges = {centres[0] - half, centres[0] + half};
    return edges;
  }
  // Inside, midway between the values; outside, the grid's own ends: nothing
  // is painted beyond the values computed (the end cells are half as wide).
  for (std::size_t i = 1; i < n; ++i) edges[i] = (centres[i - 1] + centres[i]) / 2;
  edges[0] = centres[0];
  edges[n] = centres[n - 1];
  return edges;
}

void data_range(double& low, double& high, double requested_min, double requested_max, int ticks) {
  if (!std::isfinite(low)) low = 0, high = 1;
  const double pad = (high - low) * 0.04;
  low -= pad, high += pad;
  nice_range(low, high, ticks);
  if (std::isfinite(requested_min)) low = requested_min;
  if (std::isfinite(requested_max)) high = requested_max;
  if (!(high > low)) high = low + 1;
}

Ticks ticks_for(double min, double max, double length_pixels, double spacing_pixels) {
  const int count = std::clamp(static_cast<int>(length_pixels / spacing_pixels) + 1, 2, 11);
  return nice_ticks(min, max, count);
}

}  // namespace imr::plots::detail
