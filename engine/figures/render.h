// Map images drawn from a result directory's CSV files (the CSV is the
// source of truth; this only reads it). Without the plots library it draws
// nothing and says so.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace imr::engine {

// An image that could not be written (a full disk, a directory in the
// way), after `written` were: not a missing renderer, a failure.
struct ImageWriteError : std::runtime_error {
  std::vector<std::string> written;
  ImageWriteError(const std::string& what, std::vector<std::string> done)
      : std::runtime_error(what), written(std::move(done)) {}
};

// Draws every PNG for the CSVs in `dir`; returns the file names written.
std::vector<std::string> render_directory(const std::filesystem::path& dir, bool quiet);
// Draws linear_map*.png and spectra*.png from the CSVs of `dir` (nothing when
// neither file is there or the plots library is not built); returns the names.
std::vector<std::string> render_linear_directory(const std::filesystem::path& dir, bool quiet);
bool rendering_available();

}  // namespace imr::engine
