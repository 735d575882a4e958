#include <gtest/gtest.h>

#include <cmath>

#include "plots/error.h"
#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

using testing::max_channel_difference;
using testing::pixel_at;
using testing::to_rgba8;

MapPanel ramp_panel(std::vector<double> x, std::vector<double> y) {
  MapPanel panel;
  panel.field.x = std::move(x);
  panel.field.y = std::move(y);
  const std::size_t n = panel.field.x.size() * panel.field.y.size();
  for (std::size_t i = 0; i < n; ++i) panel.field.values.push_back(static_cast<double>(i) / (n - 1));
  return panel;
}

// A point inside cell k of an axis: its centre, or for an end cell (which
// ends at its centre: nothing is painted beyond the grid) halfway from its
// centre to its inner edge.
double inside_cell(const std::vector<double>& c, std::size_t k) {
  if (c.size() < 2) return c[k];
  if (k == 0) return c[0] + (c[1] - c[0]) / 4;
  if (k + 1 == c.size()) return c[k] - (c[k] - c[k - 1]) / 4;
  return c[k];
}

// Every cell shows the colour map's colour for the cell's value.
void expect_cell_colours(const MapFigure& figure, const RenderedFigure& rendered, std::size_t panel_index = 0) {
  const MapPanel& panel = figure.panels[panel_index];
  const PlotArea& area = rendered.layout.plots.at(panel_index);
  const std::size_t nx = panel.field.x.size();
  for (std::size_t iy = 0; iy < panel.field.y.size(); ++iy) {
    for (std::size_t ix = 0; ix < nx; ++ix) {
      const double value = panel.field.values[iy * nx + ix];
      const Rgba8 expected = to_rgba8(color_for_value(figure.color_scale, rendered.layout.color_min,
                                                      rendered.layout.color_max, value));
      const Rgba8 actual =
          pixel_at(rendered.image, area.to_pixel(inside_cell(panel.field.x, ix), inside_cell(panel.field.y, iy)));
      EXPECT_LE(max_channel_difference(actual, expected), 2)
          << "cell (" << ix << ", " << iy << ") value " << value;
    }
  }
}

class MapTest : public ::testing::Test {
 protected:
  Renderer renderer;
};

TEST_F(MapTest, CellCentresHaveTheirViridisColour) {
  MapFigure figure;
  figure.title = "ramp";
  figure.x_axis.label = "x";
  figure.y_axis.label = "y";
  figure.color_scale.label = "value";
  figure.panels.push_back(ramp_panel({0, 1, 2, 3, 4, 5, 6, 7}, {0, 1, 2, 3, 4, 5}));
  const RenderedFigure rendered = renderer.render(figure, {700, 500, 1});
  expect_cell_colours(figure, rendered);
  // Nothing beyond the grid: just outside the first and the last value the
  // end cells' colours are gone.
  const PlotArea& area = rendered.layout.plots[0];
  const auto& v = figure.panels[0].field.values;
  const auto colour = [&](double value) {
    return to_rgba8(color_for_value(figure.color_scale, rendered.layout.color_min, rendered.layout.color_max, value));
  };
  const Point first = area.to_pixel(0, 2), last = area.to_pixel(7, 2);
  EXPECT_LE(max_channel_difference(pixel_at(rendered.image, {first.x + 3, first.y}), colour(v[2 * 8])), 2);
  EXPECT_GT(max_channel_difference(pixel_at(rendered.image, {first.x - 3, first.y}), colour(v[2 * 8])), 20);
  EXPECT_LE(max_channel_difference(pixel_at(rendered.image, {last.x - 3, last.y}), colour(v[2 * 8 + 7])), 2);
  EXPECT_GT(max_channel_difference(pixel_at(rendered.image, {last.x + 3, last.y}), colour(v[2 * 8 + 7])), 20);
}

