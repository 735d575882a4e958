// The extension point: an observer written only against the concept
// (kernels/observer_concept.h), with its own keys, parameters, start and
// right-hand side, integrated by the kernel's RK4, runs through the same
// load_lane / drive_step / freeze path as the built-in ones. Written here as
// the classical AFO (6)-(9), (19)-(21) again, it must reproduce the built-in
// AFO bit for bit, on the scalar and the SIMD lanes.
#include <gtest/gtest.h>

#include <vector>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr {
namespace {

struct ClassicalAfoAgain {
  template <class L>
  struct State {
    Vec2<L> i, psi;
    L omega;
    friend State operator+(const State& x, const State& y) { return {x.i + y.i, x.psi + y.psi, x.omega + y.omega}; }
    friend State operator*(const L& s, const State& x) { return {s * x.i, s * x.psi, s * x.omega}; }
  };
  template <class L>
  struct Params {
    L gamma, c_alpha, c_psi;
  };
  static constexpr const char* name = "classical_afo_again";
  using Options = NoOptions;
  static Options options(const double*) { return {}; }
  static constexpr std::array<ObserverKey, 3> keys{{
      {"gamma", 0.8, 0, 100, "adaptation gain of (21)"},
      {"c_alpha", 1.0, 0, 100, "current-error gain of (19)"},
      {"c_psi", 0.2, -100, 100, "flux-error gain of (20), times omega-hat"},
  }};
  static Params<double> params(const MachineParams<double>&, const double* v, double) { return {v[0], v[1], v[2]}; }
  static State<double> start(const Coeffs<double>&, const Params<double>&, const Estimate<double>& g) {
    return {g.i, g.psi, g.omega};
  }
  template <class L>
  static ObserverGains<L> paper(const Params<L>& p) {
    ObserverGains<L> g{};
    g.gamma = p.gamma, g.c_alpha = p.c_alpha, g.c_psi = p.c_psi;
    return g;
  }
  template <class L>
  static Estimate<L> sample(const DriveConfig&, const Options&, const Coeffs<L>&, const Params<L>&, State<L>& x,
                            const ObserverInputs<L>& in) {
    return {x.i, x.psi, x.omega, s_omega(x.i - in.i_meas, x.psi), splat<L>(0.0)};
  }
  template <class L>
  static State<L> rhs(const DriveConfig&, const Options&, const Coeffs<L>& mc, const Params<L>& p, const State<L>& y,
                      const ObserverInputs<L>& in, const Estimate<L>& e) {
    const ObserverGains<L> g = paper(p);
    State<L> d;
    observer_electrical_rhs(mc, g, y.i, y.psi, y.omega, in.u, in.i_meas, d.i, d.psi);
    // (21) as the built-in writes it: gamma1 = 0, k_c = 0 (k_f = 1).
    const L kc_term = g.k_c * splat<L>(1.0) * e.s_omega;
    d.omega = afo_speed_law(mc, g, cross_error(y.i - in.i_meas, y.psi), y.omega, kc_term);
    return d;
  }
  static int layout(const DriveConfig&, const Options&, StateElem* out) {
    using S = State<double>;
    out[0] = {IMR_ELEM(S, i.a), ElemKind::pair};
    out[1] = {IMR_ELEM(S, psi.a), ElemKind::pair, true};
    out[2] = {IMR_ELEM(S, omega), ElemKind::scalar};
    return 3;
  }
};
static_assert(SpeedObserver<ClassicalAfoAgain>);
static_assert(SpeedObserver<FullOrderAfo> && SpeedObserver<FullOrderNafo>);

// The population for the built-in AFO (`again` false: its keys) or for
// ClassicalAfoAgain (its three keys with the same values).
std::vector<InstanceSpec> population(double Ts, bool again) {
  std::vector<InstanceSpec> v;
  for (int k = 0; k < 16; ++k) {
    InstanceSpec s = paper_instance();
    const double w = -0.6 + 0.08 * k, T = k % 2 ? 0.5 : -0.7;
    s.model_machine.Rs *= 1.0 + 0.05 * (k % 5 - 2);
    s.p.sensors.noise = 0.002 * (k % 2);
    const double c_alpha = 1.0 + 0.1 * (k % 3);
    start_at_operating_point(s, w, T, k == 5 ? 1.5 : 0.02, 0.02);  // lane 5 is frozen at once
    if (again)
      s.observer_keys = {s.observer_keys[fo_key::gamma], c_alpha, s.observer_keys[fo_key::c_psi]};
    else
      s.observer_keys[fo_key::c_alpha] = c_alpha;
    s.noise_key = stream_key(3, std::uint64_t(k), 1);
    prepare(s, Ts);
    v.push_back(s);
  }
  return v;
}

template <class L>
void expect_same_as_builtin(long steps) {
  DriveConfig cfg;
  cfg.noise = true;
  set_window(cfg, steps, 0.5);
  const std::vector<InstanceSpec> specs = population(cfg.Ts, false), again = population(cfg.Ts, true);
  constexpr int W = width_v<L>;
  int diverged = 0;
  for (std::size_t first = 0; first < specs.size(); first += W) {
    const std::vector<InstanceSpec> part(specs.begin() + long(first), specs.begin() + long(first + W));
    const std::vector<InstanceSpec> part_again(again.begin() + long(first), again.begin() + long(first + W));
    Block<L> a = make_block<L>(part);
    BlockFor<L, ClassicalAfoAgain> b = make_block<L, ClassicalAfoAgain>(part_again);
    EXPECT_EQ(run_block_of<FullOrderAfo>(a, cfg, 0, steps), run_block_of<ClassicalAfoAgain>(b, cfg, 0, steps));
    for (int k = 0; k < W; ++k) {
      const auto pa = get_lane(a.x.plant, k), pb = get_lane(b.x.plant, k);
      const auto oa = get_lane(a.x.obs, k), ob = get_lane(b.x.obs, k);
      const auto ca = get_lane(a.x.ctrl, k), cb = get_lane(b.x.ctrl, k);
      const auto ma = get_lane(a.m, k), mb = get_lane(b.m, k);
      EXPECT_EQ(pa.omega, pb.omega) << "instance " << first + k;
      EXPECT_EQ(pa.i.a, pb.i.a);
      EXPECT_EQ(oa.i.b, ob.i.b);
      EXPECT_EQ(oa.psi.a, ob.psi.a);
      EXPECT_EQ(oa.omega, ob.omega);
      EXPECT_EQ(ca.i_x12, cb.i_x12);
      EXPECT_EQ(ca.u_prev.a, cb.u_prev.a);
      EXPECT_EQ(ma.err_sq2, mb.err_sq2);
      EXPECT_EQ(ma.speed_err_sum, mb.speed_err_sum);
      EXPECT_EQ(ma.diverged_at, mb.diverged_at);
      EXPECT_EQ(lane_get(a.active, k), lane_get(b.active, k));
      diverged += !lane_get(a.active, k);
    }
  }
  EXPECT_GE(diverged, 1);  // the freeze path is exercised
  EXPECT_LE(diverged, 4);
}

TEST(GenericObserver, ReproducesTheBuiltInAfoOnTheScalarLane) { expect_same_as_builtin<double>(1500); }
TEST(GenericObserver, ReproducesTheBuiltInAfoOnSimdLanes) { expect_same_as_builtin<Simd<double, 8>>(1500); }

TEST(GenericObserver, KeysReachTheParameters) {
  InstanceSpec s = paper_instance();
  start_at_operating_point(s, 0.3, 0.2, 0, 0);
  s.observer_keys = {0.5, 2.0, -0.3};
  prepare(s, 0.05);
  const auto b = make_block<double, ClassicalAfoAgain>({s});
  EXPECT_EQ(b.p.gains.gamma, 0.5);
  EXPECT_EQ(b.p.gains.c_alpha, 2.0);
  EXPECT_EQ(b.p.gains.c_psi, -0.3);
  EXPECT_EQ(b.x.obs.omega, 0.3);
}

TEST(ObserverRegistry, NamesAreUniqueAndFindable) {
  std::vector<std::string> names;
  for_each_observer([&]<class O>() { names.push_back(O::name); });
  ASSERT_GE(names.size(), 2u);
  for (std::size_t k = 0; k < names.size(); ++k) {
    EXPECT_EQ(observer_index(names[k]), int(k)) << names[k];
    for (std::size_t m = 0; m < k; ++m) EXPECT_NE(names[k], names[m]);
  }
  EXPECT_EQ(observer_index("no_such_observer"), -1);
  std::string seen;
  with_observer(observer_index("nafo"), [&]<class O>() { seen = O::name; });
  EXPECT_EQ(seen, "nafo");
}

}  // namespace
}  // namespace imr
