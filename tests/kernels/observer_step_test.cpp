// The observer's step over one sample (DriveConfig::observer_current): the
// default must converge to the continuous observer as the sample period is
// halved, in the closed loop's least-damped observer mode and in simulation.
// kernels/README.md, "The observer step", has the mechanism these tests pin.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>

#include "kernels/linear.h"
#include "tests/kernels/closed_loop.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

const double kTs = DriveConfig{}.Ts;

struct ModeResult {
  double adaptation_re = NAN;  // Re(s) of the observer mode near 4.8 rad per p.u. time
  double max_real = NAN;
};

// The closed loop at (0.3, 0.5), exact model: the pair with 1 < Im(s) < 20
// is the adaptation/observer mode the held current moves (about 245 Hz at
// omega_b = 2 pi 50); the controller's and the rotation's modes are slower.
ModeResult closed_loop_mode(GainDesign gain, ControlMode mode, ObserverCurrent current, double Ts) {
  DriveConfig cfg;
  cfg.mode = mode;
  cfg.Ts = Ts;
  cfg.observer_current = current;
  InstanceSpec s = paper_instance();
  testing::set_gain(s, gain);
  prepare(s, Ts);
  LinearOptions o;
  o.analysis = Analysis::closed_loop;
  const LinearResult r = linearize(s, cfg, OperatingPoint{0.3, 0.5}, o);
  ModeResult m;
  if (!r.equilibrium) return m;
  m.max_real = r.max_real;
  int found = 0;
  for (int k = 0; k < r.n_eig; ++k)
    if (r.s[k].imag() > 1 && r.s[k].imag() < 20) m.adaptation_re = r.s[k].real(), ++found;
  EXPECT_EQ(found, 1) << "one observer pair expected in 1 < Im(s) < 20";
  return m;
}

struct Case {
  GainDesign gain;
  ControlMode mode;
  const char* name;
};
constexpr Case kCases[] = {
    {GainDesign::paper, ControlMode::dynamometer, "paper, dynamometer"},
    {GainDesign::paper, ControlMode::speed, "paper, speed"},
    {GainDesign::kubota, ControlMode::dynamometer, "Kubota, dynamometer"},
    {GainDesign::kubota, ControlMode::speed, "Kubota, speed"},
    {GainDesign::zero, ControlMode::dynamometer, "zero gain, dynamometer"},
    {GainDesign::zero, ControlMode::speed, "zero gain, speed"},
};

// At Ts, Ts/2 and Ts/4 the default's observer mode sits on the continuous
// observer's (the observer integrated with the plant's current at every
// sub-step) to 2e-3 per p.u. time; the held current is off by O(Ts), about
// 0.29 at Ts (the sign depends on the control mode), halving with the step.
TEST(ObserverStep, DefaultConvergesToTheContinuousObserver) {
  ASSERT_EQ(DriveConfig{}.observer_current, ObserverCurrent::interpolated);
  for (const Case& c : kCases) {
    double held_gap[3];
    for (int d = 0; d < 3; ++d) {
      const double Ts = kTs / double(1 << d);
      const ModeResult def = closed_loop_mode(c.gain, c.mode, DriveConfig{}.observer_current, Ts);
      const ModeResult cont = closed_loop_mode(c.gain, c.mode, ObserverCurrent::continuous, Ts);
      const ModeResult held = closed_loop_mode(c.gain, c.mode, ObserverCurrent::held, Ts);
      ASSERT_TRUE(std::isfinite(def.adaptation_re) && std::isfinite(cont.adaptation_re)) << c.name;
      EXPECT_NEAR(def.adaptation_re, cont.adaptation_re, 2e-3) << c.name << " at Ts/" << (1 << d);
      EXPECT_NEAR(def.max_real, cont.max_real, 2e-3) << c.name << " at Ts/" << (1 << d);
      EXPECT_LT(def.adaptation_re, -0.1) << c.name << ": the continuous observer's mode is well damped";
      held_gap[d] = held.adaptation_re - cont.adaptation_re;
    }
    // The held current's artefact: first order in Ts.
    EXPECT_GT(std::fabs(held_gap[0]), 0.15) << c.name;
    EXPECT_NEAR(held_gap[0] / held_gap[1], 2.0, 0.4) << c.name;
    EXPECT_NEAR(held_gap[1] / held_gap[2], 2.0, 0.4) << c.name;
    EXPECT_GT(held_gap[0] * (c.mode == ControlMode::dynamometer ? 1.0 : -1.0), 0)
        << c.name << ": the held current undamps the mode in dynamometer mode and overdamps it in speed mode";
  }
}

// The continuous reference is itself converged in the step: its mode moves
// by less than 2e-3 from Ts to Ts/4.
TEST(ObserverStep, ContinuousReferenceIsConvergedInTheStep) {
  for (const Case& c : kCases) {
    const double a = closed_loop_mode(c.gain, c.mode, ObserverCurrent::continuous, kTs).adaptation_re;
    const double b = closed_loop_mode(c.gain, c.mode, ObserverCurrent::continuous, kTs / 4).adaptation_re;
    EXPECT_NEAR(a, b, 2e-3) << c.name;
  }
}

// Holding the current error e[k] (what a DSP does when it forms the error
// once per sample) removes the artefact only in part and destabilizes the
// zero gain in speed mode: it is an option, not the default.
TEST(ObserverStep, HeldCurrentErrorIsNotConsistent) {
  const ModeResult eh = closed_loop_mode(GainDesign::zero, ControlMode::speed, ObserverCurrent::error_held, kTs);
  const ModeResult cont = closed_loop_mode(GainDesign::zero, ControlMode::speed, ObserverCurrent::continuous, kTs);
  EXPECT_GT(eh.max_real, 0.05);
  EXPECT_LT(cont.max_real, 0);
}

// In simulation, the zero gain and Kubota's design converge in motoring with
// the default step (final error below 1e-3); with i[k] held both are lost
// at every one of these cells (their mode at +0.097 and +0.0044 per p.u.
// time at (0.3, 0.5)).
TEST(ObserverStep, ZeroGainAndKubotaHoldMotoringInSimulation) {
  using testing::ClosedLoopCase;
  const std::vector<ClosedLoopCase> cases = {{0.3, 0.5}, {0.9, 0.5}, {0.5, 0.3}};
  for (GainDesign g : {GainDesign::zero, GainDesign::kubota}) {
    DriveConfig cfg;
    // The AFO's keys at their defaults but the gain design.
    const ObserverKeyValues d = default_keys<FullOrderAfo>();
    std::vector<double> keys(d.begin(), d.begin() + fo_key::count);
    keys[fo_key::gain] = double(g);
    const auto def = testing::closed_loop<FullOrderAfo>(cases, keys, 600.0, cfg);
    for (std::size_t k = 0; k < cases.size(); ++k) {
      EXPECT_EQ(def[k].outcome, Outcome::converged) << "gain " << int(g) << " at " << cases[k].omega;
      EXPECT_LT(def[k].final_error, 1e-3) << "gain " << int(g) << " at " << cases[k].omega;
    }
    cfg.observer_current = ObserverCurrent::held;
    const auto held = testing::closed_loop<FullOrderAfo>(cases, keys, 600.0, cfg);
    for (std::size_t k = 0; k < cases.size(); ++k)
      EXPECT_EQ(held[k].outcome, Outcome::diverged) << "gain " << int(g) << " at " << cases[k].omega << ", held";
  }
}

}  // namespace
}  // namespace imr
