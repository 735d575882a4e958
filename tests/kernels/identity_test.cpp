// One kernel source, many lane types: lane k of every SIMD block must equal,
// bit for bit, the scalar run of instance k; lanes never influence each other.
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <vector>

#include "kernels/instance.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

using testing::key;

// The observer of every lane: its kind and keys set on each spec (nothing: the AFO at the defaults).
using ObserverSetup = std::function<void(InstanceSpec&)>;

// A mixed population: operating points across the plane, gains, sensor and
// inverter errors, some lanes that diverge early and some that never do.
std::vector<InstanceSpec> mixed_population(double Ts, const ObserverSetup& observer = {}) {
  std::vector<InstanceSpec> v;
  for (int k = 0; k < 16; ++k) {
    InstanceSpec s = paper_instance();
    const double w = -0.9 + 0.12 * k, T = (k % 2 ? 0.6 : -0.7) * (k % 3 ? 1.0 : 0.4);
    key(s, "k_c") = (k % 4 == 1) ? 6.0 : 0.0;
    key(s, "c_alpha") = 1.0 + 0.1 * (k % 5);
    if (observer) observer(s);
    s.model_machine.Rs *= 1.0 + 0.05 * (k % 7 - 3);
    s.model_machine.Rr *= 1.0 + 0.04 * (k % 5 - 2);
    s.p.sensors.noise = 0.002 * (k % 3);
    s.p.sensors.offset_a = 0.001 * (k % 4);
    s.p.sensors.quantum = (k % 5 == 0) ? 0.0005 : 0.0;
    s.p.inverter.dead_voltage = 0.01 * (k % 2);
    s.p.inverter.compensation = 0.5;
    s.p.control.delay = double(k % 2);
    start_at_operating_point(s, w, T, k == 3 ? 0.8 : 0.02, k == 7 ? 0.5 : 0.02);
    s.torque = {{0, T}, {3.0, T}, {3.0, -T}};
    s.noise_key = stream_key(11, std::uint64_t(k), 5);
    prepare(s, Ts);
    v.push_back(s);
  }
  return v;
}

template <class L>
std::vector<std::vector<double>> run_lanes(const std::vector<InstanceSpec>& specs, const DriveConfig& cfg,
                                           long steps) {
  std::vector<std::vector<double>> out;
  constexpr int W = width_v<L>;
  for (std::size_t first = 0; first < specs.size(); first += W) {
    std::vector<InstanceSpec> part(specs.begin() + long(first),
                                   specs.begin() + long(std::min(specs.size(), first + W)));
    Block<L> b = make_block<L>(part);
    testing::run_paper(part.front(), b, cfg, 0, steps);
    for (int k = 0; k < W && first + std::size_t(k) < specs.size(); ++k) {
      const DriveState<double> x = get_lane(b.x, k);
      const MetricAccum<double> m = get_lane(b.m, k);
      std::vector<double> flat(sizeof(x) / 8 + sizeof(m) / 8 + 1);
      std::memcpy(flat.data(), &x, sizeof(x));
      std::memcpy(flat.data() + sizeof(x) / 8, &m, sizeof(m));
      flat.back() = lane_get(b.active, k) ? 1.0 : 0.0;
      out.push_back(flat);
    }
  }
  return out;
}

template <class Wide, class Scalar>
void expect_bit_identical(const DriveConfig& cfg, long steps, const ObserverSetup& observer = {}) {
  const auto specs = mixed_population(cfg.Ts, observer);
  const auto ref = run_lanes<Scalar>(specs, cfg, steps);
  const auto wide = run_lanes<Wide>(specs, cfg, steps);
  ASSERT_EQ(ref.size(), wide.size());
  int diverged = 0;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    EXPECT_EQ(std::memcmp(ref[k].data(), wide[k].data(), ref[k].size() * 8), 0) << "lane " << k;
    diverged += ref[k].back() == 0.0;
  }
  // The population must contain both kinds, or the test proves less than it says.
  EXPECT_GT(diverged, 0);
  EXPECT_LT(diverged, int(ref.size()));
}

DriveConfig config(bool noise) {
  DriveConfig cfg;
  cfg.noise = noise;
  set_window(cfg, 1500, 0.5);
  return cfg;
}

