// A machine from its nameplate ([machine.nameplate]): the per-unit values,
// the designed controller and its defaults, grids in rpm and N m, the axes
// of their figures, and the errors a wrong nameplate or unit gets.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "engine/figures/drive_lines.h"
#include "engine/figures/manifest_facts.h"
#include "engine/study.h"
#include "kernels/control_design.h"
#include "kernels/instance.h"

namespace {

using namespace imr::engine;

Study from_text(const std::string& text, const std::vector<std::string>& sets = {}) {
  return load_study("test.toml", sets, text);
}

// studies/my_motor.toml's machine, the expected values worked out by hand here.
const std::string kMotor =
    "[machine]\nunits = \"si\"\nRs = 3.0\nRr = 2.7\nLm = 0.30\nLs = 0.312\nLr = 0.312\nJ = 0.0045\n"
    "[machine.nameplate]\nvoltage = 400\ncurrent = 4.4\nfrequency = 50\npower = 2200\nspeed = 1430\n";

TEST(Nameplate, SetsTheBaseInTheTablesConvention) {
  const Study st = from_text(kMotor);
  const double i_b = std::sqrt(3.0) * 4.4, z_b = 400 / i_b, p_b = 400 * i_b, w_b = 2 * std::numbers::pi * 50;
  EXPECT_NEAR(st.machine.Rs, 3.0 / z_b, 1e-12);
  EXPECT_NEAR(st.machine.Rr, 2.7 / z_b, 1e-12);
  EXPECT_NEAR(st.machine.Lm, w_b * 0.30 / z_b, 1e-12);
  EXPECT_NEAR(st.machine.Ls, w_b * 0.312 / z_b, 1e-12);
  // J_pu = omega_b T_M, T_M = J omega_mb^2 / P_b with omega_mb = omega_b / 2 (1430 rpm: 4 poles).
  EXPECT_NEAR(st.machine.J, w_b * 0.0045 * (w_b / 2) * (w_b / 2) / p_b, 1e-9);
  EXPECT_EQ(st.resolved["machine"]["pole_pairs"], 2);
  const auto& derived = st.resolved["machine"]["derived"];
  EXPECT_NEAR(derived["base"]["torque"].get<double>(), p_b * 2 / w_b, 1e-9);
  EXPECT_NEAR(derived["rated"]["speed"].get<double>(), 1430.0 / 1500, 1e-12);
  EXPECT_NEAR(derived["rated"]["torque"].get<double>(), 2200 / (1430 * 2 * std::numbers::pi / 60) / (p_b * 2 / w_b),
              1e-12);
}

TEST(Nameplate, DesignsTheControllerAndItsDefaults) {
  const Study st = from_text(kMotor);
  const auto& derived = st.resolved["machine"]["derived"]["rated"];
  const double rated_torque = derived["torque"].get<double>(), rated_speed = derived["speed"].get<double>();
  const double flux = imr::rated_flux_sq(st.machine, rated_speed, rated_torque);
  const imr::ControllerParams<double> want =
      imr::designed_control(st.machine, 150e-6 * 2 * std::numbers::pi * 50, 1.2 * rated_torque, flux);
  EXPECT_EQ(st.resolved["control"]["gains"], "designed");
  EXPECT_EQ(st.control.x12.kp, want.x12.kp);
  EXPECT_EQ(st.control.flux.ki, want.flux.ki);
  EXPECT_EQ(st.control.speed.kp, want.speed.kp);
  EXPECT_EQ(st.control.speed.limit, want.speed.limit);
  EXPECT_EQ(st.control.x21_ref, flux);
  EXPECT_NEAR(st.resolved["control"]["torque_limit"].get<double>(), 1.2 * rated_torque, 1e-12);
  // The rule follows run.Ts: half the period, twice the inner bandwidth.
  const Study fast = from_text(kMotor + "[run]\nTs = 75e-6\n");
  EXPECT_GT(fast.control.x12.kp, 2 * st.control.x12.kp);
  // A given gain or limit overrides the rule; Table II on request.
  const Study given = from_text(kMotor + "[control]\nx12_kp = 3.5\ntorque_limit = 0.8\n");
  EXPECT_EQ(given.control.x12.kp, 3.5);
  EXPECT_EQ(given.control.x22.kp, want.x22.kp);
  EXPECT_NEAR(given.control.speed.limit, imr::x12_limit_of_torque(0.8, given.machine), 1e-12);
  const Study table2 = from_text(kMotor + "[control]\ngains = \"table2\"\n");
  EXPECT_EQ(table2.control.x12.kp, imr::paper_control(table2.machine).x12.kp);
  EXPECT_EQ(table2.control.x21_ref, flux);  // still the nameplate's flux
}

TEST(Nameplate, WithoutOneTheStudyKeepsTableII) {
  const Study st = from_text("");
  const imr::ControllerParams<double> paper = imr::paper_control(st.machine);
  EXPECT_EQ(st.resolved["control"]["gains"], "table2");
  EXPECT_EQ(st.control.x12.kp, paper.x12.kp);
  EXPECT_EQ(st.control.speed.limit, paper.speed.limit);
  EXPECT_EQ(st.control.x21_ref, 1.0);
  EXPECT_FALSE(st.resolved["machine"].contains("derived"));
  // The rule on request, for Table I's machine: Table II within 12 %.
  const Study designed = from_text("[control]\ngains = \"designed\"\n");
  EXPECT_NEAR(designed.control.x12.kp / paper.x12.kp, 1.0, 0.12);
  EXPECT_NE(designed.control.x12.kp, paper.x12.kp);
}

TEST(Nameplate, GridInRpmAndNewtonMetres) {
  const Study st = from_text(kMotor + "[grid]\nspeed_unit = \"rpm\"\ntorque_unit = \"Nm\"\n"
                                      "speed = [-150, 0, 300]\ntorque = [-14.7, 5]\n");
  const double t_b = 400 * std::sqrt(3.0) * 4.4 * 2 / (2 * std::numbers::pi * 50);
  ASSERT_EQ(st.grid_speed.size(), 3u);
  EXPECT_NEAR(st.grid_speed[0], -0.1, 1e-15);
  EXPECT_NEAR(st.grid_speed[2], 0.2, 1e-15);
  EXPECT_NEAR(st.grid_torque[0], -14.7 / t_b, 1e-15);
  EXPECT_EQ(st.resolved["grid"]["speed"][0], -150.0);  // recorded as written
  EXPECT_EQ(st.resolved["grid"]["per_pu"]["speed"], 1500.0);
  EXPECT_NEAR(st.resolved["grid"]["per_pu"]["torque"].get<double>(), t_b, 1e-9);
  // Hz: electrical, f_b per p.u.
  const Study hz = from_text(kMotor + "[grid]\nspeed_unit = \"Hz\"\nspeed = [-5, 10]\n");
  EXPECT_NEAR(hz.grid_speed[1], 0.2, 1e-15);
  // The default grid in a unit is the p.u. default, converted.
  const Study def = from_text(kMotor + "[grid]\nspeed_unit = \"rpm\"\n");
  EXPECT_NEAR(def.grid_speed.front(), -0.3, 1e-15);
  EXPECT_NEAR(def.resolved["grid"]["speed"][0].get<double>(), -450, 1e-9);
}

TEST(Nameplate, FiguresShowTheGridsUnits) {
  const ManifestFacts facts = manifest_facts(R"({"study": {"machine": {"per_unit": {"Rr": 0.05}},
      "control": {"flux_ref": 0.83, "torque_limit": 0.9},
      "grid": {"speed_axis": "rotor", "speed_unit": "rpm", "torque_unit": "Nm",
               "per_pu": {"speed": 1500, "torque": 19.4}}}})");
  EXPECT_EQ(speed_axis_label(facts.lines), "rotor speed n (rpm)");
  EXPECT_EQ(torque_axis_label(facts.lines), "torque T_L (N m)");
  imr::plots::MapFigure f;
  imr::plots::MapPanel p;
  p.field = {{-0.1, 0.2}, {-0.5, 0.5}, {0, 0, 0, 0}};
  add_drive_lines(p, facts.lines, p.field.x, p.field.y, {});
  f.panels.push_back(p);
  show_in_grid_units(f, facts.lines);
  const imr::plots::MapPanel& q = f.panels[0];
  EXPECT_EQ(q.field.x, (std::vector<double>{-150, 300}));
  EXPECT_NEAR(q.field.y[0], -9.7, 1e-12);
  EXPECT_EQ(f.x_axis.label, "rotor speed n (rpm)");
  // omega_s = 0 in N m per rpm: T = -psi^2/Rr * omega, so the slope scales by 19.4/1500.
  const imr::plots::PolylineOverlay& sync = q.lines.at(0);
  const double slope = (sync.y[1] - sync.y[0]) / (sync.x[1] - sync.x[0]);
  EXPECT_NEAR(slope, -0.83 / 0.05 * 19.4 / 1500, 1e-12);
  // A damaged factor draws in p.u.
  const ManifestFacts bad = manifest_facts(R"({"study": {"machine": {"per_unit": {"Rr": 0.05}},
      "control": {"flux_ref": 1, "torque_limit": 0.9},
      "grid": {"speed_axis": "rotor", "speed_unit": "rpm", "per_pu": {"speed": -3}}}})");
  EXPECT_EQ(bad.lines.speed_per_pu, 1.0);
}