TEST_F(MapTest, NonUniformCellsSitAtTheirTruePositions) {
  MapFigure figure;
  figure.color_scale.kind = ColormapKind::cividis;
  figure.panels.push_back(ramp_panel({0, 0.1, 0.3, 1.0, 3.0}, {-1, 0, 0.25, 0.5}));
  const RenderedFigure rendered = renderer.render(figure, {700, 500, 1});
  expect_cell_colours(figure, rendered);
  // Edges are at midpoints: just left of x = 2.0 is still the x = 1.0 cell,
  // just right of it is the x = 3.0 cell.
  const PlotArea& area = rendered.layout.plots[0];
  const auto& v = figure.panels[0].field.values;
  const Point left = area.to_pixel(2.0, 0.0), right = area.to_pixel(2.0, 0.0);
  const auto colour = [&](double value) {
    return to_rgba8(color_for_value(figure.color_scale, rendered.layout.color_min, rendered.layout.color_max, value));
  };
  EXPECT_LE(max_channel_difference(pixel_at(rendered.image, {left.x - 3, left.y}), colour(v[5 + 3])), 2);
  EXPECT_LE(max_channel_difference(pixel_at(rendered.image, {right.x + 3, right.y}), colour(v[5 + 4])), 2);
}

// Panels end at their grids' ends, where the end ticks fall (-0.3 and 0.3
// here): neighbouring panels' end labels must not run into each other.
TEST_F(MapTest, EndTickLabelsOfNeighbouringPanelsStayApart) {
  MapFigure figure;
  for (int p = 0; p < 3; ++p) figure.panels.push_back(ramp_panel({-0.3, -0.2, -0.1, 0, 0.1, 0.2, 0.3}, {-0.85, 0, 0.85}));
  const RenderedFigure rendered = renderer.render(figure, {1800, 620, 1});
  const auto& labels = rendered.layout.labels;
  int ends = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    ends += labels[i].text == "0.3";
    // Apart by a space's width at least, not merely not overlapping.
    for (std::size_t j = i + 1; j < labels.size(); ++j)
      EXPECT_TRUE(labels[i].box.inflated(3).intersected(labels[j].box.inflated(3)).empty())
          << labels[i].text << " / " << labels[j].text;
  }
  EXPECT_EQ(ends, 3);  // the case this is about: a tick at each panel's right end
}

TEST_F(MapTest, MissingCellsAreGrey) {
  MapFigure figure;
  figure.panels.push_back(ramp_panel({0, 1, 2}, {0, 1}));
  figure.panels[0].field.values[4] = std::nan("");
  const RenderedFigure rendered = renderer.render(figure, {500, 400, 1});
  const Point centre = rendered.layout.plots[0].to_pixel(1, 1);
  EXPECT_EQ(pixel_at(rendered.image, centre), to_rgba8(colors::missing));
}

TEST_F(MapTest, DivergingScaleIsSymmetricAboutZero) {
  MapFigure figure;
  figure.color_scale.kind = ColormapKind::diverging;
  MapPanel panel;
  panel.field = {{0, 1, 2}, {0}, {-0.2, 0.0, 1.0}};
  figure.panels.push_back(panel);
  const RenderedFigure rendered = renderer.render(figure, {500, 400, 1});
  EXPECT_DOUBLE_EQ(rendered.layout.color_min, -1.0);
  EXPECT_DOUBLE_EQ(rendered.layout.color_max, 1.0);
  expect_cell_colours(figure, rendered);
  const Rgba8 zero = pixel_at(rendered.image, rendered.layout.plots[0].to_pixel(1, 0));
  EXPECT_GT(std::min({zero.r, zero.g, zero.b}), 230);  // white-ish at zero
}