TEST(BitIdentity, DoubleX8AndX16EqualScalarAfo) {
  const DriveConfig cfg = config(true);
  expect_bit_identical<Simd<double, 8>, double>(cfg, 1500);
  expect_bit_identical<Simd<double, 16>, double>(cfg, 1500);
}

TEST(BitIdentity, DoubleX16EqualsScalarNafoSpeedModeExactHold) {
  DriveConfig cfg = config(true);
  cfg.mode = ControlMode::speed;
  cfg.plant = PlantMethod::exact_hold;
  cfg.observer_current = ObserverCurrent::held;  // what exact_hold solves with
  expect_bit_identical<Simd<double, 16>, double>(cfg, 1500, [](InstanceSpec& s) {
    testing::set_kind(s, ObserverKind::nafo);
    testing::set_method(s, ObserverMethod::exact_hold);
    testing::set_filter(s, FilterPlace::s_omega);
    testing::set_kf(s, KfMode::eq49);
  });
}

TEST(BitIdentity, FloatX16AndX32EqualScalarFloat) {
  const DriveConfig cfg = config(true);
  expect_bit_identical<Simd<float, 16>, float>(cfg, 1500);
  expect_bit_identical<Simd<float, 32>, float>(cfg, 1500);
}

// Every observer current input, with sensor noise (drawn twice a sample
// when interpolated, held over the sub-steps when continuous).
TEST(BitIdentity, DoubleX8EqualsScalarForEveryObserverCurrent) {
  for (ObserverCurrent c : {ObserverCurrent::held, ObserverCurrent::error_held, ObserverCurrent::interpolated,
                            ObserverCurrent::continuous}) {
    DriveConfig cfg = config(true);
    cfg.observer_current = c;
    expect_bit_identical<Simd<double, 8>, double>(cfg, 1500);
  }
}

// The literature's gain designs use selects, |w^| and a division: still the
// scalar run, lane for lane (the population spans both sides of omega_lambda).
TEST(BitIdentity, DoubleX16EqualsScalarLiteratureGains) {
  for (GainDesign d : {GainDesign::hinkkanen_luomi, GainDesign::sangwongwanich}) {
    const DriveConfig cfg = config(true);
    expect_bit_identical<Simd<double, 16>, double>(cfg, 1500, [d](InstanceSpec& s) { testing::set_gain(s, d); });
  }
}

// A diverging lane is frozen and reported; its neighbours equal their runs
// alone (the scalar runs above are runs alone; here the state is checked).
TEST(Divergence, LaneIsFrozenAndReported) {
  DriveConfig cfg = config(false);
  auto specs = mixed_population(cfg.Ts);
  specs[5].x0.obs.omega += 3.0;  // far outside any basin: diverges at once
  prepare(specs[5], cfg.Ts);
  Block<Simd<double, 16>> b = make_block<Simd<double, 16>>(specs);
  run_block_of<FullOrderAfo>(b, cfg, 0, 400);
  ASSERT_FALSE(lane_get(b.active, 5));
  const DriveState<double> frozen = get_lane(b.x, 5);
  run_block_of<FullOrderAfo>(b, cfg, 400, 100);
  const DriveState<double> later = get_lane(b.x, 5);
  EXPECT_EQ(std::memcmp(&frozen, &later, sizeof(frozen)), 0);
  const LaneMetrics m = lane_metrics(b, 5, cfg, 500, OutcomeThresholds{});
  EXPECT_EQ(m.outcome, Outcome::diverged);
  EXPECT_LT(m.decided_at, 400 * cfg.Ts);
  for (int k : {4, 6}) EXPECT_TRUE(lane_get(b.active, k)) << k;
}

