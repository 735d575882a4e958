// Study loading: defaults, presets, overrides, SI conversion.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "engine/samples.h"
#include "engine/study.h"

namespace {

using namespace imr::engine;

// What the kernel makes of a full-order observer's keys.
imr::ObserverGains<double> gains(const ObserverChoice& o) {
  return imr::FullOrderAfo::params(imr::table1_pu(), o.keys.data(), 1.0);
}
imr::FullOrderOptions options(const ObserverChoice& o) { return imr::FullOrderAfo::options(o.keys.data()); }

Study from_text(const std::string& text, const std::vector<std::string>& sets = {}) {
  return load_study("test.toml", sets, text);
}

TEST(StudyDefaults, AreThePapers) {
  const Study st = from_text("");
  EXPECT_EQ(st.machine.Rs, 0.035);
  EXPECT_EQ(st.machine.Lm, 1.95);
  EXPECT_NEAR(st.machine.J, 62.83, 0.01);
  ASSERT_EQ(st.observers.size(), 1u);
  EXPECT_EQ(gains(st.observers[0]).gamma, 0.8);
  EXPECT_EQ(gains(st.observers[0]).c_psi, 0.2);
  EXPECT_EQ(st.init_speed_error, 0.02);
  EXPECT_EQ(st.init_flux_error, 0.02);
  EXPECT_EQ(st.mode, imr::ControlMode::dynamometer);
  EXPECT_NEAR(st.base_config.Ts, 0.0471238898038469, 1e-15);
  EXPECT_EQ(st.resolved["observer"]["reading"], "working");
  EXPECT_EQ(st.resolved["observer"]["nafo_sign"], -1);
}

TEST(StudyPresets, LiteralReadingExpandsToThePrintedSigns) {
  const Study st = from_text("[observer]\nkind = \"nafo\"\nreading = \"literal\"\n");
  EXPECT_EQ(options(st.observers[0]).nafo_sign, 1);
  EXPECT_EQ(options(st.observers[0]).kf_rule_sign, -1);
  EXPECT_EQ(st.resolved["observer"]["nafo_sign"], 1);
}

TEST(StudyObservers, EntriesOverrideTheBaseObserver) {
  const Study st = from_text(
      "[observer]\nc_alpha = 2.0\n[[observers]]\nlabel = \"a\"\n[[observers]]\nlabel = \"b\"\nc_alpha = 3.0\n");
  ASSERT_EQ(st.observers.size(), 2u);
  EXPECT_EQ(gains(st.observers[0]).c_alpha, 2.0);
  EXPECT_EQ(gains(st.observers[1]).c_alpha, 3.0);
}

// shift_angle is (28) with k_c = tan(phi) and the adaptation gains times
// cos(phi); entries inherit it and rotate their own gamma, and one that sets
// it to 0 is the unrotated base again.
TEST(StudyObservers, ShiftAngleSetsTheRotatedSpeedLaw) {
  const Study st = from_text(
      "[observer]\ngamma1 = 0.5\nshift_angle = 30\n[[observers]]\nlabel = \"a\"\n[[observers]]\nlabel = \"b\"\n"
      "gamma = 2.0\n[[observers]]\nlabel = \"c\"\nshift_angle = 0\n[[observers]]\nlabel = \"d\"\n"
      "shift_angle = -45\nk_f = \"const\"\n");
  ASSERT_EQ(st.observers.size(), 4u);
  const double c30 = std::cos(std::numbers::pi / 6);
  const auto& a = st.observers[0];
  EXPECT_EQ(a.keys[imr::fo_key::shift_angle], 30);
  EXPECT_DOUBLE_EQ(gains(a).k_c, std::tan(std::numbers::pi / 6));
  EXPECT_DOUBLE_EQ(gains(a).gamma, 0.8 * c30);
  EXPECT_DOUBLE_EQ(gains(a).gamma1, 0.5 * c30);
  EXPECT_EQ(options(a).kf, imr::KfMode::sign_hat);
  EXPECT_DOUBLE_EQ(gains(st.observers[1]).gamma, 2.0 * c30);
  EXPECT_DOUBLE_EQ(gains(st.observers[1]).gamma1, 0.5 * c30);
  const auto& c = st.observers[2];
  EXPECT_EQ(gains(c).k_c, 0.0);
  EXPECT_DOUBLE_EQ(gains(c).gamma, 0.8);
  EXPECT_DOUBLE_EQ(gains(c).gamma1, 0.5);
  const auto& d = st.observers[3];
  EXPECT_EQ(options(d).kf, imr::KfMode::constant);
  EXPECT_DOUBLE_EQ(gains(d).k_c, -1.0);
  EXPECT_DOUBLE_EQ(gains(d).gamma, 0.8 * std::sqrt(0.5));
  EXPECT_EQ(st.resolved["observer"]["k_f"], "sign_hat");  // the rule in force is recorded
  EXPECT_EQ(st.resolved["observer"]["gamma"], 0.8);       // the key as given
}

// Remark 4's two values of 1/T_i by name, from the nominal model's a3 and
// the flux reference, read as a bandwidth or as a time constant; entries
// inherit the name; a number stays a number.
TEST(StudyObservers, FilterBandwidthPresetsFollowRemarkFour) {
  const Study st = from_text(
      "[control]\nflux_ref = 0.81\n[observer]\nfilter = \"s_omega\"\nfilter_bandwidth = \"simulation\"\n"
      "[[observers]]\nlabel = \"a\"\n[[observers]]\nlabel = \"b\"\nfilter_bandwidth = \"laboratory\"\n"
      "[[observers]]\nlabel = \"c\"\nfilter_reading = \"time_constant\"\n[[observers]]\nlabel = \"d\"\n"
      "filter_bandwidth = \"laboratory\"\nfilter_reading = \"time_constant\"\n[[observers]]\nlabel = \"e\"\n"
      "filter_bandwidth = 0.3\n");
  ASSERT_EQ(st.observers.size(), 5u);
  const double a3 = imr::coefficients(st.machine).a3;
  EXPECT_GT(a3, 5.0);
  EXPECT_LT(a3, 5.6);
  EXPECT_DOUBLE_EQ(gains(st.observers[0]).filter_bw, 1.0 / (a3 * 0.81));
  EXPECT_DOUBLE_EQ(gains(st.observers[1]).filter_bw, 0.01 * a3);
  EXPECT_DOUBLE_EQ(gains(st.observers[2]).filter_bw, 1.0 / (1.0 / (a3 * 0.81)));
  EXPECT_DOUBLE_EQ(gains(st.observers[3]).filter_bw, 1.0 / (0.01 * a3));
  EXPECT_EQ(gains(st.observers[4]).filter_bw, 0.3);
  EXPECT_EQ(st.resolved["observers"][1]["filter_bandwidth"], "laboratory");
  EXPECT_DOUBLE_EQ(st.resolved["observers"][1]["filter_bandwidth_value"].get<double>(), 0.01 * a3);
  EXPECT_EQ(st.resolved["observers"][4]["filter_bandwidth"], 0.3);
  // Not given: the place chooses, s_omega the laboratory's value, the
  // NAFO's whole speed Table II's 0.01.
  const Study p = from_text(
      "[[observers]]\nfilter = \"s_omega\"\n[[observers]]\nkind = \"nafo\"\nfilter = \"speed\"\n"
      "[[observers]]\nfilter = \"s_omega\"\nfilter_bandwidth = \"table2\"\nfilter_reading = \"time_constant\"\n");
  EXPECT_DOUBLE_EQ(gains(p.observers[0]).filter_bw, 0.01 * imr::coefficients(p.machine).a3);
  EXPECT_EQ(p.resolved["observers"][0]["filter_bandwidth"], "laboratory");
  EXPECT_DOUBLE_EQ(gains(p.observers[1]).filter_bw, 0.01);
  EXPECT_EQ(p.resolved["observers"][1]["filter_bandwidth"], "table2");
  EXPECT_DOUBLE_EQ(gains(p.observers[2]).filter_bw, 100.0);
}

// current_input: the default is interpolated; entries inherit a choice; an
// observer that discretizes itself is not given one (and runs as by default).
TEST(StudyObservers, CurrentInputIsInheritedAndDefaultsToInterpolated) {
  EXPECT_EQ(from_text("").observers[0].current_input, imr::ObserverCurrent::interpolated);
  const Study st = from_text(
      "[observer]\ncurrent_input = \"continuous\"\n[[observers]]\nlabel = \"a\"\n[[observers]]\nlabel = \"b\"\n"
      "current_input = \"error_held\"\n[[observers]]\nlabel = \"c\"\nkind = \"reduced_order\"\n");
  EXPECT_EQ(st.observers[0].current_input, imr::ObserverCurrent::continuous);
  EXPECT_EQ(st.observers[1].current_input, imr::ObserverCurrent::error_held);
  EXPECT_FALSE(st.resolved["observers"][2].contains("current_input"));
  // not the inherited "continuous", which would integrate it with the plant
  EXPECT_EQ(imr::engine::block_config(st, st.observers[2]).observer_current, imr::ObserverCurrent::interpolated);
  EXPECT_EQ(imr::engine::block_config(st, st.observers[1]).observer_current, imr::ObserverCurrent::error_held);
  const Study eh = from_text("[observer]\nmethod = \"exact_hold\"\n");
  EXPECT_EQ(eh.observers[0].current_input, imr::ObserverCurrent::held);
  EXPECT_EQ(eh.resolved["observer"]["current_input"], "held");
}

// The plant's step and the observer's exact hold are set apart: run.hold_terms
// is the plant's, observer.hold_terms the observer's.
TEST(StudyPlant, DefaultIsByModeAndTheHoldTermsAreSetApart) {
  const Study d = from_text("");
  EXPECT_EQ(d.base_config.plant, imr::PlantMethod::by_mode);
  EXPECT_EQ(d.resolved["run"]["plant_method"], "by_mode");
  EXPECT_EQ(imr::plant_step(imr::engine::block_config(d, d.observers[0])), imr::PlantMethod::exact_hold);
  const Study s = from_text("[control]\nmode = \"speed\"\n[run]\nduration = 4.0\n");
  EXPECT_EQ(imr::plant_step(imr::engine::block_config(s, s.observers[0])), imr::PlantMethod::rk4);
  const Study eh = from_text("[run]\nhold_terms = 7\n[observer]\nmethod = \"exact_hold\"\nhold_terms = 9\n");
  EXPECT_EQ(eh.base_config.hold_terms, 7);
  EXPECT_EQ(imr::FullOrderAfo::options(eh.observers[0].keys.data()).hold_terms, 9);
}

TEST(StudyOverrides, AreTomlValuesAndRecorded) {
  const Study st = from_text("", {"observer.kind=\"nafo\"", "grid.torque=[-0.75]", "mc.samples=3"});
  EXPECT_EQ(st.observers[0].observer, imr::observer_index("nafo"));
  EXPECT_EQ(st.grid_torque, std::vector<double>{-0.75});
  EXPECT_EQ(st.samples, 3);
  EXPECT_EQ(st.overrides.size(), 3u);
}

TEST(StudyGrid, TableFormIsInclusive) {
  const Study st = from_text("[grid]\nspeed = { from = -1.0, to = 1.0, steps = 5 }\n");
  EXPECT_EQ(st.grid_speed, (std::vector<double>{-1, -0.5, 0, 0.5, 1}));
}

TEST(StudyMachine, SiValuesConvertWithTheBaseImpedance) {
  const Study st = from_text(
      "[machine]\nunits = \"si\"\nRs = 2.92\nRr = 3.36\nLm = 0.422\nLs = 0.439\nLr = 0.439\n[machine.base]\nimpedance = 68.0\n");
  EXPECT_NEAR(st.machine.Rs, 2.92 / 68.0, 1e-12);
  EXPECT_NEAR(st.machine.Lm, 2 * 3.141592653589793 * 50 * 0.422 / 68.0, 1e-12);
  EXPECT_EQ(st.resolved["machine"]["per_unit"]["Rs"], st.machine.Rs);
}

TEST(StudyMachine, SiInertiaConvertsWithBasePowerAndPolePairs) {
  // Table I's bases: U_b = 400 V, I_b = 19 A, P_b = 7.6 kW, 4 poles, 50 Hz.
  // J = 0.0616 kg m^2 -> T_M = J (omega_b/p)^2 / P_b = 0.2 s -> J_pu = omega_b T_M.
  const std::string machine = "[machine]\nunits = \"si\"\nRs = 2.92\nRr = 3.36\nLm = 0.422\nLs = 0.439\nLr = 0.439\n";
  const Study st = from_text(machine + "J = 0.0616\n[machine.base]\nvoltage = 400.0\ncurrent = 19.0\n");
  const double omega_b = 2 * 3.141592653589793 * 50, omega_mb = omega_b / 2;
  EXPECT_NEAR(st.machine.J, omega_b * 0.0616 * omega_mb * omega_mb / 7600.0, 1e-9);
  EXPECT_NEAR(st.machine.J, 62.83, 0.01);  // the p.u. default: Table I's machine with T_M = 0.2 s
  EXPECT_EQ(st.resolved["machine"]["base"]["power"], 7600.0);
  EXPECT_EQ(st.resolved["machine"]["J"], 0.0616);  // the study's own SI value
  EXPECT_EQ(st.resolved["machine"]["per_unit"]["J"], st.machine.J);

  // Two pole pairs fewer inertia for the same J: omega_mb doubles, J_pu x4.
  const Study p1 = from_text(machine + "J = 0.0616\npole_pairs = 1\n[machine.base]\nimpedance = 21.05\npower = 7600.0\n");
  EXPECT_NEAR(p1.machine.J, 4 * st.machine.J, 1e-9);

  // Without J an SI study keeps the p.u. default, recorded only as p.u.
  const Study none = from_text(machine + "[machine.base]\nimpedance = 68.0\n");
  EXPECT_NEAR(none.machine.J, 62.83, 0.01);
  EXPECT_FALSE(none.resolved["machine"].contains("J"));

  // An SI inertia with only a base impedance has no base power.
  try {
    from_text(machine + "J = 0.0616\n[machine.base]\nimpedance = 68.0\n");
    FAIL() << "an SI inertia without a base power must be refused";
  } catch (const StudyError& e) {
    ASSERT_EQ(e.issues.size(), 1u);
    EXPECT_EQ(e.issues[0].key, "machine.J");
    EXPECT_EQ(e.issues[0].line, 8);
    EXPECT_NE(e.issues[0].reason.find("base power"), std::string::npos);
  }
}

TEST(StudyOverrides, AddressOneObserverEntryByIndexOrLabel) {
  const std::string text = "[[observers]]\nlabel = \"a\"\nk_c = 1.0\n[[observers]]\nlabel = \"b\"\nk_c = 2.0\n";
  const Study st = from_text(text, {"observers[1].k_c=5.0", "observers[a].c_alpha=3.0"});
  EXPECT_EQ(gains(st.observers[0]).k_c, 1.0);
  EXPECT_EQ(gains(st.observers[0]).c_alpha, 3.0);
  EXPECT_EQ(gains(st.observers[1]).k_c, 5.0);
  EXPECT_EQ(st.resolved["observers"][1]["k_c"], 5.0);

  auto refused = [&](const std::string& set, const std::string& key, const std::string& reason) {
    try {
      from_text(text, {set});
      ADD_FAILURE() << set << " must be refused";
    } catch (const StudyError& e) {
      ASSERT_EQ(e.issues.size(), 1u) << e.what();
      EXPECT_EQ(e.issues[0].source, "--set[1]");
      EXPECT_EQ(e.issues[0].key, key);
      EXPECT_NE(e.issues[0].reason.find(reason), std::string::npos) << e.issues[0].reason;
    }
  };
  refused("observers[2].k_c=1.0", "observers[2].k_c", "2 entries, numbered from 0");
  refused("observers[c].k_c=1.0", "observers[c].k_c", "labels: a, b");
  refused("observers[0]=1.0", "observers[0]", "expected observers[K].key");
  // The value is validated like the file's own: the key path names the entry.
  refused("observers[b].k_c=-1.0", "observers[1].k_c", "must be");
  try {
    from_text("", {"observers[0].k_c=1.0"});
    ADD_FAILURE();
  } catch (const StudyError& e) {
    EXPECT_NE(e.issues[0].reason.find("observer.KEY"), std::string::npos);
  }
}

TEST(StudyErrors, CarryLineAndKey) {
  try {
    from_text("\n[observer]\ngamma = true\n");
    FAIL();
  } catch (const StudyError& e) {
    ASSERT_EQ(e.issues.size(), 1u);
    EXPECT_EQ(e.issues[0].line, 3);
    EXPECT_EQ(e.issues[0].key, "observer.gamma");
    EXPECT_EQ(e.issues[0].text().rfind("test.toml:3:", 0), 0u);
  }
}

}  // namespace

namespace {

// Non-ASCII text the TOML library classifies safely is kept as written; a
// refused code point (see bad_study_test) still fits in a string as an escape.
TEST(StudyText, NonAsciiOutsideTheRefusedRangesAndEscapesAreKept) {
  const Study st = from_text("# snowman \xe2\x98\x83\n[study]\ndescription = \"\xe2\x98\x83 caf\\u00e9\"\n");
  EXPECT_EQ(st.description, "\xe2\x98\x83 caf\xc3\xa9");
}

}  // namespace
