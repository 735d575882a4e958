#include "engine/output.h"

#include <cerrno>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <vector>
#include <stdexcept>
#include <unistd.h>

#include "engine/durable.h"
#include "engine/map.h"
#include "engine/pipeline.h"

#ifndef IMROBUST_VERSION
#define IMROBUST_VERSION "unknown"
#endif
#ifndef IMROBUST_FLAGS_STRING
#define IMROBUST_FLAGS_STRING "unknown"
#endif

namespace imr::engine {

void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& fill) {
  // Built by append: GCC 12 warns (-Wrestrict, a false positive) on
  // "literal" + std::string&&.
  std::string name = ".";
  name.append(path.filename().string()).append(".tmp").append(std::to_string(::getpid()));
  const std::filesystem::path tmp = path.parent_path() / name;
  // Whatever fails (a full disk, fill throwing), the scratch file goes.
  struct Scratch {
    const std::filesystem::path& p;
    bool keep = false;
    ~Scratch() {
      std::error_code ec;
      if (!keep) std::filesystem::remove(p, ec);
    }
  } scratch{tmp};
  const auto failed = [&](int err) {
    return std::runtime_error("cannot write " + tmp.string() + ": " + (err ? std::strerror(err) : "write error"));
  };
  {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw failed(errno);
    fill(out);
    out.flush();
    if (!out) throw failed(errno);
    out.close();
    if (!out) throw failed(errno);
  }
  // The bytes on disk before the name points at them, then the rename
  // itself: after a power loss the file is the old one or the whole new one.
  sync_path(tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp.string() + " to " + path.string() + ": " + ec.message());
  scratch.keep = true;
  sync_parent(path);
}

void write_atomically(const std::filesystem::path& path, const std::string& text) {
  write_atomically(path, [&](std::ostream& out) { out << text; });
}

namespace {

constexpr std::uint64_t kFnvBasis = 14695981039346656037ull;

std::uint64_t fnv1a(std::string_view bytes, std::uint64_t h) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

const std::string& executable_hash() {
  static const std::string h = [] {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    if (!in) return std::string("unknown");
    std::uint64_t v = kFnvBasis;
    std::vector<char> chunk(1 << 16);  // streamed: the binary is megabytes
    while (in.read(chunk.data(), std::streamsize(chunk.size())) || in.gcount() > 0)
      v = fnv1a(std::string_view(chunk.data(), std::size_t(in.gcount())), v);
    return hex(v);
  }();
  return h;
}

}  // namespace

std::string hash_hex(std::string_view bytes) { return hex(fnv1a(bytes, kFnvBasis)); }

nlohmann::json build_info(const Study& st) {
  return {{"version", IMROBUST_VERSION},
          {"executable_fnv1a", executable_hash()},
          {"compiler", std::string("GCC ") + __VERSION__},
          {"flags", IMROBUST_FLAGS_STRING},
          {"precision", st.precision == Precision::f64 ? "double" : "float"},
          {"lane_width", st.lanes},
          {"lane_type", lane_type_name(st.precision, st.lanes)}};
}

std::string version_text(bool mpi) {
  return std::string("imrobust ") + IMROBUST_VERSION + "\ncompiler: GCC " + __VERSION__ + "\nflags: " +
         IMROBUST_FLAGS_STRING + "\nlanes: " + lane_type_name(Precision::f64, 1) + ", " +
         lane_type_name(Precision::f64, 8) + " (default), " + lane_type_name(Precision::f64, 16) + ", " +
         lane_type_name(Precision::f32, 1) + ", " + lane_type_name(Precision::f32, 16) + " (default), " +
         lane_type_name(Precision::f32, 32) + "\nMPI: " + (mpi ? "yes (mpirun -np N imrobust run)" : "no");
}

nlohmann::json run_section(const Study& st, const InstanceCounts& instances, const RunStats& stats) {
  const long long instance_steps = (instances.sensorless + instances.sensored) * st.steps;
  // A resumed run computes only the missing cells: its rate is of those.
  const long long computed = stats.instances_computed * st.steps;
  return {{"threads", stats.threads},
          {"wall_time_s", stats.wall_seconds},
          {"instance_steps", instance_steps},
          {"instance_steps_computed", computed},
          {"instance_steps_per_s", stats.wall_seconds > 0 ? double(computed) / stats.wall_seconds : 0.0},
          {"instance_steps_executed", stats.steps_executed},
          {"lane_steps", stats.lane_steps_run},
          {"live_lane_fraction",
           stats.lane_steps_run > 0 ? double(stats.lane_steps_live) / double(stats.lane_steps_run) : 0.0},
          {"note", "instance_steps counts every instance of the study over the whole horizon (one control period "
                   "with its plant sub-steps), instance_steps_computed those of the cells this run computed (a "
                   "resume computes only the missing ones; the rate is of those); an instance that diverges is "
                   "released within 256 samples and its block's live lanes packed with others (lane compaction), "
                   "see instance_steps_executed; lane_steps are the kernel's lanes over the samples their blocks "
                   "ran (lanes frozen until their release and the lanes padding a job's last block included), "
                   "live_lane_fraction the part of them an instance was live in"}};
}

InstanceCounts dense_instances(const Study& st, std::size_t n_cells) {
  return {(long long)(st.observers.size() * n_cells) * st.samples, (long long)n_cells};
}

nlohmann::json run_manifest(const Study& st, const InstanceCounts& instances, std::size_t n_cells,
                            const std::string& command, const std::vector<std::string>& files, bool complete,
                            const nlohmann::json& run) {
  using nlohmann::json;
  const long long instance_steps = (instances.sensorless + instances.sensored) * st.steps;
  json j = manifest_head(st, command);
  j["seed"] = st.seed;
  j["horizon"] = {{"duration_s", st.duration_s},
                  {"Ts_s", st.Ts_s},
                  {"Ts_pu", st.base_config.Ts},
                  {"steps", st.steps},
                  {"window_fraction", st.window},
                  {"window_start_step", block_config(st, st.observers.front()).window_start},
                  {"omega_base_rad_s", st.omega_base}};
  j["initial_error"] = {{"speed_error_pu", st.init_speed_error},
                        {"flux_error_relative", st.init_flux_error},
                        {"start", st.start == StartKind::operating_point ? "operating_point" : "standstill"}};
  j["counts"] = {{"cells", n_cells},
                 {"samples", st.samples},
                 {"observers", st.observers.size()},
                 {"instances", instances.sensorless},
                 {"sensored_instances", instances.sensored},
                 {"instance_steps", instance_steps}};
  if (st.adaptive.sequential || st.adaptive.coarse > 0) {
    const InstanceCounts dense = dense_instances(st, n_cells);
    j["counts"]["instances_dense"] = dense.sensorless;
    j["counts"]["instance_steps_dense"] = (dense.sensorless + dense.sensored) * st.steps;
    j["adaptive"] = {{"sequential", st.adaptive.sequential},
                     {"round", st.adaptive.sequential ? st.adaptive.round : st.samples},
                     {"levels", st.adaptive.levels},
                     {"interval", "Clopper-Pearson 95 %"},
                     {"coarse", st.adaptive.coarse}};
  }
  j["build"] = build_info(st);
  j["files"] = files;
  j["map_columns"] = map_columns();
  j["complete"] = complete;
  j["run"] = run;
  return j;
}

}  // namespace imr::engine
