// The map figures of imrobust linearize, built from a result directory's
// linear_map.csv and manifest.json without drawing them, so that their
// titles and layout can be checked (tests/engine/linear_figures_test.cpp).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "plots/figure.h"

namespace imr::engine {

struct LinearFigure {
  std::string file;  // linear_class.png, linear_mc.png, linear_map.png, linear_map_LABEL.png
  imrobust::plots::MapFigure figure;
  imrobust::plots::ImageOptions options;
};

// Empty without linear_map.csv (or with fewer than two speeds or torques).
std::vector<LinearFigure> linear_map_figures(const std::filesystem::path& dir);

}  // namespace imr::engine
