#include "plots/png_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "plots/error.h"
#include "test_support.h"

namespace imr::plots {
namespace {

Image gradient(int width, int height, bool opaque) {
  Image image(width, height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.set_pixel(x, y, {std::uint8_t(x * 7), std::uint8_t(y * 11), std::uint8_t(x ^ y),
                             std::uint8_t(opaque ? 255 : (x + y) * 5)});
  return image;
}

TEST(PngIo, OpaqueImageRoundTripsExactly) {
  const Image image = gradient(37, 23, true);
  const auto path = testing::temp_path("opaque.png");
  write_png(path, image);
  EXPECT_EQ(read_png(path), image);
  std::filesystem::remove(path);
}

TEST(PngIo, TranslucentImageKeepsAlpha) {
  const Image image = gradient(16, 9, false);
  const auto path = testing::temp_path("alpha.png");
  write_png(path, image);
  EXPECT_EQ(read_png(path), image);
  std::filesystem::remove(path);
}

TEST(PngIo, WriteLeavesNoTemporaryFileBehind) {
  const auto directory = testing::temp_path("atomic_dir");
  std::filesystem::create_directories(directory);
  write_png(directory / "a.png", gradient(4, 4, true));
  write_png(directory / "a.png", gradient(5, 5, true));  // replaces the first
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(directory)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
  EXPECT_EQ(read_png(directory / "a.png").width, 5);
  std::filesystem::remove_all(directory);
}

TEST(PngIo, UnwritableDirectoryIsAnError) {
  EXPECT_THROW(write_png("/nonexistent-directory/x.png", gradient(2, 2, true)), PlotError);
}

TEST(PngIo, ReadingGarbageIsAnErrorNotACrash) {
  const auto path = testing::temp_path("garbage.png");
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    std::fputs("this is not a PNG file", f);
    std::fclose(f);
  }
  EXPECT_THROW(read_png(path), PlotError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace imr::plots
