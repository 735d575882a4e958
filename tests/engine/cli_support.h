// Running the imrobust executable from tests: exit status, stderr, and a
// scratch directory per test.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace imr::test {

struct CommandResult {
  int status = -1;
  std::string out, err;
};

// Runs IMROBUST_EXE with the arguments (each shell-quoted).
CommandResult run_imrobust(const std::vector<std::string>& args);

// A fresh empty directory under the system temp dir, named after the test.
std::filesystem::path scratch_dir();

void write_file(const std::filesystem::path& p, const std::string& text);
std::string read_file(const std::filesystem::path& p);

}  // namespace imr::test
