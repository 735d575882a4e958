#pragma once
// What a figure says, as plain structs: fill them in and hand them to
// Renderer::render (renderer.h). Nothing here knows about machines; axis
// labels, titles and legends are strings in the text markup of text.h.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "plots/canvas.h"
#include "plots/color.h"
#include "plots/geometry.h"
#include "plots/image.h"

namespace imr::plots {

inline constexpr double auto_limit = std::numeric_limits<double>::quiet_NaN();

struct Axis {
  std::string label;
  double min = auto_limit;  // NaN: from the data
  double max = auto_limit;
};

enum class ColormapKind {
  viridis,      // sequential: probabilities, errors
  cividis,      // sequential, safest for colour-blind readers
  diverging,    // blue below zero, red above; limits symmetric about zero
  categorical,  // value k is class k of ColorScale::categories
};

struct Category {
  std::string label;
  std::optional<Color> color;  // default: the categorical palette, in order
  bool infeasible = false;     // drawn grey, whatever its colour
};

struct ColorScale {
  ColormapKind kind = ColormapKind::viridis;
  std::string label;  // beside the colour bar
  double min = auto_limit;
  double max = auto_limit;
  std::vector<Category> categories;
  std::string missing = "no data";  // the legend's entry for cells without a value (grey)
};

enum class Dash { solid, dashed, dotted };

struct LineStyle {
  Color color = colors::black;
  double width = 2;  // logical pixels (multiplied by ImageOptions::scale)
  Dash dash = Dash::solid;
  // A wider line drawn underneath in this colour keeps the line readable over
  // any colour map (a white halo under a black contour, say).
  std::optional<Color> halo;
};

// values[iy * x.size() + ix] belongs to the cell centred at (x[ix], y[iy]).
// Centres may be spaced unevenly; each cell reaches halfway to its
// neighbours, and the outermost ones end at their centres (nothing is
// painted beyond the grid; axes.h's cell_edges). NaN is missing.
struct GridField {
  std::vector<double> x;
  std::vector<double> y;
  std::vector<double> values;
};

struct ContourOverlay {
  double level = 0;
  std::vector<double> values;  // on the panel's grid; empty: contour the panel's own values
  std::string label;           // legend entry; empty: not in the legend
  LineStyle style{colors::black, 2.5, Dash::solid, colors::white.with_alpha(0.85f)};
};

struct PolylineOverlay {
  std::vector<double> x, y;  // data coordinates; NaN breaks the line
  std::string label;
  LineStyle style;
};

struct MapPanel {
  std::string title;  // above the panel (for side-by-side comparisons)
  GridField field;
  std::vector<ContourOverlay> contours;
  std::vector<PolylineOverlay> lines;
};

// One panel is a map; several are drawn side by side on one colour scale with
// one colour bar and a shared y axis, in rows of `columns` panels (0: one row).
struct MapFigure {
  std::string title;
  std::string subtitle;  // '\n' starts another line
  Axis x_axis;
  Axis y_axis;
  ColorScale color_scale;
  std::vector<MapPanel> panels;
  int columns = 0;
};

struct SpectrumSeries {
  std::string label;  // legend entry when there are several series
  std::vector<double> real, imag;
  std::vector<double> parameter;  // colour; empty or NaN: the series is drawn in one colour
  MarkerShape marker = MarkerShape::circle;
};

// Eigenvalues in the complex plane, coloured by the swept parameter, with
// the imaginary axis drawn and the right half-plane tinted.
struct SpectrumFigure {
  std::string title;
  std::string subtitle;  // '\n' starts another line
  Axis real_axis{"Re(\\lambda)"};
  Axis imag_axis{"Im(\\lambda)"};
  ColorScale color_scale;  // label names the swept parameter
  std::vector<SpectrumSeries> series;
  std::vector<PolylineOverlay> lines;
  double marker_radius = 4;  // logical pixels
  bool tint_unstable_half_plane = true;
};

struct TraceCurve {
  std::string label;
  std::vector<double> values;
  std::vector<double> time;    // empty: TraceFigure::time
  std::optional<Color> color;  // empty: the categorical palette, in curve order
  double width = 1.8;          // logical pixels
  Dash dash = Dash::solid;
};

struct TracePanel {
  Axis y_axis;
  std::vector<TraceCurve> curves;
};

// Stacked time series sharing one time axis, the time labels at the bottom only.
struct TraceFigure {
  std::string title;
  std::string subtitle;  // '\n' starts another line
  Axis time_axis{"t (s)"};
  std::vector<double> time;
  std::vector<TracePanel> panels;
};

// Horizontal bars, one row per category (labelled on the left), each row a
// bar per series side by side, each bar with an optional interval drawn as
// a whisker: a tornado chart of sensitivity indices, say.
struct BarSeries {
  std::string label;  // legend entry
  std::vector<double> values;            // one per row; NaN: no bar
  std::vector<double> low, high;         // the interval per row (empty: none)
  std::optional<Color> color;            // empty: the categorical palette, in series order
};

struct BarFigure {
  std::string title;
  std::string subtitle;  // '\n' starts another line
  std::vector<std::string> rows;  // category labels, top to bottom
  std::vector<BarSeries> series;
  Axis value_axis;  // horizontal
};

struct ImageOptions {
  int width = 0;   // logical pixels; 0: the figure's default
  int height = 0;
  double scale = 1;  // output pixels per logical pixel (2 for print)
};

// Where things went, so that callers (and tests) can find them in the image.
struct AxisMapping {
  double data_min = 0, data_max = 1;
  double pixel_at_min = 0, pixel_at_max = 1;
  double to_pixel(double value) const {
    return pixel_at_min + (value - data_min) / (data_max - data_min) * (pixel_at_max - pixel_at_min);
  }
};

struct PlotArea {
  Rect rect;
  AxisMapping x, y;
  Point to_pixel(double data_x, double data_y) const { return {x.to_pixel(data_x), y.to_pixel(data_y)}; }
};

struct LabelBox {
  std::string text;
  Rect box;
};

struct FigureLayout {
  std::vector<PlotArea> plots;
  std::optional<Rect> color_bar;
  double color_min = 0, color_max = 1;  // the colour scale's resolved limits
  std::vector<LabelBox> labels;        // every piece of text drawn
};

struct RenderedFigure {
  Image image;
  FigureLayout layout;
};

// The colour a value gets under a scale with resolved limits: what a map
// cell shows. NaN gives colors::missing.
Color color_for_value(const ColorScale& scale, double min, double max, double value);

}  // namespace imr::plots
