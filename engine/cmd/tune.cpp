// imrobust tune: [tune]'s keys by NLopt on the closed-loop linearization
// (engine/tune.h), every evaluation into tune.csv; then the winner and the
// study's values by Monte Carlo on the study's samples (check/, an imrobust
// run of the observer swept over the two) and compared (compare/).
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "engine/cmd/commands.h"
#include "engine/durable.h"
#include "engine/figures/render.h"
#include "engine/map.h"
#include "engine/out_dir.h"
#include "engine/output.h"
#include "engine/pipeline.h"
#include "engine/tolerance.h"
#include "engine/tune.h"

namespace imr::engine {

namespace fs = std::filesystem;

namespace {

std::string values_text(const std::vector<double>& x) {
  std::string s = "[";
  for (std::size_t k = 0; k < x.size(); ++k) s.append(k ? ", " : "").append(number_text(x[k]));
  return s.append("]");
}

nlohmann::json score_json(const std::vector<std::string>& keys, const std::vector<double>& x, const TuneScore& c) {
  nlohmann::json j;
  for (std::size_t k = 0; k < keys.size(); ++k) j["keys"][keys[k]] = x[k];
  j["objective"] = c.objective;
  j["unstable_area"] = c.area;
  j["unstable_cells"] = c.unstable_cells;
  j["cells"] = c.cells;
  if (std::isfinite(c.headline_omega_s)) j["headline_omega_s"] = c.headline_omega_s;
  if (std::isfinite(c.noise_gain)) j["noise_gain"] = c.noise_gain;
  j["rated_bias"] = c.rated_bias;
  j["rated_stable"] = c.rated_stable;
  j["feasible"] = c.feasible;
  return j;
}

struct TuneRefusal : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace

int tune_command(const TuneArgs& a, const std::atomic<bool>* stop) {
  const std::optional<Study> loaded = load_or_report(a.study, a.sets);
  if (!loaded) return kExitBadInput;
  const Study& st = *loaded;
  try {
    const TuneSpec& t = st.tune;
    if (t.keys.empty())
      throw TuneRefusal(st.source + ": no [tune] section: give [tune] keys, lower and upper (studies/README.md, \"Tuning\")");
    if (st.resolved.contains("sweep"))
      throw TuneRefusal(st.source + ": [[sweep]] and [tune] together: tune one observer, then sweep what it found");
    if (const std::string why = linearization_obstacle(st); !why.empty())
      throw TuneRefusal(st.source + ": the nominal drive has " + why +
                        ": no equilibrium to linearize about (tune's inner loop is the linearization)");
    const fs::path dir = a.out.empty() ? fs::path("out") / st.name / "tune" : fs::path(a.out);
    const std::vector<std::string> files = {"tune.csv", "manifest.json"};
    create_writable_dir(dir);
    lock_output_dir(dir);
    claim_output_dir(dir, "tune", files, a.force);
    std::optional<tbb::global_control> threads;
    if (a.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(a.threads));

    const TuneProblem problem(st);
    const auto t0 = std::chrono::steady_clock::now();
    const TuneScore at_study = problem.score(problem.study_values(), stop);
    if (!a.quiet)
      std::cerr << "imrobust: tune " << st.name << ": " << t.keys.size() << " keys of '" << t.observer << "' over "
                << at_study.cells << " cells x " << problem.corners() << " errors; the study's values "
                << values_text(problem.study_values()) << ": objective " << number_text(at_study.objective) << "\n";
    const TuneRun run = optimize_keys(
        t, problem.study_values(), st.seed, [&](const std::vector<double>& x) { return problem.score(x, stop); },
        [&](const TuneEvaluation& e) {
          if (!a.quiet && e.best_so_far)
            std::cerr << "imrobust: tune: evaluation " << e.index + 1 << " (start " << e.start + 1 << "): "
                      << values_text(e.x) << " objective " << number_text(e.score.objective)
                      << (e.score.feasible ? "" : " (infeasible)") << "\n";
        },
        stop);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    write_atomically(dir / "tune.csv", tune_csv(t, run));

    nlohmann::json m = manifest_head(st, "tune");
    m["tune"] = st.resolved.at("tune");
    m["evaluations"] = run.evaluations.size();
    m["seconds"] = seconds;
    m["corners"] = problem.corners();
    m["study_values"] = score_json(t.keys, problem.study_values(), at_study);
    if (!run.evaluations.empty()) {
      const TuneEvaluation& b = run.evaluations[run.best];
      m["best"] = score_json(t.keys, b.x, b.score);
      m["best"]["evaluation"] = b.index;
    }
    m["files"] = files;
    m["complete"] = !run.interrupted;
    write_atomically(dir / "manifest.json", m.dump(2) + "\n");
    if (run.interrupted) {
      std::cerr << "imrobust: tune interrupted after " << run.evaluations.size() << " evaluations; "
                << (dir / "tune.csv").string() << " holds them\n";
      return kExitInterrupted;
    }
    if (a.render) {
      for (const std::string& f : render_linear_directory(dir, a.quiet)) m["files"].push_back(f);
      write_atomically(dir / "manifest.json", m.dump(2) + "\n");
    }
    const TuneEvaluation& best = run.evaluations[run.best];
    if (!a.quiet)
      std::cerr << "imrobust: tune: best " << values_text(best.x) << " after " << run.evaluations.size()
                << " evaluations in " << number_text(std::round(seconds * 10) / 10) << " s: unstable cells "
                << best.score.unstable_cells << " of " << best.score.cells << " (the study's values: "
                << at_study.unstable_cells << "); wrote " << (dir / "tune.csv").string() << "\n";
    if (!t.check || !a.check) return kExitOk;

    // The Monte Carlo check: the observer swept over the study's values and
    // the winner, on the study's samples, then paired.
    const std::string study_label = t.observer + "_study", tuned_label = t.observer + "_tuned";
    std::string keys = "[", values = "[";
    values.append(values_text(problem.study_values())).append(", ").append(values_text(best.x)).append("]");
    for (std::size_t k = 0; k < t.keys.size(); ++k) keys.append(k ? ", \"" : "\"").append(t.keys[k]).append("\"");
    keys += "]";
    RunArgs check;
    check.study = a.study;
    check.sets = a.sets;
    check.sets.push_back("sweep={observer = \"" + t.observer + "\", key = " + keys + ", values = " + values +
                         ", labels = [\"" + study_label + "\", \"" + tuned_label + "\"]}");
    check.out = (dir / "check").string();
    check.threads = a.threads;
    check.quiet = a.quiet;
    check.render = a.render;
    check.force = true;  // the tune directory's own
    if (const int rc = run_command(check, stop); rc != kExitOk) return rc;
    CompareArgs cmp;
    cmp.dirs = {check.out};
    cmp.observers = {tuned_label, study_label};
    cmp.out = (dir / "compare").string();
    cmp.force = true;
    cmp.quiet = a.quiet;
    cmp.render = a.render;
    if (const int rc = compare_command(cmp); rc != kExitOk) return rc;
    std::ifstream in(dir / "compare" / "manifest.json");
    const nlohmann::json c = nlohmann::json::parse(in, nullptr, false);
    if (c.is_object()) {
      m["check"] = {{"run", "check"},
                    {"compare", "compare"},
                    {"difference", c.value("difference", 0.0)},
                    {"difference_lo", c.value("difference_lo", 0.0)},
                    {"difference_hi", c.value("difference_hi", 0.0)},
                    {"only_tuned", c.value("only_a", 0)},
                    {"only_study", c.value("only_b", 0)},
                    {"what", "the tuned observer's unstable fraction minus the study's values', per (cell, machine) "
                             "pair, with its 95 % interval resampling machines (compare/manifest.json)"}};
      write_atomically(dir / "manifest.json", m.dump(2) + "\n");
      if (!a.quiet)
        std::cerr << "imrobust: tune: Monte Carlo check: tuned minus the study's values "
                  << number_text(c.value("difference", 0.0)) << " (95 % " << number_text(c.value("difference_lo", 0.0))
                  << " to " << number_text(c.value("difference_hi", 0.0)) << ", clustered by machine)\n";
    }
    return kExitOk;
  } catch (const TuneRefusal& e) {
    std::cerr << "imrobust: tune: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const OutDirRefusal& e) {
    std::cerr << "imrobust: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: tune: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace imr::engine
