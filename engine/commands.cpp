#include "engine/commands.h"

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "engine/linearize.h"
#include "engine/map.h"
#include "engine/output.h"
#include "engine/render.h"
#include "engine/study.h"

namespace imr::engine {

namespace fs = std::filesystem;

namespace {

// Loads a study (the built-in one when `path` is empty); on problems prints
// them and returns nothing.
std::optional<Study> load_or_report(const std::string& path, const std::vector<std::string>& sets) {
  try {
    if (path.empty()) return load_study("<built-in default.toml>", sets, default_study_text());
    return load_study(path, sets);
  } catch (const StudyError& e) {
    for (const StudyIssue& i : e.issues) std::cerr << i.text() << "\n";
    std::cerr << "imrobust: " << e.issues.size() << " problem" << (e.issues.size() == 1 ? "" : "s")
              << " in the study; nothing was run\n";
    return std::nullopt;
  }
}

fs::path prepare_dir(const std::string& out, const fs::path& fallback) {
  const fs::path dir = out.empty() ? fallback : fs::path(out);
  fs::create_directories(dir);
  return dir;
}

}  // namespace

int validate_command(const std::string& study, const std::vector<std::string>& sets) {
  const std::optional<Study> st = load_or_report(study, sets);
  if (!st) return kExitBadInput;
  const std::size_t cells = st->grid_speed.size() * st->grid_torque.size();
  std::cout << st->source << ": ok: study '" << st->name << "', " << st->observers.size() << " observer(s), " << cells
            << " cells x " << st->samples << " samples, " << st->steps << " steps of " << st->Ts_s * 1e6 << " us\n";
  return kExitOk;
}

int run_command(const RunArgs& a, const std::atomic<bool>* stop) {
  const std::optional<Study> loaded = load_or_report(a.study, a.sets);
  if (!loaded) return kExitBadInput;
  const Study& st = *loaded;
  try {
    const fs::path dir = prepare_dir(a.out, fs::path("out") / st.name);
    RunOptions opt;
    opt.threads = a.threads;
    opt.quiet = a.quiet;
    opt.stop = stop;
    const RunResult run = run_study(st, opt);

    std::vector<std::string> files = {"map.csv", "samples.csv"};
    write_atomically(dir / "map.csv", map_csv(summarize(st, run)));
    write_atomically(dir / "samples.csv", samples_csv(st, run.samples));
    if (st.write_instances) {
      write_atomically(dir / "instances.csv", instances_csv(st, run));
      files.push_back("instances.csv");
    }
    // The manifest last: its presence says the files beside it are complete.
    files.push_back("manifest.json");
    nlohmann::json manifest = run_manifest(st, run, "run", files);
    write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
    if (run.interrupted) {
      std::cerr << "imrobust: interrupted; finished cells are in " << (dir / "map.csv").string() << "\n";
      return kExitInterrupted;
    }
    if (a.render && st.render) {
      // The CSVs are the result; an image that cannot be drawn (no GL, no
      // font) is a warning, and `imrobust render DIR` can draw it later.
      try {
        const std::vector<std::string> pngs = render_directory(dir, a.quiet);
        if (!pngs.empty()) {
          for (const std::string& p : pngs) manifest["files"].push_back(p);
          write_atomically(dir / "manifest.json", manifest.dump(2) + "\n");
        }
      } catch (const std::exception& e) {
        std::cerr << "imrobust: warning: no images drawn: " << e.what() << "\n";
      }
    }
    if (!a.quiet)
      std::cerr << "imrobust: wrote " << dir.string() << "/map.csv (" << run.wall_seconds << " s, "
                << manifest["run"]["instance_steps_per_s"].get<double>() << " instance-steps/s)\n";
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

int render_command(const std::string& dir) {
  const bool linear = fs::exists(fs::path(dir) / "linear_map.csv") || fs::exists(fs::path(dir) / "spectra.csv");
  if (!fs::exists(fs::path(dir) / "map.csv") && !fs::exists(fs::path(dir) / "trace.csv") && !linear) {
    std::cerr << dir << ": no map.csv, trace.csv or linear_map.csv to render\n";
    return kExitBadInput;
  }
  try {
    render_directory(dir, false);
    if (linear) render_linear_directory(dir, false);
    return kExitOk;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace imr::engine
