// An image that cannot be written is a failure, not "no images drawn"
// (issue 15, item 8: some were drawn, the message said none, exit 0). A
// directory where outcomes.png belongs makes its rename fail after map.png
// was written.
#include <gtest/gtest.h>

#include <filesystem>

#include <nlohmann/json.hpp>

#include "cli_support.h"

namespace {

namespace fs = std::filesystem;

TEST(ImageWrite, AFailedImageIsExitOneNamingTheImagesDrawn) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "study.toml",
                        "[study]\nname = \"images\"\n[grid]\nspeed = [0.05, 0.1]\ntorque = [-0.5, 0.5]\n[mc]\n"
                        "samples = 2\n[run]\nduration = 0.2\n");
  const fs::path out = dir / "out";
  fs::create_directories(out / "outcomes.png");
  const auto r = imr::test::run_imrobust({"run", (dir / "study.toml").string(), "--out", out.string(), "--quiet"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("imrobust: error: cannot rename"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("outcomes.png"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 image(s) drawn before it: map.png"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("no images drawn"), std::string::npos) << r.err;
  // The manifest lists what is on disk: map.png, not outcomes.png.
  const nlohmann::json files = nlohmann::json::parse(imr::test::read_file(out / "manifest.json"))["files"];
  EXPECT_NE(std::find(files.begin(), files.end(), "map.png"), files.end()) << files;
  EXPECT_EQ(std::find(files.begin(), files.end(), "outcomes.png"), files.end()) << files;
  EXPECT_TRUE(fs::exists(out / "map.png"));
  EXPECT_TRUE(fs::exists(out / "map.csv"));
}

}  // namespace
