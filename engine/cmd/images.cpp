#include "engine/cmd/images.h"

#include <iostream>

#include "engine/figures/render.h"
#include "engine/output.h"

namespace imr::engine {

bool draw_into_manifest(const std::filesystem::path& dir, nlohmann::json& manifest,
                        const std::function<std::vector<std::string>()>& draw) {
  std::vector<std::string> pngs;
  bool ok = true;
  try {
    pngs = draw();
  } catch (const ImageWriteError& e) {
    pngs = e.written;
    ok = false;
    std::cerr << "imrobust: error: " << e.what() << " (" << pngs.size() << " image(s) drawn before it";
    for (std::size_t k = 0; k < pngs.size(); ++k) std::cerr << (k ? ", " : ": ") << pngs[k];
    std::cerr << ")\n";
  } catch (const std::exception& e) {
    std::cerr << "imrobust: warning: no images drawn: " << e.what() << "\n";
  }
  if (!pngs.empty()) {
    for (const std::string& p : pngs) manifest["files"].push_back(p);
    write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
  }
  return ok;
}

}  // namespace imr::engine
