// The plant's discretization over one sample (DriveConfig::plant,
// plant_step()): the default is the cheapest one whose error against a
// converged reference (RK4 with 256 sub-steps) stays inside the budget,
// 1e-6 p.u., through the transients the studies run: an initial estimation
// error, a speed ramp and a torque step over the plane in dynamometer mode;
// the sensored start-up, reversal and Table III's resistance cases with a
// load step in speed mode. bench/count_ops prints the dynamometer budget over
// every candidate with its counted flops.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kernels/instance.h"
#include "kernels/observers.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

constexpr double kBudget = 1e-6;      // p.u.: 1/20000 of the smallest outcome threshold (0.02 p.u. bias)
constexpr double kSecond = 314.1592653589793;  // p.u. time of one second
using L = Simd<double, 8>;

DriveConfig with_plant(DriveConfig cfg, PlantMethod m, int substeps, int hold_terms) {
  cfg.plant = m;
  cfg.plant_substeps = substeps;
  cfg.hold_terms = hold_terms;
  return cfg;
}

// The largest deviation of the plant's current, flux and speed and of the
// estimated speed from the reference's, over every sample and lane; every
// lane must stay live in both runs (a diverged lane would compare nothing).
double plant_error(const std::vector<InstanceSpec>& specs, const DriveConfig& cfg, const DriveConfig& ref_cfg,
                   long steps) {
  double worst = 0;
  for (std::size_t first = 0; first < specs.size(); first += width_v<L>) {
    const std::vector<InstanceSpec> part(specs.begin() + long(first),
                                         specs.begin() + long(std::min(specs.size(), first + width_v<L>)));
    Block<L> a = make_block<L>(part), r = a;
    for (long k = 0; k < steps; ++k) {
      testing::run_paper(part[0], a, cfg, k, 1);
      testing::run_paper(part[0], r, ref_cfg, k, 1);
      const L d[] = {a.x.plant.i.a - r.x.plant.i.a,     a.x.plant.i.b - r.x.plant.i.b,
                     a.x.plant.psi.a - r.x.plant.psi.a, a.x.plant.psi.b - r.x.plant.psi.b,
                     a.x.plant.omega - r.x.plant.omega, a.x.obs.omega - r.x.obs.omega};
      for (const L& x : d)
        for (int l = 0; l < width_v<L>; ++l) worst = std::max(worst, std::fabs(double(x[l])));
      if (!all_of(a.active) || !all_of(r.active)) {
        ADD_FAILURE() << "a lane diverged at sample " << k << ": the population must stay live";
        return INFINITY;
      }
    }
  }
  return worst;
}

// Dynamometer mode over the plane (motoring and regenerating, 0.8 p.u. down
// to 0.05 p.u. either way), the robust AFO, a 5 % resistance mismatch,
// the estimate off by 0.02 p.u. and 2 % at the start, then a 0.1 p.u. speed
// ramp and a 0.2 p.u. torque step.
std::vector<InstanceSpec> dynamometer_population(double Ts) {
  std::vector<InstanceSpec> out;
  int n = 0;
  for (double omega : {-0.8, -0.4, -0.1, 0.05, 0.2, 0.4, 0.6, 0.8})
    for (double torque : {-0.6, 0.3, 0.8}) {
      InstanceSpec s = paper_instance();
      testing::key(s, "k_c") = 6.0;
      testing::set_kf(s, KfMode::sign_hat);
      s.plant_machine.Rs *= 1.0 + 0.05 * double(n % 3 - 1);
      s.plant_machine.Rr *= 1.0 + 0.05 * double((n + 1) % 3 - 1);
      start_at_operating_point(s, omega, torque, 0.02, 0.02);
      s.speed = {{0, omega}, {3, omega}, {8, omega + std::copysign(0.1, omega)}};
      s.torque = {{0, torque}, {5, torque}, {5, torque + 0.2}};
      prepare(s, Ts);
      out.push_back(s);
      ++n;
    }
  return out;
}

// Speed mode, sensored: start-up from standstill to rated speed under rated
// load, and the reversal 1 -> -1 p.u.: the speed moves at the torque limit.
std::vector<InstanceSpec> speed_mode_population(double Ts) {
  std::vector<InstanceSpec> out;
  for (double load : {0.0, 0.5}) {
    InstanceSpec up = paper_instance();
    up.p.sensored = 1;
    start_at_standstill(up);
    up.speed = {{0, 0}, {0.05 * kSecond, 0}, {0.05 * kSecond, 1.0}};
    up.torque = {{0, load}};
    prepare(up, Ts);
    out.push_back(up);
    InstanceSpec rev = paper_instance();
    rev.p.sensored = 1;
    start_at_operating_point(rev, 1.0, load, 0, 0);
    rev.speed = {{0, 1.0}, {0.05 * kSecond, 1.0}, {0.05 * kSecond, -1.0}};
    rev.torque = {{0, load}};
    prepare(rev, Ts);
    out.push_back(rev);
  }
  // Table III's resistance cases: the machine's Rs or Rr at 2.85x nominal
  // at 0.1 p.u., the load stepped from 0.5 to rated.
  for (int which = 0; which < 2; ++which) {
    InstanceSpec r = paper_instance();
    r.p.sensored = 1;
    (which == 0 ? r.plant_machine.Rs : r.plant_machine.Rr) *= 2.85;
    r.model_machine = r.plant_machine;  // the observer is not what is compared: it must stay live
    r.p.control = paper_control(r.model_machine);
    start_at_operating_point(r, 0.1, 0.5, 0, 0);
    r.torque = {{0, 0.5}, {0.05 * kSecond, 0.5}, {0.05 * kSecond, 1.0}};
    prepare(r, Ts);
    out.push_back(r);
  }
  return out;
}

