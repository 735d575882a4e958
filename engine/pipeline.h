// What every command starts with, written once: load the study or report
// its problems, and the manifest's head. The output directory's contract is
// engine/out_dir.h; drawing the images, engine/cmd/images.h.
#pragma once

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

}  // namespace imr::engine
