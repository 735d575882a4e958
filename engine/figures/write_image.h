// Writing one image of a result directory, for both renderers.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/figures/render.h"
#include "plots/figure.h"
#include "plots/png_io.h"

namespace imr::engine {

// Writes `r` as DIR/NAME and adds NAME to `written`; an image that cannot be
// written is ImageWriteError naming the images written before it.
inline void write_image(const std::filesystem::path& dir, const std::string& name, const plots::RenderedFigure& r,
                        std::vector<std::string>& written) {
  try {
    plots::write_png(dir / name, r.image);
  } catch (const std::exception& e) {
    throw ImageWriteError(e.what(), written);
  }
  written.push_back(name);
}

}  // namespace imr::engine
