#include "plots/canvas.h"

#include <gtest/gtest.h>

#include <cmath>

#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

class CanvasTest : public ::testing::Test {
 protected:
  Renderer renderer;
};

TEST_F(CanvasTest, FilledRectangleLandsWhereAsked) {
  Canvas canvas = renderer.canvas(40, 30);
  canvas.fill_rect({10, 5, 20, 25}, Color(1, 0, 0));
  const Image image = canvas.finish();
  EXPECT_EQ(image.pixel(15, 15), (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(image.pixel(10, 5), (Rgba8{255, 0, 0, 255}));   // top-left pixel is inside
  EXPECT_EQ(image.pixel(9, 15), (Rgba8{255, 255, 255, 255}));
  EXPECT_EQ(image.pixel(15, 4), (Rgba8{255, 255, 255, 255}));  // rows count from the top
  EXPECT_EQ(image.pixel(15, 25), (Rgba8{255, 255, 255, 255}));
}

TEST_F(CanvasTest, ImageIsOpaque) {
  Canvas canvas = renderer.canvas(8, 8);
  canvas.fill_rect({0, 0, 4, 4}, Color(0, 0, 1, 0.5f));
  const Image image = canvas.finish();
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) EXPECT_EQ(image.pixel(x, y).a, 255);
}

TEST_F(CanvasTest, OverlappingSegmentsOfOneLineDoNotDarkenIt) {
  // A translucent line doubling back on itself many times: every pixel must
  // be blended once, as if it were a single stroke.
  std::vector<Point> zigzag;
  for (int i = 0; i < 40; ++i) zigzag.push_back({20.0 + (i % 2) * 60, 30});
  Canvas canvas = renderer.canvas(100, 60);
  canvas.stroke_polyline(zigzag, {Color(0, 0, 0, 0.5f), 8});
  const Image image = canvas.finish();
  const Rgba8 centre = image.pixel(50, 30);
  EXPECT_NEAR(centre.r, 128, 2);
}

TEST_F(CanvasTest, LineEdgesAreAntialiased) {
  Canvas canvas = renderer.canvas(60, 60);
  canvas.stroke_polyline(std::vector<Point>{{5, 5}, {55, 40}}, {colors::black, 3});
  const Image image = canvas.finish();
  int partial = 0;
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 60; ++x) {
      const int v = image.pixel(x, y).r;
      partial += v > 20 && v < 235;
    }
  EXPECT_GT(partial, 40);
}

TEST_F(CanvasTest, ClipKeepsDrawingInside) {
  Canvas canvas = renderer.canvas(50, 50);
  canvas.set_clip({10, 10, 30, 30});
  canvas.fill_rect({0, 0, 50, 50}, colors::black);
  canvas.stroke_polyline(std::vector<Point>{{0, 45}, {50, 45}}, {colors::black, 4});
  canvas.clear_clip();
  const Image image = canvas.finish();
  EXPECT_EQ(testing::count_ink(image, {0, 0, 50, 50}), 20 * 20);
}

TEST_F(CanvasTest, MarkersAreRoundAndCentred) {
  Canvas canvas = renderer.canvas(40, 40);
  const Point centre{20, 20};
  const Color fill(0, 0, 0);
  canvas.markers({&centre, 1}, {&fill, 1}, 8, MarkerShape::circle, colors::black, 0);
  const Image image = canvas.finish();
  EXPECT_EQ(image.pixel(20, 20).r, 0);
  EXPECT_EQ(image.pixel(26, 20).r, 0);   // inside the radius
  EXPECT_EQ(image.pixel(26, 26).r, 255); // outside it, on the diagonal
  EXPECT_EQ(image.pixel(30, 20).r, 255);
}

}  // namespace
}  // namespace imr::plots