DriveConfig speed_mode(DriveConfig cfg) {
  cfg.mode = ControlMode::speed;
  return cfg;
}

const DriveConfig kReference = with_plant(DriveConfig{}, PlantMethod::rk4, 256, 12);
const long kSpeedModeSteps = long(0.6 * kSecond / DriveConfig{}.Ts);

TEST(PlantStep, DefaultIsTheExactHoldInDynamometerModeAndRk4InSpeedMode) {
  ASSERT_EQ(DriveConfig{}.plant, PlantMethod::by_mode);
  EXPECT_EQ(plant_step(DriveConfig{}), PlantMethod::exact_hold);
  EXPECT_EQ(DriveConfig{}.hold_terms, 5);
  EXPECT_EQ(plant_step(speed_mode(DriveConfig{})), PlantMethod::rk4);
  EXPECT_EQ(DriveConfig{}.plant_substeps, 2);
}

TEST(PlantStep, DefaultIsInsideTheErrorBudgetInDynamometerMode) {
  const double e = plant_error(dynamometer_population(DriveConfig{}.Ts), DriveConfig{}, kReference, 2000);
  EXPECT_LT(e, kBudget);
  EXPECT_GT(e, 0.0) << "the two discretizations differ: the comparison must see it";
}

TEST(PlantStep, DefaultIsInsideTheErrorBudgetThroughStartUpReversalAndLoadSteps) {
  EXPECT_LT(plant_error(speed_mode_population(DriveConfig{}.Ts), speed_mode(DriveConfig{}), speed_mode(kReference),
                        kSpeedModeSteps),
            kBudget);
}

// What costs less than each mode's default is outside the budget: in
// dynamometer mode 4 series terms, or RK4 with one sub-step (774 counted
// flops against the hold's 780); in speed mode RK4 with one sub-step, and
// the exact hold (its speed held over a sample where it moves: first order).
TEST(PlantStep, NothingCheaperIsInsideTheBudget) {
  const std::vector<InstanceSpec> pop = dynamometer_population(DriveConfig{}.Ts);
  EXPECT_GT(plant_error(pop, with_plant(DriveConfig{}, PlantMethod::exact_hold, 2, 4), kReference, 2000), kBudget);
  EXPECT_GT(plant_error(pop, with_plant(DriveConfig{}, PlantMethod::rk4, 1, 5), kReference, 2000), kBudget);
  const std::vector<InstanceSpec> sp = speed_mode_population(DriveConfig{}.Ts);
  const DriveConfig ref = speed_mode(kReference);
  EXPECT_GT(plant_error(sp, speed_mode(with_plant(DriveConfig{}, PlantMethod::rk4, 1, 5)), ref, kSpeedModeSteps),
            kBudget);
  EXPECT_GT(plant_error(sp, speed_mode(with_plant(DriveConfig{}, PlantMethod::exact_hold, 2, 5)), ref,
                        kSpeedModeSteps),
            1e3 * kBudget);
}

// Halving the sample period: each mode's default converges to the
// continuous plant, faster than 4x per halving (the exact hold's series
// truncation goes as h^5 over a horizon, RK4 as h^4).
TEST(PlantStep, DefaultConvergesAsTheSampleHalves) {
  for (const bool speed : {false, true}) {
    double e[2];
    for (int d = 0; d < 2; ++d) {
      DriveConfig cfg = speed ? speed_mode(DriveConfig{}) : DriveConfig{};
      cfg.Ts /= double(1 << d);
      DriveConfig ref = speed ? speed_mode(kReference) : kReference;
      ref.Ts = cfg.Ts;
      e[d] = speed ? plant_error(speed_mode_population(cfg.Ts), cfg, ref, kSpeedModeSteps << d)
                   : plant_error(dynamometer_population(cfg.Ts), cfg, ref, 2000L << d);
    }
    EXPECT_LT(e[1], e[0] / 4) << (speed ? "speed mode: " : "dynamometer mode: ") << e[0] << " at Ts, " << e[1]
                              << " at Ts/2";
  }
}

}  // namespace
}  // namespace imr
