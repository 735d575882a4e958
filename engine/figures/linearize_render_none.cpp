// Built when the plots library is off: no linearization images.
#include "engine/figures/render.h"

#include <iostream>

namespace imr::engine {

std::vector<std::string> render_linear_directory(const std::filesystem::path&, bool quiet) {
  if (!quiet) std::cerr << "imrobust: built without plots (IMROBUST_PLOTS=OFF); no images drawn\n";
  return {};
}

}  // namespace imr::engine