// Mirroring (beta, omega, T) -> (-beta, -omega, -T) mirrors the trajectory
// exactly (no sign function sees an exact zero in these cases).
TEST(Symmetry, MirrorIsBitExact) {
  DriveConfig cfg = config(false);
  cfg.mode = ControlMode::speed;
  InstanceSpec s = paper_instance();
  testing::set_kf(s, KfMode::omega_hat);  // k_c = k_f*omega_hat (30) is odd in omega; a constant k_f is not
  key(s, "k_c") = 6.0;
  start_at_operating_point(s, 0.4, 0.3, 0.02, 0.02);
  s.x0.plant.psi = {0.8, 0.6};  // not on an axis, so beta is nonzero
  s.x0.plant.i = {0.3, 0.5};
  s.x0.obs.psi = {0.81, 0.59};
  s.x0.obs.i = {0.31, 0.49};
  s.speed = {{0, 0.4}, {5, 0.6}};
  s.torque = {{0, 0.3}, {2, 0.5}};
  prepare(s, cfg.Ts);
  InstanceSpec m = s;
  auto mirror = [](Vec2<double>& v) { v.b = -v.b; };
  mirror(m.x0.plant.psi), mirror(m.x0.plant.i), mirror(m.x0.obs.psi), mirror(m.x0.obs.i), mirror(m.x0.ctrl.u_prev);
  m.x0.plant.omega = -s.x0.plant.omega;
  m.x0.obs.omega = -s.x0.obs.omega;
  m.x0.ctrl.i_speed = -s.x0.ctrl.i_speed;
  m.x0.ctrl.i_x12 = -s.x0.ctrl.i_x12;
  for (auto& p : m.speed) p.v = -p.v;
  for (auto& p : m.torque) p.v = -p.v;
  Block<double> a = make_block<double>({s}), b = make_block<double>({m});
  for (long k = 0; k < 2000; k += 100) {
    run_block_of<FullOrderAfo>(a, cfg, k, 100);
    run_block_of<FullOrderAfo>(b, cfg, k, 100);
    ASSERT_EQ(a.x.plant.i.a, b.x.plant.i.a) << k;
    ASSERT_EQ(a.x.plant.i.b, -b.x.plant.i.b) << k;
    ASSERT_EQ(a.x.plant.psi.b, -b.x.plant.psi.b) << k;
    ASSERT_EQ(a.x.plant.omega, -b.x.plant.omega) << k;
    ASSERT_EQ(a.x.obs.omega, -b.x.obs.omega) << k;
    ASSERT_EQ(a.x.obs.psi.a, b.x.obs.psi.a) << k;
  }
  EXPECT_TRUE(a.active);
  EXPECT_GT(a.x.plant.omega, 0.5);  // it really ran the speed ramp
}

// Rotating the initial state by any angle rotates the trajectory (to
// rounding: a general rotation is not exact in floating point).
TEST(Symmetry, RotationInvariance) {
  DriveConfig cfg = config(false);
  InstanceSpec s = paper_instance();
  start_at_operating_point(s, 0.3, -0.4, 0.02, 0.02);
  prepare(s, cfg.Ts);
  const double c = std::cos(0.7), sn = std::sin(0.7);
  auto rot = [&](Vec2<double> v) { return Vec2<double>{c * v.a - sn * v.b, sn * v.a + c * v.b}; };
  InstanceSpec r = s;
  r.x0.plant.i = rot(s.x0.plant.i), r.x0.plant.psi = rot(s.x0.plant.psi);
  r.x0.obs.i = rot(s.x0.obs.i), r.x0.obs.psi = rot(s.x0.obs.psi), r.x0.ctrl.u_prev = rot(s.x0.ctrl.u_prev);
  Block<double> a = make_block<double>({s}), b = make_block<double>({r});
  run_block_of<FullOrderAfo>(a, cfg, 0, 3000);
  run_block_of<FullOrderAfo>(b, cfg, 0, 3000);
  const Vec2<double> ia = rot(a.x.plant.i), pa = rot(a.x.obs.psi);
  EXPECT_NEAR(ia.a, b.x.plant.i.a, 1e-10);
  EXPECT_NEAR(ia.b, b.x.plant.i.b, 1e-10);
  EXPECT_NEAR(pa.a, b.x.obs.psi.a, 1e-10);
  EXPECT_NEAR(pa.b, b.x.obs.psi.b, 1e-10);
  EXPECT_NEAR(a.x.obs.omega, b.x.obs.omega, 1e-10);
}

}  // namespace
}  // namespace imr
