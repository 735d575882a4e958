// Test harness for a SpeedObserver on its own: the plant held on an operating
// point by the rotating steady-state voltage (the speed imposed), the
// observer fed what the drive step gives it (i[k], the voltage held over the
// sample and the previous one) and advanced as the generic step does (its own
// `advance`, else RK4 on `rhs`). W lanes at once, one operating point each.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "kernels/instance.h"
#include "kernels/observer_concept.h"

namespace imr::testing {

struct OpenLoopCase {
  double omega = 0, torque = 0;
  double rs_error = 0;     // relative error of the model's Rs
  double speed_error = 0;  // of the initial estimate, p.u.
  double flux_error = 0;   // relative, of the initial estimate
};

inline Vec2<double> rotated(const Vec2<double>& v, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * v.a - s * v.b, s * v.a + c * v.b};
}

template <class O, class L>
struct OpenLoop {
  static constexpr int W = width_v<L>;
  using PS = typename O::template Params<double>;
  DriveConfig cfg;
  typename O::Options opt{};
  double h = cfg.Ts;
  Coeffs<L> pc{}, mc{};
  typename O::template Params<L> p{};
  typename O::template State<L> x{};
  PlantState<L> plant{}, sampled{};  // the plant now, and at the last sample instant
  std::array<SteadyState<double>, W> ss{};
  std::array<double, W> sinc{};
  Estimate<L> est{};
  Vec2<L> i_offset{};  // added to the measured current (a sensor offset)

  OpenLoop(const std::vector<OpenLoopCase>& cases, const std::vector<double>& keys) {
    for (int k = 0; k < W; ++k) {
      const OpenLoopCase& c = cases[std::size_t(k) % cases.size()];
      const MachineParams<double> pm = table1_pu();
      MachineParams<double> mm = pm;
      mm.Rs *= 1 + c.rs_error;
      const Coeffs<double> pcd = coefficients(pm), mcd = coefficients(mm);
      ss[k] = steady_state(pm, c.omega, c.torque, 1.0);
      const double phi = ss[k].omega_s * h;
      sinc[k] = phi == 0 ? 1.0 : std::sin(0.5 * phi) / (0.5 * phi);
      const PS pd = O::params(mm, keys.data(), h);
      const Estimate<double> guess{ss[k].i, (1 + c.flux_error) * ss[k].psi, c.omega + c.speed_error, 0, 0};
      set_lane(pc, k, pcd);
      set_lane(mc, k, mcd);
      set_lane(p, k, pd);
      set_lane(x, k, O::start(mcd, pd, guess));
      set_lane(plant, k, PlantState<double>{ss[k].i, ss[k].psi, c.omega});
    }
  }
  // The voltage held over sample k: the mean of the continuous steady-state voltage.
  Vec2<L> voltage(long k) const {
    Vec2<L> u{};
    for (int l = 0; l < W; ++l) {
      const Vec2<double> v = rotated(sinc[l] * ss[l].u, ss[l].omega_s * (double(k) + 0.5) * h);
      lane_set(u.a, l, scalar_t<L>(v.a));
      lane_set(u.b, l, scalar_t<L>(v.b));
    }
    return u;
  }
  void step(long k) {
    const L zero = splat<L>(0.0), hl = splat<L>(h);
    ObserverInputs<L> in{plant.i + i_offset, {zero, zero}, voltage(k - 1), zero, hl, {zero, zero}};
    sampled = plant;
    est = O::template sample<L>(cfg, opt, mc, p, x, in);
    in.u = voltage(k);
    if constexpr (SelfAdvancing<O, L>)
      x = O::template advance<L>(cfg, opt, mc, p, x, in, est);
    else
      x = rk4_step<L>(x, hl, [&](const L&, const typename O::template State<L>& y) {
        return O::template rhs<L>(cfg, opt, mc, p, y, in, est);
      });
    const L hs = splat<L>(h / 4);
    for (int s = 0; s < 4; ++s)
      plant = rk4_step<L>(plant, hs, [&](const L&, const PlantState<L>& y) { return plant_rhs(pc, y, in.u, zero, zero); });
  }
  void run(long first, long steps) {
    for (long k = first; k < first + steps; ++k) step(k);
  }
  // Estimation errors of lane l at the last sample.
  double speed_error(int l) const { return get_lane(est, l).omega - ss[l].omega; }
  double flux_error(int l) const {
    return std::sqrt(norm2(get_lane(est, l).psi - get_lane(sampled, l).psi));
  }
};

}  // namespace imr::testing
