#include "plots/contour.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

struct CircleField {
  std::vector<double> x, y, values;
};

// r^2 = x^2 + y^2 sampled on a grid; its level-R^2 contour is the circle of radius R.
CircleField squared_radius(int n, double half_width) {
  CircleField f;
  for (int i = 0; i < n; ++i) f.x.push_back(-half_width + 2 * half_width * i / (n - 1));
  f.y = f.x;
  for (double y : f.y)
    for (double x : f.x) f.values.push_back(x * x + y * y);
  return f;
}

TEST(Contour, CircleContourLiesOnTheCircle) {
  const CircleField f = squared_radius(41, 1.0);
  const auto lines = contour_lines(f.x, f.y, f.values, 0.6 * 0.6);
  ASSERT_EQ(lines.size(), 1u);  // one closed loop, joined into one polyline
  EXPECT_GT(lines[0].x.size(), 40u);
  for (std::size_t i = 0; i < lines[0].x.size(); ++i)
    EXPECT_NEAR(std::hypot(lines[0].x[i], lines[0].y[i]), 0.6, 0.01);
  EXPECT_DOUBLE_EQ(lines[0].x.front(), lines[0].x.back());  // closed
}

TEST(Contour, LevelOutsideTheDataGivesNothing) {
  const CircleField f = squared_radius(11, 1.0);
  EXPECT_TRUE(contour_lines(f.x, f.y, f.values, 5.0).empty());
}

TEST(Contour, MissingValuesBreakTheLine) {
  CircleField f = squared_radius(21, 1.0);
  f.values[10 * 21 + 16] = std::nan("");  // on the circle's path at (0.6, 0)
  const auto lines = contour_lines(f.x, f.y, f.values, 0.36);
  ASSERT_EQ(lines.size(), 1u);
  const double gap = std::hypot(lines[0].x.front() - lines[0].x.back(), lines[0].y.front() - lines[0].y.back());
  EXPECT_GT(gap, 0.05);  // open now
}

TEST(Contour, StraightEdgeIsFoundOnNonUniformGrid) {
  // value = x; the level-0.3 contour is the vertical line x = 0.3.
  const std::vector<double> x = {0, 0.1, 0.25, 0.5, 1.0}, y = {0, 0.5, 2};
  std::vector<double> values;
  for (double yy : y) {
    (void)yy;
    for (double xx : x) values.push_back(xx);
  }
  const auto lines = contour_lines(x, y, values, 0.3);
  ASSERT_EQ(lines.size(), 1u);
  for (double xx : lines[0].x) EXPECT_NEAR(xx, 0.3, 1e-12);
}

TEST(Contour, DrawnCircleContourPassesThroughTheExpectedPixels) {
  const CircleField f = squared_radius(61, 1.0);
  MapFigure figure;
  figure.color_scale.kind = ColormapKind::cividis;  // has no pure red
  MapPanel panel;
  panel.field = {f.x, f.y, f.values};
  ContourOverlay circle{0.6 * 0.6, {}, ""};
  circle.style = {Color(1, 0, 0), 3, Dash::solid, std::nullopt};
  panel.contours.push_back(circle);
  figure.panels.push_back(panel);
  Renderer renderer;
  const RenderedFigure rendered = renderer.render(figure, {600, 600, 1});
  const PlotArea& area = rendered.layout.plots.at(0);
  const auto is_red = [](Rgba8 p) { return p.r > 200 && p.g < 80 && p.b < 80; };
  for (int k = 0; k < 16; ++k) {
    const double angle = 2 * std::numbers::pi * k / 16;
    const Point on = area.to_pixel(0.6 * std::cos(angle), 0.6 * std::sin(angle));
    EXPECT_TRUE(is_red(testing::pixel_at(rendered.image, on))) << "angle " << angle;
    const Point inside = area.to_pixel(0.45 * std::cos(angle), 0.45 * std::sin(angle));
    EXPECT_FALSE(is_red(testing::pixel_at(rendered.image, inside))) << "angle " << angle;
    const Point outside = area.to_pixel(0.75 * std::cos(angle), 0.75 * std::sin(angle));
    EXPECT_FALSE(is_red(testing::pixel_at(rendered.image, outside))) << "angle " << angle;
  }
}

}  // namespace
}  // namespace imr::plots
