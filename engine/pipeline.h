// The steps every command shares, written once: load the study or report
// its problems, the manifest's head, the images listed in the manifest. The
// output directory's contract is engine/out_dir.h.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/records.h"
#include "engine/study.h"

namespace imr::engine {

// Loads a study (the built-in one when `path` is empty); on problems prints
// them, each FILE:LINE:COL: key: reason, and a count, and returns nothing
// (the caller exits 2). `src` receives what merge needs to load it again.
std::optional<Study> load_or_report(const std::string& path, const std::vector<std::string>& sets,
                                    StudySource* src = nullptr);
// The same for a study given as text (merge: the study as the shards
// recorded it).
std::optional<Study> load_or_report(const StudySource& src);

// The keys every manifest starts with: the tool, the command, the study as
// resolved, its file and overrides, the observers' labels.
nlohmann::json manifest_head(const Study& st, const std::string& command);

// Draws a result directory's images with `draw` (render_directory or
// render_linear_directory) and lists them in its manifest (rewritten).
// The CSVs are the result: no renderer (no GL, no font) is a warning and
// true; an image that could not be written is an error naming the images
// that were (they stay listed) and false, for exit 1.
bool draw_into_manifest(const std::filesystem::path& dir, nlohmann::json& manifest,
                        const std::function<std::vector<std::string>()>& draw);

}  // namespace imr::engine
