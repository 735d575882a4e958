#include <gtest/gtest.h>

#include "plots/error.h"
#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

using testing::max_channel_difference;
using testing::pixel_at;
using testing::to_rgba8;

SpectrumFigure three_points() {
  SpectrumFigure figure;
  figure.title = "eigenvalues";
  figure.color_scale.label = "\\omega_m (p.u.)";
  SpectrumSeries series;
  series.real = {-80, -40, 10};
  series.imag = {50, -50, 20};
  series.parameter = {0.0, 0.5, 1.0};
  figure.series.push_back(series);
  figure.marker_radius = 7;
  return figure;
}

class SpectrumTest : public ::testing::Test {
 protected:
  Renderer renderer;
};

TEST_F(SpectrumTest, MarkersAreColouredByTheirParameter) {
  const SpectrumFigure figure = three_points();
  const RenderedFigure rendered = renderer.render(figure, {700, 500, 1});
  const PlotArea& area = rendered.layout.plots.at(0);
  ASSERT_TRUE(rendered.layout.color_bar.has_value());
  for (std::size_t i = 0; i < 3; ++i) {
    const Rgba8 expected = to_rgba8(color_for_value(figure.color_scale, rendered.layout.color_min,
                                                    rendered.layout.color_max, figure.series[0].parameter[i]));
    const Rgba8 actual = pixel_at(rendered.image, area.to_pixel(figure.series[0].real[i], figure.series[0].imag[i]));
    // The point at Re > 0 sits on the faint unstable tint, hence the tolerance.
    EXPECT_LE(max_channel_difference(actual, expected), 3) << "point " << i;
  }
}

TEST_F(SpectrumTest, ImaginaryAxisIsDrawnAndRightHalfPlaneTinted) {
  const RenderedFigure rendered = renderer.render(three_points(), {700, 500, 1});
  const PlotArea& area = rendered.layout.plots.at(0);
  const Point on_axis = area.to_pixel(0, -25);
  EXPECT_TRUE(testing::is_ink(pixel_at(rendered.image, on_axis)));
  const Rgba8 right = pixel_at(rendered.image, area.to_pixel(5, -30));
  EXPECT_GT(right.r, right.b);  // reddish
  EXPECT_LT(right.b, 250);
  const Rgba8 left = pixel_at(rendered.image, area.to_pixel(-55, -15));
  EXPECT_TRUE(testing::is_white(left));
}

TEST_F(SpectrumTest, RealRangeAlwaysContainsTheImaginaryAxis) {
  SpectrumFigure figure = three_points();
  figure.series[0].real = {-80, -40, -30};  // all stable
  const RenderedFigure rendered = renderer.render(figure, {700, 500, 1});
  EXPECT_GE(rendered.layout.plots[0].x.data_max, 0.0);
}

TEST_F(SpectrumTest, MismatchedLengthsAreAClearError) {
  SpectrumFigure figure = three_points();
  figure.series[0].imag.pop_back();
  EXPECT_THROW(renderer.render(figure), PlotError);
}

}  // namespace
}  // namespace imr::plots