TEST_F(MapTest, CategoricalClassesUsePaletteAndInfeasibleIsGrey) {
  MapFigure figure;
  figure.color_scale.kind = ColormapKind::categorical;
  figure.color_scale.label = "outcome";
  figure.color_scale.categories = {{"stable", std::nullopt, false},
                                   {"unstable", Color(0.8f, 0.1f, 0.1f), false},
                                   {"infeasible", std::nullopt, true}};
  MapPanel panel;
  panel.field = {{0, 1, 2}, {0, 1}, {0, 1, 2, 2, 1, 0}};
  figure.panels.push_back(panel);
  const RenderedFigure rendered = renderer.render(figure, {600, 400, 1});
  expect_cell_colours(figure, rendered);
  EXPECT_EQ(pixel_at(rendered.image, rendered.layout.plots[0].to_pixel(1.75, 0.25)), to_rgba8(colors::infeasible));
  EXPECT_EQ(pixel_at(rendered.image, rendered.layout.plots[0].to_pixel(1, 0.25)), to_rgba8(Color(0.8f, 0.1f, 0.1f)));
  // The legend names every class.
  int named = 0;
  for (const LabelBox& label : rendered.layout.labels)
    named += label.text == "stable" || label.text == "unstable" || label.text == "infeasible";
  EXPECT_EQ(named, 3);
}

TEST_F(MapTest, PanelsShareOneColourScaleAndOneColourBar) {
  MapFigure figure;
  figure.color_scale.label = "p";
  MapPanel low, high;
  low.title = "A";
  high.title = "B";
  low.field = {{0, 1}, {0, 1}, {0.0, 0.1, 0.2, 0.3}};
  high.field = {{0, 1}, {0, 1}, {0.3, 0.6, 0.9, 1.0}};
  figure.panels = {low, high};
  const RenderedFigure rendered = renderer.render(figure, {900, 450, 1});
  ASSERT_EQ(rendered.layout.plots.size(), 2u);
  EXPECT_TRUE(rendered.layout.color_bar.has_value());
  EXPECT_DOUBLE_EQ(rendered.layout.color_min, 0.0);
  EXPECT_DOUBLE_EQ(rendered.layout.color_max, 1.0);
  // 0.3 appears in both panels and must look the same in both.
  const Rgba8 in_low = pixel_at(rendered.image, rendered.layout.plots[0].to_pixel(1, 1));
  const Rgba8 in_high = pixel_at(rendered.image, rendered.layout.plots[1].to_pixel(0, 0));
  EXPECT_EQ(in_low, in_high);
  expect_cell_colours(figure, rendered, 0);
  expect_cell_colours(figure, rendered, 1);
  EXPECT_LT(rendered.layout.plots[0].rect.x1, rendered.layout.plots[1].rect.x0);
}

TEST_F(MapTest, PanelsWrapIntoRowsOfColumnsWithOneColourBarAndNoOverlappingText) {
  MapFigure figure;
  figure.title = "title";
  figure.x_axis.label = "speed \\omega (p.u.)";
  figure.y_axis.label = "torque T (p.u.)";
  figure.color_scale.label = "p";
  figure.columns = 3;
  for (int k = 0; k < 5; ++k) {
    figure.panels.push_back(ramp_panel({0, 1, 2}, {0, 1}));
    figure.panels.back().title = "a fairly long panel title " + std::to_string(k);
  }
  const RenderedFigure rendered = renderer.render(figure, {1100, 800, 1});
  const auto& plots = rendered.layout.plots;
  ASSERT_EQ(plots.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    expect_cell_colours(figure, rendered, k);
    EXPECT_NEAR(plots[k].rect.width(), plots[0].rect.width(), 1) << k;  // edges rounded to pixels
    EXPECT_NEAR(plots[k].rect.height(), plots[0].rect.height(), 1) << k;
    EXPECT_DOUBLE_EQ(plots[k].rect.x0, plots[k % 3].rect.x0) << k;
    EXPECT_DOUBLE_EQ(plots[k].rect.y0, plots[k < 3 ? 0 : 3].rect.y0) << k;
  }
  EXPECT_LT(plots[0].rect.x1, plots[1].rect.x0);
  EXPECT_LT(plots[0].rect.y1, plots[3].rect.y0);
  // One bar from the first row's top to the last row's bottom, right of every panel.
  ASSERT_TRUE(rendered.layout.color_bar.has_value());
  EXPECT_DOUBLE_EQ(rendered.layout.color_bar->y0, plots[0].rect.y0);
  EXPECT_DOUBLE_EQ(rendered.layout.color_bar->y1, plots[4].rect.y1);
  EXPECT_GT(rendered.layout.color_bar->x0, plots[2].rect.x1);
  // Titles, tick labels and axis labels of the two rows stay apart and off the panels.
  const auto& labels = rendered.layout.labels;
  int titles = 0;
  for (std::size_t i = 0; i < labels.size(); ++i) {
    titles += labels[i].text.rfind("a fairly long", 0) == 0;
    for (const PlotArea& area : plots) EXPECT_TRUE(labels[i].box.intersected(area.rect).empty()) << labels[i].text;
    for (std::size_t j = i + 1; j < labels.size(); ++j)
      EXPECT_TRUE(labels[i].box.intersected(labels[j].box).empty()) << labels[i].text << " / " << labels[j].text;
  }
  EXPECT_EQ(titles, 5);
}

