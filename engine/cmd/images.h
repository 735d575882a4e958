// The last step of every command that writes results: the images, drawn
// from the files just written and listed in the manifest.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace imr::engine {

// Draws a result directory's images with `draw` (render_directory or
// render_linear_directory) and lists them in its manifest (rewritten).
// The CSVs are the result: no renderer (no GL, no font) is a warning and
// true; an image that could not be written is an error naming the images
// that were (they stay listed) and false, for exit 1.
bool draw_into_manifest(const std::filesystem::path& dir, nlohmann::json& manifest,
                        const std::function<std::vector<std::string>()>& draw);

}  // namespace imr::engine
