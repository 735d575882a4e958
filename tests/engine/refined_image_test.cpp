// A refined map (adaptive.coarse) marks its filled cells: map.png differs
// from the same map with every cell marked computed, and only by the hatch
// strokes (light pixels over the colour map), and rendering is repeatable.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "cli_support.h"
#include "plots/png_io.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::write_file;

TEST(RefinedImage, FilledCellsAreHatchedAndOnlyThey) {
  const fs::path dir = imr::test::scratch_dir();
  write_file(dir / "study.toml",
             "[study]\nname = \"hatch\"\n[grid]\nspeed = { from = -0.2, to = 0.2, steps = 9 }\n"
             "torque = { from = -0.8, to = 0.8, steps = 9 }\n[mc]\nsamples = 8\n[uncertainty]\nRs = { uniform = 0.3 }\n"
             "[run]\nduration = 0.3\n[adaptive]\ncoarse = 2\n[[observers]]\nlabel = \"classical\"\nk_c = 0.0\n");
  const fs::path out = dir / "out";
  const auto r = run_imrobust({"run", (dir / "study.toml").string(), "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string map = read_file(out / "map.csv");
  std::size_t filled = 0;
  for (const auto& row : imr::test::read_csv(out / "map.csv")) filled += row.at("computed") == "0";
  ASSERT_GT(filled, 0u) << "nothing filled: the test draws no hatch";
  const imr::plots::Image hatched = imr::plots::read_png(out / "map.png");
  ASSERT_EQ(run_imrobust({"render", out.string()}).status, 0);
  const imr::plots::Image again = imr::plots::read_png(out / "map.png");
  EXPECT_TRUE(hatched.rgba == again.rgba) << "rendering the same map.csv twice";

  // Every row marked computed: the column is the second to last.
  std::istringstream in(map);
  std::string line, all_computed;
  std::getline(in, line);
  all_computed = line + "\n";
  while (std::getline(in, line)) {
    const std::size_t last = line.rfind(','), before = line.rfind(',', last - 1);
    all_computed += line.substr(0, before + 1) + "1" + line.substr(last) + "\n";
  }
  write_file(out / "map.csv", all_computed);
  ASSERT_EQ(run_imrobust({"render", out.string()}).status, 0);
  const imr::plots::Image plain = imr::plots::read_png(out / "map.png");
  ASSERT_EQ(plain.width, hatched.width);
  ASSERT_EQ(plain.height, hatched.height);
  int differ = 0, lighter = 0;
  for (int y = 0; y < plain.height; ++y)
    for (int x = 0; x < plain.width; ++x) {
      const auto a = hatched.pixel(x, y), b = plain.pixel(x, y);
      if (a.r == b.r && a.g == b.g && a.b == b.b) continue;
      ++differ;
      lighter += int(a.r) + a.g + a.b > int(b.r) + b.g + b.b;
    }
  EXPECT_GT(differ, 200) << "no hatch drawn";
  // The strokes are white with a dark halo: mostly lighter than the map.
  EXPECT_GT(lighter, differ / 3);
}

}  // namespace
