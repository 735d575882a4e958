// Built when the plots library is off: rendering is a no-op with a note.
#include <iostream>

#include "engine/figures/render.h"

namespace imr::engine {

bool rendering_available() { return false; }

std::vector<std::string> render_directory(const std::filesystem::path&, bool quiet) {
  if (!quiet) std::cerr << "imrobust: built without plots (IMROBUST_PLOTS=OFF); no images drawn\n";
  return {};
}

}  // namespace imr::engine
