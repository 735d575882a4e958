#include <gtest/gtest.h>

#include <cmath>

#include "plots/colormap.h"
#include "plots/error.h"
#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

TraceFigure two_panels() {
  TraceFigure figure;
  figure.title = "traces";
  for (int i = 0; i <= 1000; ++i) figure.time.push_back(i * 1e-3);
  std::vector<double> flat(figure.time.size(), 0.25), sine, other(figure.time.size(), -0.5);
  for (double t : figure.time) sine.push_back(std::sin(2 * M_PI * 3 * t));
  TracePanel top, bottom;
  top.y_axis.label = "\\omega (p.u.)";
  top.curves = {{"flat", flat, {}, Color(1, 0, 0), 3, Dash::solid}, {"other", other, {}, std::nullopt, 2, Dash::solid}};
  bottom.y_axis.label = "T_e";
  bottom.curves = {{"sine", sine, {}, std::nullopt, 2, Dash::solid}};
  figure.panels = {top, bottom};
  return figure;
}

class TracesTest : public ::testing::Test {
 protected:
  Renderer renderer;
};

TEST_F(TracesTest, PanelsAreStackedAndShareTheTimeAxis) {
  const RenderedFigure rendered = renderer.render(two_panels(), {800, 600, 1});
  ASSERT_EQ(rendered.layout.plots.size(), 2u);
  const PlotArea& top = rendered.layout.plots[0];
  const PlotArea& bottom = rendered.layout.plots[1];
  EXPECT_EQ(top.rect.x0, bottom.rect.x0);
  EXPECT_EQ(top.rect.x1, bottom.rect.x1);
  EXPECT_EQ(top.x.data_min, bottom.x.data_min);
  EXPECT_EQ(top.x.data_max, bottom.x.data_max);
  EXPECT_LT(top.rect.y1, bottom.rect.y0);
}

TEST_F(TracesTest, CurveIsDrawnAtItsValueInItsColour) {
  const RenderedFigure rendered = renderer.render(two_panels(), {800, 600, 1});
  const PlotArea& top = rendered.layout.plots[0];
  for (double t : {0.1, 0.5, 0.9}) {
    const Rgba8 on = testing::pixel_at(rendered.image, top.to_pixel(t, 0.25));
    EXPECT_GT(on.r, 220) << t;
    EXPECT_LT(on.g, 40) << t;
    // The second curve gets the palette's first colour (it has none of its own).
    const Rgba8 other = testing::pixel_at(rendered.image, top.to_pixel(t, -0.5));
    EXPECT_LE(testing::max_channel_difference(other, testing::to_rgba8(categorical_color(1))), 3) << t;
  }
}

TEST_F(TracesTest, OnlyTheBottomPanelLabelsTime) {
  const RenderedFigure rendered = renderer.render(two_panels(), {800, 600, 1});
  const PlotArea& top = rendered.layout.plots[0];
  const PlotArea& bottom = rendered.layout.plots[1];
  int under_top = 0, under_bottom = 0;
  for (const LabelBox& label : rendered.layout.labels) {
    if (label.box.x0 < top.rect.x0 - 2 || label.box.x1 > top.rect.x1 + 40) continue;
    under_top += label.box.y0 > top.rect.y1 && label.box.y1 < bottom.rect.y0;
    under_bottom += label.box.y0 > bottom.rect.y1;
  }
  EXPECT_EQ(under_top, 0);
  EXPECT_GT(under_bottom, 3);
}

TEST_F(TracesTest, LengthMismatchIsAClearError) {
  TraceFigure figure = two_panels();
  figure.panels[0].curves[0].values.pop_back();
  EXPECT_THROW(renderer.render(figure), PlotError);
}

}  // namespace
}  // namespace imr::plots
