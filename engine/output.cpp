#include "engine/output.h"

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

#include "engine/map.h"

#ifndef IMROBUST_VERSION
#define IMROBUST_VERSION "unknown"
#endif
#ifndef IMROBUST_FLAGS_STRING
#define IMROBUST_FLAGS_STRING "unknown"
#endif

namespace imr::engine {

void write_atomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp" +
                                                          std::to_string(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
    out << text;
    out.flush();
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  std::filesystem::rename(tmp, path);
}

nlohmann::json build_info(const Study& st) {
  return {{"version", IMROBUST_VERSION},
          {"compiler", std::string("GCC ") + __VERSION__},
          {"flags", IMROBUST_FLAGS_STRING},
          {"precision", st.precision == Precision::f64 ? "double" : "float"},
          {"lane_width", st.lanes},
          {"lane_type", lane_type_name(st.precision, st.lanes)}};
}

nlohmann::json run_manifest(const Study& st, const RunResult& run, const std::string& command,
                            const std::vector<std::string>& files) {
  using nlohmann::json;
  const long long instances = (long long)(st.observers.size() * run.cells.size()) * st.samples;
  const long long sensored = (long long)run.cells.size();
  const long long instance_steps = (instances + sensored) * st.steps;
  json observers = json::array();
  for (const ObserverChoice& o : st.observers) observers.push_back(o.label);
  json j;
  j["tool"] = "imrobust";
  j["command"] = command;
  j["study_name"] = st.name;
  j["study_file"] = st.source;
  j["study"] = st.resolved;
  j["overrides"] = st.overrides;
  j["seed"] = st.seed;
  j["observers"] = observers;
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
  j["counts"] = {{"cells", run.cells.size()},
                 {"samples", st.samples},
                 {"observers", st.observers.size()},
                 {"instances", instances},
                 {"sensored_instances", sensored},
                 {"instance_steps", instance_steps}};
  j["build"] = build_info(st);
  j["files"] = files;
  j["map_columns"] = map_columns();
  j["complete"] = !run.interrupted;
  j["run"] = {{"threads", run.threads},
              {"wall_time_s", run.wall_seconds},
              {"instance_steps", instance_steps},
              {"instance_steps_per_s", run.wall_seconds > 0 ? double(instance_steps) / run.wall_seconds : 0.0},
              {"instance_steps_executed", run.steps_executed},
              {"note", "instance_steps counts every instance over the whole horizon (one control period with its "
                       "plant sub-steps); blocks whose lanes all diverged stop early, see instance_steps_executed"}};
  return j;
}

}  // namespace imr::engine
