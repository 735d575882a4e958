// Result files: written atomically (temp file + rename) so an interrupted
// run never leaves a half-written file, and the manifest beside them.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "engine/run.h"

namespace imr::engine {

// Writes `text` to `path` through a temporary file in the same directory.
void write_atomically(const std::filesystem::path& path, const std::string& text);
// The same for a file too large to hold in memory: `fill` streams it out.
void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& fill);

// Build facts: version, compiler, resolved flags, lanes, and a hash of the
// executable itself (the version does not change with every edit; the
// binary does), so results of another build are never taken for this one's.
nlohmann::json build_info(const Study& st);

// `imrobust --version`: the version and the build (compiler, flags, the
// lane types a study may choose, MPI).
std::string version_text(bool mpi);

// 16 hex digits of FNV-1a 64: stable across runs and machines, unlike
// std::hash; it names things, it guards against no adversary.
std::string hash_hex(std::string_view bytes);

// The manifest of a run: what was asked, what ran, how long it took. Facts
// that change between identical runs (threads, timings) live under "run".
// The instances a map rests on: sensorless (observer x sample) and the
// sensored run of each computed cell.
struct InstanceCounts {
  long long sensorless = 0, sensored = 0;
};
// Every sample of every observer in `n_cells` cells.
InstanceCounts dense_instances(const Study& st, std::size_t n_cells);
// `run` is the "run" section (see run_section). `instances`: those the map
// rows used (dense_instances unless adaptive).
nlohmann::json run_manifest(const Study& st, const InstanceCounts& instances, std::size_t n_cells,
                            const std::string& command, const std::vector<std::string>& files, bool complete,
                            const nlohmann::json& run);
nlohmann::json run_section(const Study& st, const InstanceCounts& instances, const RunStats& stats);

}  // namespace imr::engine
