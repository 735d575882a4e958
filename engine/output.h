// Result files: written atomically (temp file + rename) so an interrupted
// run never leaves a half-written file, and the manifest beside them.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/run.h"

namespace imr::engine {

// Writes `text` to `path` through a temporary file in the same directory.
void write_atomically(const std::filesystem::path& path, const std::string& text);

// Build facts: version, compiler, resolved flags.
nlohmann::json build_info(const Study& st);

// The manifest of a run: what was asked, what ran, how long it took. Facts
// that change between identical runs (threads, timings) live under "run".
nlohmann::json run_manifest(const Study& st, const RunResult& run, const std::string& command,
                            const std::vector<std::string>& files);

}  // namespace imr::engine
