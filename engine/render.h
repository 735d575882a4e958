// Map images drawn from a result directory's CSV files (the CSV is the
// source of truth; this only reads it). Without the plots library it draws
// nothing and says so.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace imr::engine {

// Draws every PNG for the CSVs in `dir`; returns the file names written.
std::vector<std::string> render_directory(const std::filesystem::path& dir, bool quiet);
bool rendering_available();

}  // namespace imr::engine
