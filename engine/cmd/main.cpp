// imrobust: the command line (CLI11). Usage errors exit 2, like bad studies.
#include <algorithm>
#include <csignal>
#include <iostream>
#include <utility>

#include <CLI/CLI.hpp>

#include "engine/cmd/commands.h"
#include "engine/cmd/linearize.h"
#include "engine/output.h"
#ifdef IMROBUST_MPI
#include "engine/cmd/mpi_run.h"
#endif

namespace {

std::atomic<bool> g_stop{false};

extern "C" void on_interrupt(int) {
  // First Ctrl-C: finish the running blocks and write what is done; a second one kills.
  g_stop.store(true);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

}  // namespace

// rank and size: of MPI_COMM_WORLD in an MPI build (1 process otherwise).
int imrobust_main(int argc, char** argv, int rank, [[maybe_unused]] int size) {
  using namespace imr::engine;
  CLI::App app{"imrobust: Monte-Carlo robustness maps for sensorless induction-machine drives"};
  app.require_subcommand(1);
#ifdef IMROBUST_MPI
  app.set_version_flag("--version", version_text(true));
#else
  app.set_version_flag("--version", version_text(false));
#endif

  RunArgs run;
  CLI::App* run_cmd = app.add_subcommand("run", "run a study (the built-in default study without STUDY)");
  run_cmd->add_option("study", run.study, "study file (TOML)");
  run_cmd->add_option("--out", run.out, "output directory (default out/<study name>)");
  run_cmd->add_option("--threads", run.threads, "worker threads (default: all cores)")->check(CLI::Range(1, 4096));
  run_cmd->add_option("--set", run.sets, "override a study key: KEY=VALUE with a TOML value")->take_all();
  run_cmd->add_flag("--quiet", run.quiet, "no progress on stderr");
  bool no_render = false;
  run_cmd->add_flag("--no-render", no_render, "do not draw the PNG images");
  CLI::Option* resume_opt =
      run_cmd->add_flag("--resume", run.resume, "compute only the cells missing from DIR/cells.jsonl");
  run_cmd->add_flag("--force", run.force, "replace whatever results the output directory holds")->excludes(resume_opt);
  run_cmd
      ->add_flag("--drop-damaged", run.drop_damaged,
                 "with --resume: drop the records that fail their checks and compute their cells again")
      ->needs(resume_opt);
  CLI::Option* shard_opt =
      run_cmd->add_option("--shard", run.shard, "K/N: compute only shard K of N (records only; see merge)");
  run_cmd
      ->add_option("--peers", run.peers,
                   "with --shard and adaptive.coarse: the other shards' output directories (each level waits for "
                   "their verdicts)")
      ->needs(shard_opt);

  MergeArgs merge;
  CLI::App* merge_cmd = app.add_subcommand("merge", "combine the records of every shard into the files of one run or linearize");
  merge_cmd->add_option("dirs", merge.dirs, "the shard directories (run or linearize --shard K/N --out DIR_K)")->required();
  merge_cmd->add_option("--out", merge.out, "output directory (default out/<study name>, or out/<study name>/linear for linearize shards)");
  merge_cmd->add_flag("--force", merge.force, "replace whatever results the output directory holds");
  merge_cmd->add_flag("--quiet", merge.quiet, "no messages on stderr");
  bool merge_no_render = false;
  merge_cmd->add_flag("--no-render", merge_no_render, "do not draw the PNG images");

  std::string validate_study;
  std::vector<std::string> validate_sets;
  CLI::App* validate_cmd = app.add_subcommand("validate", "check a study file without running it");
  validate_cmd->add_option("study", validate_study, "study file (TOML)")->required();
  validate_cmd->add_option("--set", validate_sets, "override a study key: KEY=VALUE")->take_all();

  SimulateArgs sim;
  int sample = -1;
  CLI::App* sim_cmd = app.add_subcommand("simulate", "one cell with time traces (trace.csv)");
  sim_cmd->add_option("study", sim.study, "study file (TOML)")->required();
  sim_cmd->add_option("--speed", sim.speed, "rotor speed of the cell (in grid.speed_unit: p.u. unless the study says)")->required();
  sim_cmd->add_option("--torque", sim.torque, "torque of the cell (in grid.torque_unit)")->required();
  sim_cmd->add_option("--sample", sample, "only this sample (default: all)")->check(CLI::NonNegativeNumber);
  sim_cmd->add_option("--out", sim.out, "output directory (default out/<study name>/simulate)");
  sim_cmd->add_flag("--force", sim.force, "replace another command's results in the output directory");
  sim_cmd->add_option("--set", sim.sets, "override a study key: KEY=VALUE")->take_all();
  sim_cmd->add_flag("--quiet", sim.quiet, "no messages on stderr");
  bool sim_no_render = false;
  sim_cmd->add_flag("--no-render", sim_no_render, "do not draw the trace images");

  // linearize and tolerance: the same machinery, the same options.
  const auto linear_options = [&](CLI::App* cmd, LinearizeArgs& args, bool& no_render, const char* records) {
    cmd->add_option("study", args.study, "study file (TOML)")->required();
    cmd->add_option("--out", args.out, std::string("output directory (default out/<study name>/") +
                                           (args.tolerance ? "tolerance)" : "linear)"));
    CLI::Option* resume =
        cmd->add_flag("--resume", args.resume, std::string("compute only the tasks missing from DIR/") + records);
    cmd->add_flag("--force", args.force, "replace whatever results the output directory holds")->excludes(resume);
    cmd->add_flag("--drop-damaged", args.drop_damaged,
                  "with --resume: drop the records that fail their checks and compute their tasks again")
        ->needs(resume);
    cmd->add_option("--shard", args.shard, "K/N: compute only shard K of N's tasks (records only; see merge)");
    cmd->add_option("--threads", args.threads, "worker threads (default: all cores)")->check(CLI::Range(1, 4096));
    cmd->add_option("--set", args.sets, "override a study key: KEY=VALUE with a TOML value")->take_all();
    cmd->add_flag("--quiet", args.quiet, "no messages on stderr");
    cmd->add_flag("--no-render", no_render, "do not draw the PNG images");
  };
  LinearizeArgs lin;
  bool lin_no_render = false;
  CLI::App* lin_cmd = app.add_subcommand("linearize", "linearized stability: linear_map.csv, spectra.csv of sweeps");
  linear_options(lin_cmd, lin, lin_no_render, kLinearRecordsFile);
  LinearizeArgs tol;
  tol.tolerance = true;
  bool tol_no_render = false;
  CLI::App* tol_cmd = app.add_subcommand(
      "tolerance", "per cell, how far each error of [uncertainty] may go alone before the drive is unstable, "
                   "linearized (tolerance.csv) and simulated (tolerance.monte_carlo: tolerance_mc.csv), and which "
                   "error drives the failures (tolerance.sobol_samples: sensitivity.csv)");
  linear_options(tol_cmd, tol, tol_no_render, kToleranceRecordsFile);

  CompareArgs cmp;
  CLI::App* cmp_cmd = app.add_subcommand(
      "compare", "two designs on the same machines: per cell the paired difference and exact McNemar test, over "
                 "the map the difference clustered by machine (compare.csv)");
  cmp_cmd->add_option("dirs", cmp.dirs, "one run directory (two of its observers), or two runs of the same cells, "
                                        "seed and samples")
      ->required()
      ->expected(1, 2);
  cmp_cmd->add_option("--observers", cmp.observers, "A B: the labels compared (A of the first run, B of the second)")
      ->required()
      ->expected(2);
  cmp_cmd->add_option("--out", cmp.out, "output directory (default out/compare_A_B)");
  cmp_cmd->add_flag("--force", cmp.force, "replace whatever results the directory holds");
  cmp_cmd->add_flag("--quiet", cmp.quiet, "no summary line");
  bool cmp_no_render = false;
  cmp_cmd->add_flag("--no-render", cmp_no_render, "skip compare.png");

  TuneArgs tune;
  CLI::App* tune_cmd = app.add_subcommand(
      "tune", "choose [tune]'s observer keys within bounds by NLopt on the closed-loop linearization over the "
              "study's error box (tune.csv), then check the winner against the study's values by Monte Carlo");
  tune_cmd->add_option("study", tune.study, "study file (TOML) with a [tune] section")->required();
  tune_cmd->add_option("--out", tune.out, "output directory (default out/<study name>/tune)");
  tune_cmd->add_option("--threads", tune.threads, "worker threads (default: all cores)")->check(CLI::Range(1, 4096));
  tune_cmd->add_option("--set", tune.sets, "override a study key: KEY=VALUE with a TOML value")->take_all();
  tune_cmd->add_flag("--quiet", tune.quiet, "no progress on stderr");
  tune_cmd->add_flag("--force", tune.force, "replace whatever results the output directory holds");
  bool tune_no_render = false, tune_no_check = false;
  tune_cmd->add_flag("--no-render", tune_no_render, "do not draw the PNG images");
  tune_cmd->add_flag("--no-check", tune_no_check, "skip the Monte Carlo check (check/, compare/)");

  std::string render_dir;
  CLI::App* render_cmd = app.add_subcommand("render", "redraw every PNG of a result directory from its CSVs");
  render_cmd->add_option("dir", render_dir, "result directory")->required();

  CLI::App* keys_cmd =
      app.add_subcommand("keys", "print the study file's key reference (the markdown tables of studies/README.md)");

  // CLI11 takes an unknown first word for a missing subcommand.
  const std::vector<const CLI::App*> commands = std::as_const(app).get_subcommands([](const CLI::App*) { return true; });
  if (argc > 1 && argv[1][0] != '-' &&
      std::none_of(commands.begin(), commands.end(), [&](const CLI::App* c) { return c->get_name() == argv[1]; })) {
    std::cerr << "imrobust: unknown command '" << argv[1] << "'; the commands are";
    for (const CLI::App* c : commands) std::cerr << " " << c->get_name();
    std::cerr << " (imrobust --help)\n";
    return kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadInput;
  }

  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  if (*run_cmd) {
    run.render = !no_render;
    run.argv.assign(argv, argv + argc);
#ifdef IMROBUST_MPI
    if (size > 1) return mpi_run_command(run, &g_stop, rank, size);
#endif
    return run_command(run, &g_stop);
  }
  // The other commands are one process's work: rank 0 does it.
  if (rank != 0) return kExitOk;
  if (*validate_cmd) return validate_command(validate_study, validate_sets);
  if (*sim_cmd) {
    if (sample >= 0) sim.sample = sample;
    sim.render = !sim_no_render;
    return simulate_command(sim, &g_stop);
  }
  if (*lin_cmd) {
    lin.render = !lin_no_render;
    lin.argv.assign(argv, argv + argc);
    return linearize_command(lin, &g_stop);
  }
  if (*tol_cmd) {
    tol.render = !tol_no_render;
    tol.argv.assign(argv, argv + argc);
    return linearize_command(tol, &g_stop);
  }
  if (*render_cmd) return render_command(render_dir);
  if (*cmp_cmd) {
    cmp.render = !cmp_no_render;
    return compare_command(cmp);
  }
  if (*tune_cmd) {
    tune.render = !tune_no_render;
    tune.check = !tune_no_check;
    return tune_command(tune, &g_stop);
  }
  if (*keys_cmd) return keys_command();
  if (*merge_cmd) {
    merge.render = !merge_no_render;
    return merge_command(merge, &g_stop);
  }
  return kExitBadInput;
}

int main(int argc, char** argv) {
  int rank = 0, size = 1;
#ifdef IMROBUST_MPI
  if (imr::engine::mpi_init(&argc, &argv, &rank, &size) != 0) {
    std::cerr << "imrobust: MPI does not start (MPI_THREAD_FUNNELED needed)\n";
    return imr::engine::kExitFailure;
  }
  const int status = imrobust_main(argc, argv, rank, size);
  imr::engine::mpi_finalize();
  return status;
#else
  return imrobust_main(argc, argv, rank, size);
#endif
}
