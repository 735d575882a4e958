// Bad studies are refused before any work: exit status 2, a message naming
// the file (or the --set), the line and the key, and no output directory.
#include <gtest/gtest.h>

#include <filesystem>

#include "cli_support.h"

namespace {

namespace fs = std::filesystem;
using imr::test::run_imrobust;

struct BadInput {
  const char* name;
  const char* toml;             // the study file
  std::vector<std::string> sets;
  const char* key;              // expected in the message as key 'KEY' (empty: none, e.g. syntax errors)
  int line;                     // expected line (0: the --set source, checked by `source`)
  const char* source = nullptr; // expected source instead of the file (e.g. "--set[1]")
  const char* also = nullptr;   // another expected fragment of the message
};

void PrintTo(const BadInput& b, std::ostream* os) { *os << b.name; }

class BadStudy : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadStudy, ExitsTwoNamesFileLineKeyAndWritesNothing) {
  const BadInput& b = GetParam();
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml";
  imr::test::write_file(study, b.toml);
  const fs::path out = dir / "out";
  std::vector<std::string> args = {"run", study.string(), "--out", out.string(), "--quiet", "--no-render"};
  for (const std::string& s : b.sets) args.push_back("--set=" + s);
  const auto r = run_imrobust(args);
  EXPECT_EQ(r.status, 2) << r.err;
  const std::string where = std::string(b.source ? b.source : study.string()) + ":" + std::to_string(b.line) + ":";
  EXPECT_NE(r.err.find(where), std::string::npos) << "expected '" << where << "' in:\n" << r.err;
  if (*b.key) {
    const std::string key = std::string("key '") + b.key + "'";
    EXPECT_NE(r.err.find(key), std::string::npos) << "expected " << key << " in:\n" << r.err;
  }
  if (b.also) {  // braced: EXPECT_* is an if/else inside (-Wdangling-else)
    EXPECT_NE(r.err.find(b.also), std::string::npos) << "expected '" << b.also << "' in:\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(out)) << "a refused study must write nothing";
}

const BadInput kBadInputs[] = {
    {"syntax_error", "[machine\nRs = 0.035\n", {}, "", 1, nullptr, "TOML syntax error"},
    {"wrong_type", "[observer]\ngamma = \"big\"\n", {}, "observer.gamma", 2, nullptr, "expected a number"},
    {"unknown_key", "[observer]\ngama = 0.8\n", {}, "observer.gama", 2, nullptr, "did you mean 'observer.gamma'"},
    {"unknown_section", "[obsrver]\ngamma = 0.8\n", {}, "obsrver", 1, nullptr, "did you mean 'observer'"},
    {"out_of_range", "[observer]\ngamma = -1.0\n", {}, "observer.gamma", 2, nullptr, "must be > 0"},
    {"bad_choice", "[observer]\nkind = \"ekf\"\n", {}, "observer.kind", 2, nullptr, "must be one of"},
    {"impossible_machine", "[machine]\nLm = 2.1\n", {}, "machine.Lm", 2, nullptr, "Lm^2 >= Ls*Lr"},
    {"empty_grid_list", "[grid]\nspeed = []\n", {}, "grid.speed", 2, nullptr, "empty grid"},
    {"empty_grid_table", "[grid]\ntorque = { from = 0.0, to = 1.0, steps = 0 }\n", {}, "grid.torque.steps", 2,
     nullptr, "empty grid"},
    {"absurd_samples", "[mc]\nsamples = 100000000\n", {}, "mc.samples", 2, nullptr, "must be in"},
    {"bad_distribution", "[uncertainty]\nRs = { uniform = 1.5 }\n", {}, "uncertainty.Rs.uniform", 2},
    {"two_distributions", "[uncertainty]\nRr = { uniform = 0.1, normal = 0.1 }\n", {}, "uncertainty.Rr", 2, nullptr,
     "exactly one"},
    {"bad_lane_width", "[run]\nlanes = 4\n", {}, "run.lanes", 2, nullptr, "not built"},
    {"duplicate_label", "[[observers]]\nlabel = \"a\"\n[[observers]]\nlabel = \"a\"\n", {}, "observers[1].label", 4,
     nullptr, "duplicate"},
    {"observer_entry_unknown_key", "[[observers]]\nlabel = \"a\"\nk_cc = 6.0\n", {}, "observers[0].k_cc", 3, nullptr,
     "did you mean 'observers[0].k_c'"},
    {"too_many_profile_points", "[profile]\nspeed = [[0,0],[1,1],[2,1],[3,1],[4,1],[5,1],[6,1]]\n[run]\nduration = 20.0\n",
     {}, "profile.speed", 2, nullptr, "at most"},
    {"window_before_profile_end", "[profile]\ntorque = [[0.0, 0.0], [1.5, 1.0]]\n[run]\nduration = 1.0\n", {},
     "run.duration", 4, nullptr, "metrics window"},
    {"set_not_toml", "", {"observer.gamma=big"}, "observer.gamma", 1, "--set[1]", "not a TOML value"},
    {"set_without_equals", "", {"observer.gamma"}, "", 1, "--set[1]", "KEY=VALUE"},
    {"set_wrong_type", "", {"observer.kind=3"}, "observer.kind", 1, "--set[1]", "expected a string"},
    {"set_unknown_key", "[mc]\nsamples = 2\n", {"mc.sample=4"}, "mc.sample", 1, "--set[1]", "did you mean 'mc.samples'"},
    {"set_out_of_range_second", "", {"mc.samples=2", "init.flux_error=-5.0"}, "init.flux_error", 1, "--set[2]"},
    {"ts_out_of_range", "[run]\nTs = 1.0\n", {}, "run.Ts", 2, nullptr, "must be in"},
    {"negative_ratio_list", "[uncertainty]\nJ = { list = [1.0, -2.0] }\n", {}, "uncertainty.J", 2, nullptr, "ratio"},
    {"section_not_table", "grid = 3\n", {}, "grid", 1, nullptr, "expected a table"},
    {"afo_with_speed_filter", "[observer]\nkind = \"afo\"\nfilter = \"speed\"\n", {}, "observer.filter", 3},
    // Numeric hazards: TOML spells nan and inf, and every number read must be finite.
    {"nan_gain", "[observer]\ngamma = nan\n", {}, "observer.gamma", 2, nullptr, "must be a finite number (got nan)"},
    {"inf_duration", "[run]\nduration = inf\n", {}, "run.duration", 2, nullptr, "must be a finite number (got inf)"},
    {"nan_grid_value", "[grid]\nspeed = [0.0, nan]\n", {}, "grid.speed", 2, nullptr, "finite"},
    {"nan_profile_factor", "[profile]\nspeed = [[0.0, nan]]\n", {}, "profile.speed", 2, nullptr, "finite"},
    {"inf_fixed_draw", "[uncertainty.inverter]\nr_on = -inf\n", {}, "uncertainty.inverter.r_on", 2, nullptr,
     "must be a finite number (got -inf)"},
    {"nan_in_draw_list", "[uncertainty]\nRs = { list = [1.0, nan] }\n", {}, "uncertainty.Rs.list", 2, nullptr,
     "finite"},
    {"grid_range_overflows", "[grid]\nspeed = { from = -1e308, to = 1e308, steps = 3 }\n", {}, "grid.speed", 2,
     nullptr, "overflows"},
    {"si_value_overflows_in_pu", "[machine]\nunits = \"si\"\nbase.impedance = 1e-300\nRs = 1e300\n", {},
     "machine.Rs", 4, nullptr, "in p.u."},
    {"zero_resistance", "[machine]\nRr = 0.0\n", {}, "machine.Rr", 2, nullptr, "must be > 0"},
    // Finite but absurd (issue 15, item 9): ran to all-NaN results.
    {"absurd_resistance", "[machine]\nRs = 1e308\n", {}, "machine.Rs", 2, nullptr, "outside 1e-05 .. 10 p.u."},
    {"absurd_inductance", "[machine]\nLm = 1e-9\nLs = 1e-9\nLr = 1e-9\n", {}, "machine.Lm", 2, nullptr, "outside"},
    {"absurd_grid_speed", "[grid]\nspeed = [0.1, 1e300]\n", {}, "grid.speed", 2, nullptr, "beyond +-10 p.u."},
    {"absurd_grid_torque", "[grid]\ntorque = { from = -50.0, to = 0.0, steps = 3 }\n", {}, "grid.torque", 2, nullptr,
     "beyond +-10 p.u."},
    {"negative_inductance", "[machine]\nLs = -2.04\n", {}, "machine.Ls", 2, nullptr, "must be > 0"},
    // Uncertainty that would draw impossible machines or values.
    {"lm_uniform_150_percent", "[uncertainty]\nLm = { uniform = 1.5 }\n", {}, "uncertainty.Lm.uniform", 2, nullptr,
     "must be in [0, 1)"},
    {"drawn_leakages_vanish", "[uncertainty]\nLsigma_s = 1e-17\nLsigma_r = 1e-17\n", {}, "uncertainty.Lsigma_s", 2,
     nullptr, "a drawn machine is impossible: Lm^2 >= Ls*Lr"},
    {"drawn_lm_overflows", "[uncertainty]\nLm = { list = [1.0, 1e200] }\n", {}, "uncertainty.Lm", 2, nullptr,
     "Lm^2 >= Ls*Lr"},
    {"temperature_makes_resistance_negative", "[uncertainty]\ntemperature = { uniform = 300.0 }\n", {},
     "uncertainty.temperature", 2, nullptr, "the resistances would be <= 0"},
    {"drawn_compensation_above_one", "[inverter]\ncompensation = 0.9\n[uncertainty.inverter]\ncompensation = { uniform = 0.2 }\n",
     {}, "uncertainty.inverter.compensation", 4, nullptr, "draws reach [0.7, 1.1]"},
    {"drawn_negative_on_resistance", "[uncertainty.inverter]\nr_on = { normal = 0.01 }\n", {},
     "uncertainty.inverter.r_on", 2, nullptr, "must be >= 0"},
    // Runs that would take absurdly long or not fit in memory.
    {"absurd_wall_time", "[mc]\nsamples = 100000\n[run]\nduration = 10000.0\n", {}, "mc.samples", 2, nullptr,
     "instance-steps (> 1e+14): about "},
    {"window_too_short", "[run]\nduration = 0.0015\nwindow = 0.1\n", {}, "run.window", 3, nullptr, "at least 2"},
    {"set_nan", "", {"run.duration=nan"}, "run.duration", 1, "--set[1]", "must be a finite number (got nan)"},
    {"set_inf_spread", "", {"uncertainty.Rs={ uniform = inf }"}, "uncertainty.Rs.uniform", 1, "--set[1]",
     "must be a finite number (got inf)"},
    // toml++ 3.3 has undefined behaviour on some non-ASCII code points (found by tests/fuzz).
    {"toml_undefined_character_in_key", "[mc]\nsamples = 2\n[obs\xc3\xa9rver]\n", {}, "", 3, nullptr,
     "character U+00E9 refused"},
    {"toml_undefined_character_in_set", "", {"study.description=\"\xc2\xb1 5%\""}, "", 1, "--set[1]",
     "character U+00B1 refused"},
    {"set_with_line_break", "", {"mc.samples=2\n[run]\nduration = 1.0"}, "mc.samples", 1, "--set[1]",
     "without line breaks"},
    {"set_invalid_utf8", "", {"study.name=\"a\xff\""}, "", 1, "--set[1]", "invalid utf-8"},
    {"set_drawn_gain_out_of_range", "", {"uncertainty.sensors.gain_a={ uniform = 0.6 }"},
     "uncertainty.sensors.gain_a", 1, "--set[1]", "draws reach"},
    {"bad_gain_design", "[observer]\ngain = \"luenberger\"\n", {}, "observer.gain", 2, nullptr, "must be one of"},
    {"paper_key_with_other_gain", "[[observers]]\ngain = \"kubota\"\nc_alpha = 2.0\n", {}, "observers[0].c_alpha", 3,
     nullptr, "applies to gain = \"paper\" only"},
    {"pole_factor_below_one", "[observer]\ngain = \"kubota\"\npole_factor = 0.5\n", {}, "observer.pole_factor", 3,
     nullptr, "must be >= 1"},
    {"omega_lambda_zero", "[observer]\ngain = \"hinkkanen_luomi\"\nomega_lambda = 0\n", {}, "observer.omega_lambda", 3,
     nullptr, "must be > 0"},
    {"lambda0_negative", "[[observers]]\ngain = \"hinkkanen_luomi\"\nlambda0 = -1\n", {}, "observers[0].lambda0", 3,
     nullptr, "must be >= 0"},
    {"kappa_with_other_gain", "[[observers]]\ngain = \"hinkkanen_luomi\"\nkappa = 6\n", {}, "observers[0].kappa", 3,
     nullptr, "applies to gain = \"sangwongwanich\" only"},
    {"lambda0_with_other_gain", "[observer]\nlambda0 = 1\n", {}, "observer.lambda0", 2, nullptr,
     "applies to gain = \"hinkkanen_luomi\" only"},
    {"shift_angle_with_k_c", "[observer]\nshift_angle = 20\nk_c = 6\n", {}, "observer.k_c", 3, nullptr,
     "give one of the two"},
    {"shift_angle_right_angle", "[observer]\nshift_angle = 90\n", {}, "observer.shift_angle", 2, nullptr,
     "must be in (-90, 90)"},
    {"shift_angle_nafo", "[[observers]]\nkind = \"nafo\"\nshift_angle = 20\n", {}, "observers[0].shift_angle", 3,
     nullptr, "algebraic"},
    {"shift_angle_scheduled_sign", "[observer]\nk_f = \"omega_hat\"\nshift_angle = 20\n", {}, "observer.k_f", 2,
     nullptr, "the sign the angle follows"},
    {"shift_angle_k_f_const", "[observer]\nshift_angle = 20\nk_f = \"const\"\nk_f_const = 2\n", {},
     "observer.k_f_const", 4, nullptr, "must stay 1"},
    {"shift_angle_inherited_k_c", "[observer]\nshift_angle = 20\n[[observers]]\nk_c = 6\n", {}, "observers[0].k_c", 4,
     nullptr, "inherited from [observer]"},
    {"current_input_unknown", "[observer]\ncurrent_input = \"midpoint\"\n", {}, "observer.current_input", 2, nullptr,
     "must be one of"},
    {"current_input_own_step", "[[observers]]\nkind = \"reduced_order\"\ncurrent_input = \"held\"\n", {},
     "observers[0].current_input", 3, nullptr, "discretizes itself"},
    {"current_input_error_without_estimate", "[[observers]]\nkind = \"mras\"\ncurrent_input = \"error_held\"\n", {},
     "observers[0].current_input", 3, nullptr, "does not have"},
    {"current_input_exact_hold", "[observer]\nmethod = \"exact_hold\"\ncurrent_input = \"interpolated\"\n", {},
     "observer.current_input", 3, nullptr, "takes current_input = \"held\""},
    {"observer_hold_terms_without_exact_hold", "[observer]\nhold_terms = 8\n", {}, "observer.hold_terms", 2, nullptr,
     "applies to method = \"exact_hold\" only"},
    {"observer_hold_terms_fraction", "[observer]\nmethod = \"exact_hold\"\nhold_terms = 6.5\n", {},
     "observer.hold_terms", 3, nullptr, "a whole number"},
    {"current_input_continuous_euler", "[observer]\nmethod = \"euler\"\ncurrent_input = \"continuous\"\n", {},
     "observer.current_input", 3, nullptr, "method = \"rk4\""},
    {"filter_preset_unknown", "[observer]\nfilter_bandwidth = \"lab\"\n", {}, "observer.filter_bandwidth", 2, nullptr,
     "must be one of"},
    {"filter_reading_with_number", "[observer]\nfilter_bandwidth = 0.1\nfilter_reading = \"time_constant\"\n", {},
     "observer.filter_reading", 3, nullptr, "named filter_bandwidth"},
    {"shift_angle_swept_gain", "[observer]\nshift_angle = 20\n[[linear.sweep]]\nparam = \"gamma\"\nvalues = [0.5]\n",
     {}, "linear.sweep[0].param", 4, nullptr, "shift_angle"},
    // Study names become directories (issue 15, item 7).
    {"name_dot_dot", "[study]\nname = \"..\"\n", {}, "study.name", 2, nullptr, "not starting with '.'"},
    {"name_dot", "[study]\nname = \".\"\n", {}, "study.name", 2, nullptr, "becomes a directory"},
    {"name_newline", "[study]\nname = \"a\\nb\"\n", {}, "study.name", 2, nullptr, "becomes a directory"},
    {"name_control", "[study]\nname = \"a\\u0007b\"\n", {}, "study.name", 2, nullptr, "becomes a directory"},
    {"name_nul", "[study]\nname = \"a\\u0000b\"\n", {}, "study.name", 2, nullptr, "becomes a directory"},
    {"name_space", "[study]\nname = \"my study\"\n", {}, "study.name", 2, nullptr, "becomes a directory"},
    {"plant_step_model_side", "[uncertainty]\nstep_at = 1.0\n", {}, "uncertainty.step_at", 2, nullptr, "side = \"plant\""},
    {"gamma_p_nafo", "[observer]\nkind = \"nafo\"\ngamma_p = 0.5\n", {}, "observer.gamma_p", 3, nullptr, "algebraic"},
    {"flux_lost_below_bias", "[thresholds]\nflux_lost = 0.01\n", {}, "thresholds.flux_lost", 2, nullptr,
     "above flux_bias"},
    // [tolerance] searches the study's own errors, scaled by their half-widths.
    {"tolerance_without_errors", "[tolerance]\nreach = 2.0\n", {}, "tolerance.errors", 1, nullptr,
     "no uncertain quantity"},
    {"tolerance_unknown_error", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nerrors = [\"Rs\", \"Rq\"]\n", {},
     "tolerance.errors", 4, nullptr, "'Rq' is not a key of [uncertainty]"},
    {"tolerance_error_not_uncertain", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nerrors = [\"Rr\"]\n", {},
     "tolerance.errors", 4, nullptr, "'Rr' has no distribution"},
    {"tolerance_error_fixed_nominal", "[uncertainty]\nRs = 1.0\n[tolerance]\nerrors = [\"Rs\"]\n", {},
     "tolerance.errors", 4, nullptr, "never leaves its nominal"},
    {"tolerance_error_twice", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nerrors = [\"Rs\", \"Rs\"]\n", {},
     "tolerance.errors", 4, nullptr, "listed twice"},
    {"tolerance_bad_reach", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nreach = 0.0\n", {},
     "tolerance.reach", 4, nullptr, "must be in (0, 1000]"},
    {"tolerance_unknown_key", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nerror = [\"Rs\"]\n", {},
     "tolerance.error", 4, nullptr, "did you mean 'tolerance.errors'"},
    {"tolerance_level_one", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nlevel = 1.0\n", {},
     "tolerance.level", 4, nullptr, "must be in [0, 1)"},
    {"tolerance_tornado_not_a_cell", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\ntornado = [0.123, 0.5]\n", {},
     "tolerance.tornado", 4, nullptr, "(0.123, 0.5) is not a cell of [grid]"},
    {"tolerance_tornado_one_number", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\ntornado = [0.1]\n", {},
     "tolerance.tornado", 4, nullptr, "expected [speed, torque]"},
    {"tolerance_others_unknown", "[uncertainty]\nRs = { uniform = 0.1 }\n[tolerance]\nothers = \"drawn\"\n", {},
     "tolerance.others", 4, nullptr, "\"nominal\", \"sampled\""},
};

// A directory given as the study file is refused (it opened as an empty
// stream and ran the defaults; issue 15, item 4).
TEST(BadStudyFile, DirectoryIsRefusedByRunAndValidate) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path out = dir / "out";
  for (const char* cmd : {"run", "validate"}) {
    std::vector<std::string> args = {cmd, dir.string()};
    if (std::string(cmd) == "run") args.insert(args.end(), {"--out", out.string(), "--quiet", "--no-render"});
    const auto r = run_imrobust(args);
    EXPECT_EQ(r.status, 2) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find("is a directory, not a study file"), std::string::npos) << cmd << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(out));
}

// A file name outside the safe alphabet gives its safe spelling as the name.
TEST(BadStudyFile, UnsafeFileNameGivesASafeDefaultName) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "my study.toml", "[mc]\nsamples = 1\n");
  const auto r = run_imrobust({"validate", (dir / "my study.toml").string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("study 'my_study'"), std::string::npos) << r.out;
}

INSTANTIATE_TEST_SUITE_P(Inputs, BadStudy, ::testing::ValuesIn(kBadInputs),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(BadStudyFile, MissingFileExitsTwo) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path out = dir / "out";
  const auto r = run_imrobust({"run", (dir / "no_such_study.toml").string(), "--out", out.string(), "--quiet"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no_such_study.toml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cannot open"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// Cells stream through, but one cell's instances (samples x observers) and
// every cell's map rows are held at once: 1e6 samples x 2000 observers is
// about 2 TB.
TEST(BadStudyFile, BeyondMemoryIsRefused) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml";
  std::string text = "[mc]\nsamples = 1000000\n";
  for (int k = 0; k < 2000; ++k) text += "[[observers]]\n";
  imr::test::write_file(study, text);
  const fs::path out = dir / "out";
  const auto r = run_imrobust({"run", study.string(), "--out", out.string(), "--quiet", "--no-render"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find(study.string() + ":2:11: key 'mc.samples': beyond memory: "), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(BadStudyFile, ValidateReportsEveryProblemAtOnce) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml";
  imr::test::write_file(study, "[observer]\ngamma = -1.0\nk_c = \"x\"\n[mc]\nsamples = 0\n");
  const auto r = run_imrobust({"validate", study.string()});
  EXPECT_EQ(r.status, 2);
  for (const char* key : {"observer.gamma", "observer.k_c", "mc.samples"})
    EXPECT_NE(r.err.find(std::string("key '") + key + "'"), std::string::npos) << r.err;
}

TEST(BadUsage, UnknownOptionExitsTwo) {
  const auto r = run_imrobust({"run", "--no-such-option"});
  EXPECT_EQ(r.status, 2) << r.err;
}

}  // namespace

// simulate's cell from the command line (issue 15, item 9): a NaN or an
// absurd value named as the flag, not as an internal --set.
TEST(BadStudyFile, SimulateCellFlagsAreChecked) {
  const fs::path dir = imr::test::scratch_dir();
  imr::test::write_file(dir / "s.toml", "[mc]\nsamples = 1\n");
  for (const char* v : {"nan", "1e308", "-11"}) {
    const auto r = run_imrobust({"simulate", (dir / "s.toml").string(), "--speed", v, "--torque", "0.5", "--out",
                                 (dir / "o").string(), "--quiet"});
    EXPECT_EQ(r.status, 2) << v << ": " << r.err;
    EXPECT_NE(r.err.find("--speed"), std::string::npos) << v << ": " << r.err;
    EXPECT_EQ(r.err.find("--set["), std::string::npos) << v << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(dir / "o"));
  // A grid in rpm and N m: the range in those units, spelled as the study's
  // messages and figures spell them.
  const auto r = run_imrobust({"simulate", std::string(IMROBUST_STUDIES) + "/my_motor.toml", "--speed", "10",
                               "--torque", "1000", "--out", (dir / "o").string(), "--quiet"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--torque 1000: must be a finite number within +-194.068 N m (10 p.u.)"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "o"));
}
