#include "plots/text.h"

#include <gtest/gtest.h>

#include "plots/error.h"
#include "plots/renderer.h"
#include "test_support.h"

namespace imr::plots {
namespace {

using testing::count_ink;

TEST(Markup, GreekNamesAndUtf8GiveTheSameLetters) {
  EXPECT_EQ(parse_markup("\\omega\\psi"), parse_markup("ωψ"));
  ASSERT_EQ(parse_markup("\\psi").size(), 1u);
  EXPECT_EQ(parse_markup("\\psi")[0].codepoint, U'ψ');
}

TEST(Markup, HatMarkupAndCombiningCircumflexAgree) {
  const auto named = parse_markup("\\hat{\\omega}_r");
  EXPECT_EQ(named, parse_markup("ω\u0302_r"));
  ASSERT_EQ(named.size(), 2u);
  EXPECT_TRUE(named[0].hat);
  EXPECT_EQ(named[1].level, ScriptLevel::subscript);
}

TEST(Markup, SubscriptTakesOneCharacterOrAGroup) {
  const auto single = parse_markup("T_L2");
  ASSERT_EQ(single.size(), 3u);
  EXPECT_EQ(single[1].level, ScriptLevel::subscript);
  EXPECT_EQ(single[2].level, ScriptLevel::normal);
  const auto group = parse_markup("x_{12}");
  ASSERT_EQ(group.size(), 3u);
  EXPECT_EQ(group[1].level, ScriptLevel::subscript);
  EXPECT_EQ(group[2].level, ScriptLevel::subscript);
}

TEST(Markup, EscapesGiveLiteralCharacters) {
  const auto glyphs = parse_markup("a\\_b");
  ASSERT_EQ(glyphs.size(), 3u);
  EXPECT_EQ(glyphs[1].codepoint, U'_');
}

TEST(Markup, UnknownNameIsAClearError) {
  try {
    parse_markup("\\omgea");
    FAIL() << "no exception";
  } catch (const PlotError& error) {
    EXPECT_NE(std::string(error.what()).find("omgea"), std::string::npos);
  }
}

TEST(Markup, UnclosedGroupIsAnError) { EXPECT_THROW(parse_markup("x_{12"), PlotError); }

TEST(Font, MissingFontFileIsAClearError) {
  try {
    Font font("/no/such/font.ttf");
    FAIL() << "no exception";
  } catch (const PlotError& error) {
    EXPECT_NE(std::string(error.what()).find("/no/such/font.ttf"), std::string::npos);
  }
}

TEST(Font, RendererWithMissingFontIsAClearError) {
  RendererOptions options;
  options.font_path = "/no/such/font.ttf";
  EXPECT_THROW(Renderer renderer(options), PlotError);
}

// Topmost row with ink in a bitmap, or height when empty.
int top_ink_row(const TextBitmap& bitmap) {
  for (int y = 0; y < bitmap.height; ++y)
    for (int x = 0; x < bitmap.width; ++x)
      if (bitmap.alpha[y * bitmap.width + x] > 64) return y;
  return bitmap.height;
}
int bottom_ink_row(const TextBitmap& bitmap) {
  for (int y = bitmap.height - 1; y >= 0; --y)
    for (int x = 0; x < bitmap.width; ++x)
      if (bitmap.alpha[y * bitmap.width + x] > 64) return y;
  return -1;
}

TEST(Font, HatSitsAboveTheLetter) {
  Font font(default_font_path);
  const TextBitmap plain = font.rasterize("\\omega", 40);
  const int plain_top = top_ink_row(plain) - plain.baseline;
  const TextBitmap hatted = font.rasterize("\\hat{\\omega}", 40);
  const int hatted_top = top_ink_row(hatted) - hatted.baseline;
  // The omega is x-height (~0.55 em); the hat adds ink clearly above it.
  EXPECT_LT(hatted_top, plain_top - 6);
}

TEST(Font, SubscriptDropsBelowTheBaseline) {
  Font font(default_font_path);
  const TextBitmap subscripted = font.rasterize("T_L", 40);
  EXPECT_GT(bottom_ink_row(subscripted), subscripted.baseline + 4);
  const TextBitmap plain = font.rasterize("TL", 40);
  EXPECT_LE(bottom_ink_row(plain), plain.baseline);
}

TEST(Font, MinusSignIsWiderThanAHyphen) {
  Font font(default_font_path);
  EXPECT_GT(font.rasterize("\u22121", 40).width, font.rasterize("-1", 40).width);
}

class TextOnCanvas : public ::testing::Test {
 protected:
  Renderer renderer;
};

TEST_F(TextOnCanvas, InkLiesInsideTheReturnedBoxAndNowhereElse) {
  Canvas canvas = renderer.canvas(320, 120);
  const Rect box = canvas.text("T_L = \\hat{\\psi}_r", 28, colors::black,
                               {{40, 60}, HorizontalAlign::left, VerticalAlign::baseline});
  const Image image = canvas.finish();
  EXPECT_GT(count_ink(image, box), 50);
  const int everywhere = count_ink(image, {0, 0, 320, 120});
  EXPECT_EQ(everywhere, count_ink(image, box));
}

TEST_F(TextOnCanvas, LetterLIsUprightAndNotMirrored) {
  Canvas canvas = renderer.canvas(100, 100);
  const Rect box = canvas.text("L", 60, colors::black, {{50, 50}, HorizontalAlign::centre, VerticalAlign::middle});
  const Image image = canvas.finish();
  // Quadrants of the ink's own bounding box.
  Rect ink{1e9, 1e9, -1e9, -1e9};
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (testing::is_ink(image.pixel(x, y)))
        ink = {std::min(ink.x0, double(x)), std::min(ink.y0, double(y)), std::max(ink.x1, x + 1.0),
               std::max(ink.y1, y + 1.0)};
  ASSERT_TRUE(box.contains({ink.x0, ink.y0}) && box.contains({ink.x1 - 1, ink.y1 - 1}));
  const Point c = ink.centre();
  EXPECT_GT(count_ink(image, {ink.x0, ink.y0, c.x, c.y}), 0);   // stem, top
  EXPECT_GT(count_ink(image, {ink.x0, c.y, c.x, ink.y1}), 0);   // stem, bottom
  EXPECT_GT(count_ink(image, {c.x, c.y, ink.x1, ink.y1}), 0);   // foot
  EXPECT_EQ(count_ink(image, {c.x, ink.y0, ink.x1, c.y}), 0);   // nothing top right
}

TEST_F(TextOnCanvas, VerticalTextReadsUpwards) {
  Canvas canvas = renderer.canvas(100, 100);
  canvas.text("L", 60, colors::black,
              {{50, 50}, HorizontalAlign::centre, VerticalAlign::middle, TextDirection::vertical_up});
  const Image image = canvas.finish();
  Rect ink{1e9, 1e9, -1e9, -1e9};
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if (testing::is_ink(image.pixel(x, y)))
        ink = {std::min(ink.x0, double(x)), std::min(ink.y0, double(y)), std::max(ink.x1, x + 1.0),
               std::max(ink.y1, y + 1.0)};
  const Point c = ink.centre();
  // Turned a quarter anticlockwise, the stem lies along the bottom and the
  // foot points up on the right: the top-left quadrant stays empty.
  EXPECT_EQ(count_ink(image, {ink.x0, ink.y0, c.x, c.y}), 0);
  EXPECT_GT(count_ink(image, {ink.x0, c.y, c.x, ink.y1}), 0);
  EXPECT_GT(count_ink(image, {c.x, ink.y0, ink.x1, c.y}), 0);
}

}  // namespace
}  // namespace imr::plots