// Each error names its key and says why.
void expect_issue(const std::string& text, const std::string& key, const std::string& part) {
  try {
    from_text(text);
    FAIL() << "accepted: " << text;
  } catch (const StudyError& e) {
    ASSERT_FALSE(e.issues.empty());
    bool found = false;
    for (const auto& i : e.issues) found |= i.key == key && i.text().find(part) != std::string::npos;
    EXPECT_TRUE(found) << e.issues[0].text();
  }
}

TEST(Nameplate, ErrorsNameTheKey) {
  const std::string machine = "[machine]\nunits = \"si\"\nRs = 3.0\nRr = 2.7\nLm = 0.30\nLs = 0.312\nLr = 0.312\n";
  expect_issue(machine + "[machine.nameplate]\nvoltage = 400\ncurrent = 4.4\nfrequency = 50\npower = 2200\n",
               "machine.nameplate.speed", "needs its rated voltage, current, frequency, power and speed");
  expect_issue(kMotor + "[machine.base]\nimpedance = 50\n", "machine.base.impedance", "not both");
  expect_issue(machine + "[machine.nameplate]\nvoltage = 400\ncurrent = 4.4\nfrequency = 50\npower = 2200\n"
                         "speed = 3100\n",
               "machine.nameplate.speed", "not below the synchronous speed 3000 rpm");
  expect_issue(machine + "pole_pairs = 3\n[machine.nameplate]\nvoltage = 400\ncurrent = 4.4\nfrequency = 50\n"
                         "power = 2200\nspeed = 1430\n",
               "machine.nameplate.speed", "synchronous speed 1000 rpm (60 f/p)");
  expect_issue(kMotor + "[machine.nameplate.extra]\n", "machine.nameplate.extra", "");
  expect_issue("[grid]\ntorque_unit = \"Nm\"\n", "grid.torque_unit", "needs the base power");
  expect_issue(kMotor + "[grid]\nspeed_unit = \"rpm\"\nspeed = [0, 16000]\n", "grid.speed", "beyond +-15000 rpm");
  expect_issue("[grid]\nspeed_unit = \"krpm\"\n", "grid.speed_unit", "");
}

}  // namespace