TEST_F(MapTest, NegativeColumnsAreAClearError) {
  MapFigure figure;
  figure.panels.push_back(ramp_panel({0, 1}, {0, 1}));
  figure.columns = -1;
  EXPECT_THROW(renderer.render(figure), PlotError);
}

TEST_F(MapTest, TitleInkStaysInsideItsLabelBox) {
  MapFigure figure;
  figure.title = "NAFO: \\hat{\\omega}_r error, T_L = \u22120.5";
  figure.panels.push_back(ramp_panel({0, 1}, {0, 1}));
  const RenderedFigure rendered = renderer.render(figure, {600, 400, 1});
  const LabelBox* title = nullptr;
  for (const LabelBox& label : rendered.layout.labels)
    if (label.text == figure.title) title = &label;
  ASSERT_NE(title, nullptr);
  EXPECT_GT(testing::count_ink(rendered.image, title->box), 100);
  // A ring of 6 pixels around the box holds nothing.
  const Rect ring = title->box.inflated(6);
  const int ring_ink = testing::count_ink(rendered.image, ring) - testing::count_ink(rendered.image, title->box);
  EXPECT_EQ(ring_ink, 0);
}

TEST_F(MapTest, NoLabelIsClippedByTheImageEdge) {
  MapFigure figure;
  figure.title = "title";
  figure.subtitle = "subtitle";
  figure.x_axis.label = "speed \\omega_m (p.u.)";
  figure.y_axis.label = "torque T_L (p.u.)";
  figure.color_scale.label = "p_{unstable}";
  figure.panels.push_back(ramp_panel({-1, 0, 1}, {-1, 0, 1}));
  figure.panels[0].lines.push_back({{-1, 1}, {0, 0}, "a line", {}});
  for (double scale : {1.0, 2.0}) {
    const RenderedFigure rendered = renderer.render(figure, {640, 480, scale});
    EXPECT_EQ(rendered.image.width, static_cast<int>(640 * scale));
    const Rect frame{0, 0, double(rendered.image.width), double(rendered.image.height)};
    for (const LabelBox& label : rendered.layout.labels) {
      EXPECT_GE(label.box.x0, frame.x0) << label.text;
      EXPECT_GE(label.box.y0, frame.y0) << label.text;
      EXPECT_LE(label.box.x1, frame.x1) << label.text;
      EXPECT_LE(label.box.y1, frame.y1) << label.text;
    }
  }
}

TEST_F(MapTest, MismatchedGridIsAClearError) {
  MapFigure figure;
  MapPanel panel;
  panel.field = {{0, 1, 2}, {0, 1}, {1, 2, 3}};
  figure.panels.push_back(panel);
  EXPECT_THROW(renderer.render(figure), PlotError);
}

TEST_F(MapTest, UnsortedCoordinatesAreAClearError) {
  MapFigure figure;
  MapPanel panel;
  panel.field = {{0, 2, 1}, {0}, {1, 2, 3}};
  figure.panels.push_back(panel);
  EXPECT_THROW(renderer.render(figure), PlotError);
}

}  // namespace
}  // namespace imr::plots
