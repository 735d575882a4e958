#include "engine/out_dir.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

namespace imr::engine {

namespace fs = std::filesystem;

DirResults read_dir_results(const fs::path& dir) {
  DirResults r;
  std::error_code ec;
  const fs::path m = dir / "manifest.json";
  if (!fs::exists(m, ec)) return r;
  r.manifest = true;
  std::ifstream in(m, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, false);
  if (!j.is_object() || !j.contains("command") || !j["command"].is_string()) {
    r.problem = j.is_discarded() ? "not JSON" : "no \"command\"";
    return r;
  }
  r.command = j["command"].get<std::string>();
  if (j.contains("study_name") && j["study_name"].is_string()) r.study_name = j["study_name"].get<std::string>();
  if (j.contains("files") && j["files"].is_array())
    for (const nlohmann::json& f : j["files"])
      if (f.is_string() && !f.get<std::string>().empty() && f.get<std::string>().find('/') == std::string::npos &&
          f.get<std::string>() != "." && f.get<std::string>() != "..")
        r.files.push_back(f.get<std::string>());
  return r;
}

std::string results_text(const DirResults& r) {
  if (!r.problem.empty()) return "a manifest.json that is not imrobust's (" + r.problem + ")";
  return "the results of imrobust " + r.command + (r.study_name.empty() ? "" : " of study '" + r.study_name + "'");
}

void check_output_dir(const fs::path& dir, const std::string& command, const std::vector<std::string>& writes,
                      bool force) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec)) throw OutDirRefusal(dir.string() + " is not a directory");
  if (force) return;
  const DirResults r = read_dir_results(dir);
  if (r.manifest && (r.command != command || !r.problem.empty()))
    throw OutDirRefusal(dir.string() + " holds " + results_text(r) + "; choose another --out, or --force to replace them");
  if (!r.manifest)
    for (const std::string& f : writes)
      if (fs::exists(dir / f, ec))
        throw OutDirRefusal(dir.string() + " holds a " + f + " that no manifest.json of imrobust claims" +
                            "; choose another --out, or --force to replace it");
}

void create_writable_dir(const fs::path& dir) {
  std::error_code ec;
  const bool existed = fs::exists(dir, ec);
  fs::create_directories(dir, ec);
  if (ec) throw OutDirRefusal("cannot create the output directory " + dir.string() + ": " + ec.message());
  if (!fs::is_directory(dir, ec)) throw OutDirRefusal(dir.string() + " is not a directory");
  const fs::path probe = dir / (".imrobust-probe-" + std::to_string(::getpid()));
  std::FILE* f = std::fopen(probe.c_str(), "w");
  int err = f ? 0 : errno;
  if (f && (std::fputs("x", f) < 0 || std::fflush(f) != 0)) err = errno;
  if (f) std::fclose(f);
  fs::remove(probe, ec);
  if (err != 0) {
    if (!existed) fs::remove(dir, ec);
    throw OutDirRefusal("the output directory " + dir.string() + " is not writable: " + std::strerror(err));
  }
}

namespace {

bool all_digits(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

// The names write_atomically, write_png and create_writable_dir give their
// scratch files.
bool is_scratch_name(const std::string& n) {
  const std::size_t tmp = n.rfind(".tmp");
  if (n.size() > 1 && n[0] == '.' && tmp != std::string::npos && tmp > 0 && all_digits(n.substr(tmp + 4))) return true;
  const std::size_t png = n.rfind(".png.tmp.");
  if (png != std::string::npos && all_digits(n.substr(png + 9))) return true;
  return n.rfind(".imrobust-probe-", 0) == 0 && all_digits(n.substr(16));
}

}  // namespace

void remove_stale_scratch(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file(ec) && is_scratch_name(it->path().filename().string())) fs::remove(it->path(), ec);
}

void claim_output_dir(const fs::path& dir, const std::string& command, const std::vector<std::string>& writes,
                      bool force) {
  check_output_dir(dir, command, writes, force);
  std::error_code ec;
  if (force && fs::is_directory(dir, ec)) {
    const DirResults r = read_dir_results(dir);
    for (const std::string& f : r.files) fs::remove(dir / f, ec);
    if (r.command == "run") fs::remove(dir / "cells.jsonl", ec);  // their records, never listed
    if (r.command == "linearize") fs::remove(dir / "linear.jsonl", ec);
    for (const std::string& f : writes) fs::remove(dir / f, ec);
    fs::remove(dir / "manifest.json", ec);
  }
  create_writable_dir(dir);
  remove_stale_scratch(dir);
}

}  // namespace imr::engine
