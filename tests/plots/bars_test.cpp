#include <gtest/gtest.h>

#include <cmath>

#include "plots/colormap.h"
#include "plots/error.h"
#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

// Two rows, two series: row "a" 0.8 and 0.2 (with an interval), row "b" a
// negative bar and a missing one.
BarFigure tornado() {
  BarFigure f;
  f.title = "indices";
  f.rows = {"a", "b"};
  f.series = {{"first", {0.8, -0.3}, {0.7, -0.4}, {0.9, -0.2}, Color(1, 0, 0)},
              {"total", {0.2, std::nan("")}, {}, {}, std::nullopt}};
  f.value_axis.label = "index";
  return f;
}

class BarsTest : public ::testing::Test {
 protected:
  Renderer renderer;
};

// Each bar spans 0 to its value in its row, in its series' colour; a
// missing value draws nothing, and the whisker crosses the interval.
TEST_F(BarsTest, BarsSpanZeroToTheirValueInTheirRowAndColour) {
  const RenderedFigure r = renderer.render(tornado(), {800, 400, 1});
  ASSERT_EQ(r.layout.plots.size(), 1u);
  const PlotArea& a = r.layout.plots[0];
  const double row = (a.rect.y1 - a.rect.y0) / 2;
  const Rgba8 total = testing::to_rgba8(categorical_color(1));
  // Row a: the first series above the second, each in its half of the row's bars.
  const double first_y = a.rect.y0 + row * 0.5 - 6, total_y = a.rect.y0 + row * 0.5 + 6;
  const Rgba8 red = testing::pixel_at(r.image, {a.x.to_pixel(0.4), first_y});
  EXPECT_GT(red.r, 220);
  EXPECT_LT(red.g, 40);
  EXPECT_LE(testing::max_channel_difference(testing::pixel_at(r.image, {a.x.to_pixel(0.1), total_y}), total), 3);
  EXPECT_TRUE(testing::is_white(testing::pixel_at(r.image, {a.x.to_pixel(0.3), total_y})));  // beyond 0.2
  // Row b: the red bar runs left of zero; the missing bar leaves white.
  const double b_first = a.rect.y0 + row * 1.5 - 6, b_total = a.rect.y0 + row * 1.5 + 6;
  const Rgba8 neg = testing::pixel_at(r.image, {a.x.to_pixel(-0.1), b_first});
  EXPECT_GT(neg.r, 220);
  EXPECT_LT(neg.g, 40);
  EXPECT_TRUE(testing::is_white(testing::pixel_at(r.image, {a.x.to_pixel(0.05), b_total})));
  // The whisker runs on past the bar's end to 0.9, and no further.
  const Rect band{0, first_y - 4, 0, first_y + 4};
  EXPECT_GT(testing::count_ink(r.image, {a.x.to_pixel(0.84), band.y0, a.x.to_pixel(0.86), band.y1}), 0);
  EXPECT_EQ(testing::count_ink(r.image, {a.x.to_pixel(0.93), band.y0, a.x.to_pixel(0.97), band.y1}), 0);
  // The row labels sit left of the plot.
  int left_labels = 0;
  for (const LabelBox& l : r.layout.labels) left_labels += (l.text == "a" || l.text == "b") && l.box.x1 < a.rect.x0;
  EXPECT_EQ(left_labels, 2);
}

TEST_F(BarsTest, MismatchedSeriesAreAClearError) {
  BarFigure f = tornado();
  f.series[0].values.pop_back();
  EXPECT_THROW(renderer.render(f), PlotError);
  f = tornado();
  f.series[0].high.pop_back();
  EXPECT_THROW(renderer.render(f), PlotError);
  f.rows.clear();
  EXPECT_THROW(renderer.render(f), PlotError);
}

}  // namespace
}  // namespace imr::plots
