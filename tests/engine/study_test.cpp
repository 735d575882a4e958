// Study loading: defaults, presets, overrides, SI conversion.
#include <gtest/gtest.h>

#include "engine/study.h"

namespace {

using namespace imr::engine;

Study from_text(const std::string& text, const std::vector<std::string>& sets = {}) {
  return load_study("test.toml", sets, text);
}

TEST(StudyDefaults, AreThePapers) {
  const Study st = from_text("");
  EXPECT_EQ(st.machine.Rs, 0.035);
  EXPECT_EQ(st.machine.Lm, 1.95);
  EXPECT_NEAR(st.machine.J, 62.83, 0.01);
  ASSERT_EQ(st.observers.size(), 1u);
  EXPECT_EQ(st.observers[0].gains.gamma, 0.8);
  EXPECT_EQ(st.observers[0].gains.c_psi, 0.2);
  EXPECT_EQ(st.init_speed_error, 0.02);
  EXPECT_EQ(st.init_flux_error, 0.02);
  EXPECT_EQ(st.mode, imr::ControlMode::dynamometer);
  EXPECT_NEAR(st.base_config.Ts, 0.0471238898038469, 1e-15);
  EXPECT_EQ(st.resolved["observer"]["reading"], "working");
  EXPECT_EQ(st.resolved["observer"]["nafo_sign"], -1);
}

TEST(StudyPresets, LiteralReadingExpandsToThePrintedSigns) {
  const Study st = from_text("[observer]\nkind = \"nafo\"\nreading = \"literal\"\n");
  EXPECT_EQ(st.observers[0].config.nafo_sign, 1);
  EXPECT_EQ(st.observers[0].config.kf_rule_sign, -1);
  EXPECT_EQ(st.resolved["observer"]["nafo_sign"], 1);
}

TEST(StudyObservers, EntriesOverrideTheBaseObserver) {
  const Study st = from_text(
      "[observer]\nc_alpha = 2.0\n[[observers]]\nlabel = \"a\"\n[[observers]]\nlabel = \"b\"\nc_alpha = 3.0\n");
  ASSERT_EQ(st.observers.size(), 2u);
  EXPECT_EQ(st.observers[0].gains.c_alpha, 2.0);
  EXPECT_EQ(st.observers[1].gains.c_alpha, 3.0);
}

TEST(StudyOverrides, AreTomlValuesAndRecorded) {
  const Study st = from_text("", {"observer.kind=\"nafo\"", "grid.torque=[-0.75]", "mc.samples=3"});
  EXPECT_EQ(st.observers[0].config.kind, imr::ObserverKind::nafo);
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
