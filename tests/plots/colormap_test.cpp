#include "plots/colormap.h"

#include <gtest/gtest.h>

#include "test_support.h"

namespace imr::plots {
namespace {

using testing::to_rgba8;

TEST(Colormap, ViridisEndsAreDarkPurpleAndYellow) {
  EXPECT_EQ(to_rgba8(Color(Colormap::viridis().at(0))), (Rgba8{68, 1, 84, 255}));
  EXPECT_EQ(to_rgba8(Color(Colormap::viridis().at(1))), (Rgba8{253, 231, 37, 255}));
}

TEST(Colormap, CividisEndsAreNavyAndYellow) {
  EXPECT_EQ(to_rgba8(Color(Colormap::cividis().at(0))), (Rgba8{0, 34, 78, 255}));
  const Rgba8 top = to_rgba8(Color(Colormap::cividis().at(1)));
  EXPECT_GT(top.r, 240);
  EXPECT_GT(top.g, 220);
  EXPECT_LT(top.b, 80);
}

TEST(Colormap, SequentialMapsGetLighterMonotonically) {
  for (const Colormap* map : {&Colormap::viridis(), &Colormap::cividis()}) {
    double previous = -1;
    for (const Rgb& c : map->table()) {
      const double luminance = 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
      EXPECT_GT(luminance, previous - 1e-3);
      previous = luminance;
    }
  }
}

TEST(Colormap, DivergingIsBlueBelowWhiteAtCentreRedAbove) {
  const Colormap& map = Colormap::diverging();
  const Rgb low = map.at(0.05), mid = map.at(0.5), high = map.at(0.95);
  EXPECT_GT(low.b, low.r);
  EXPECT_GT(high.r, high.b);
  EXPECT_GT(mid.r, 0.9f);
  EXPECT_GT(mid.g, 0.9f);
  EXPECT_GT(mid.b, 0.9f);
}

TEST(Colormap, OutOfRangeAndNanClamp) {
  const Colormap& map = Colormap::viridis();
  EXPECT_EQ(to_rgba8(Color(map.at(-3))), to_rgba8(Color(map.at(0))));
  EXPECT_EQ(to_rgba8(Color(map.at(7))), to_rgba8(Color(map.at(1))));
  EXPECT_EQ(to_rgba8(Color(map.at(std::nan("")))), to_rgba8(Color(map.at(0))));
}

}  // namespace
}  // namespace imr::plots
