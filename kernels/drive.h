// The sensorless drive as one batch kernel: plant + sensors + observer +
// multiscalar controller + inverter, W instances per Block, stepped for the
// whole horizon inside the block (lanes outside, time inside).
#pragma once

#include <cstdint>
#include <type_traits>

#include "kernels/controller.h"
#include "kernels/dual.h"
#include "kernels/metrics.h"
#include "kernels/nonideal.h"
#include "kernels/full_order.h"
#include "kernels/members.h"
#include "kernels/profile.h"

namespace imr {

// Everything a lane can differ in. Plant and model coefficients are
// precomputed from their parameters once per block.
// The observer's per-lane state and parameters are the observer's own types
// (kernels/observer_concept.h); the defaults are the paper's full-order ones.
template <class L, template <class> class OP = ObserverGains>
struct DriveParams {
  Coeffs<L> plant;       // the machine
  Coeffs<L> model;       // the drive's model of it (observer and controller)
  OP<L> gains;           // the observer's parameters
  ControllerParams<L> control;
  InverterParams<L> inverter;
  SensorParams<L> sensors;
  Profile<L> speed;      // speed reference (speed mode) or imposed speed (dynamometer)
  Profile<L> torque;     // load torque (speed mode) or torque reference (dynamometer)
  L sensored;            // 1: the controller is fed the plant's true state
};

// The observer last, so the plant's and the controller's elements sit at
// the same places whatever the observer (the linearization indexes them).
// The plant and the observer as one state, for the continuous reference.
template <class L, class OS>
struct PlantAndObserver {
  PlantState<L> plant;
  OS obs;
  friend PlantAndObserver operator+(const PlantAndObserver& x, const PlantAndObserver& y) {
    return {x.plant + y.plant, x.obs + y.obs};
  }
  friend PlantAndObserver operator*(const L& s, const PlantAndObserver& x) { return {s * x.plant, s * x.obs}; }
};

template <class L, template <class> class OS = ObserverState>
struct DriveState {
  PlantState<L> plant;
  ControllerState<L> ctrl;
  OS<L> obs;
};

template <class L, template <class> class OS = ObserverState, template <class> class OP = ObserverGains,
          class OO = FullOrderOptions>
struct Block {
  DriveParams<L, OP> p;
  DriveState<L, OS> x;
  MetricAccum<L> m;
  u64_t<L> noise_key;  // (seed, sample, cell) stream
  mask_t<L> active;    // false once a lane diverged: it is frozen from then on
  // The observer's choices (uniform over the block); last, so the lanes'
  // data keep their places in memory whatever the observer's options.
  OO opt;
};

template <class L, class O>
using BlockFor = Block<L, O::template State, O::template Params, typename O::Options>;

// Lane-wise select and finiteness over a per-lane aggregate (every member a lane).
template <class L, template <class> class S>
[[gnu::always_inline]] inline S<L> select_all(const mask_t<L>& m, const S<L>& x, const S<L>& y) {
  S<L> out;
  for_each_leaf([&](L& o, const L& a, const L& b) { o = select(m, a, b); }, out, x, y);
  return out;
}
template <class L, template <class> class S>
[[gnu::always_inline]] inline L sum_all(const S<L>& x) {
  return std::apply([](const auto&... a) { return (... + a); }, leaves(x));
}

// What a trace sink sees after each sample: the signals of the paper's
// figures, for every lane of the block.
template <class L>
struct Signals {
  L t, omega, omega_hat, omega_ref, te, te_hat, s_omega, s_filt, psi_sq, psi_hat_sq;
  Vec2<L> i_err, u;
};

struct NoTrace {
  template <class L>
  [[gnu::always_inline]] void operator()(long, const Signals<L>&) const {}
  static constexpr bool enabled = false;
};

// One control period for all lanes of a block: sample k covers
// [k*Ts, (k+1)*Ts). Branches below are on block-uniform choices only; the
// observer is a template parameter because it changes the state the step
// carries, the rest (mode, noise, methods) are predictable run-time
// branches, which keeps the number of instantiations (and compile time) low.
// `cfg` and `opt` may be folded (kernels/folded.h): their choices are then
// constants.
template <class L, class O, class Sink = NoTrace, class C = DriveConfig, class OC = typename O::Options>
  requires SpeedObserver<O>
[[gnu::always_inline]] inline void drive_step(BlockFor<L, O>& blk, const C& cfg, const OC& opt, long k, Sink& sink) {
  using OState = typename O::template State<L>;
  const bool speed_mode = cfg.mode == ControlMode::speed;
  const auto& p = blk.p;
  auto& x = blk.x;
  const L zero = splat<L>(0.0), one = splat<L>(1.0);
  const L h = splat<L>(cfg.Ts);
  const L t = splat<L>(double(k) * cfg.Ts);
  const auto before = x;

  // References and load at the sample instant.
  const L speed_prof = profile_value(p.speed, t);
  const L torque_prof = profile_value(p.torque, t);
  if (!speed_mode) x.plant.omega = speed_prof;

  // Measurement i[k].
  const Vec2<L> i_meas = cfg.noise ? measure_current<L, true>(p.sensors, x.plant.i, blk.noise_key, std::uint64_t(k))
                                   : measure_current<L, false>(p.sensors, x.plant.i, blk.noise_key, std::uint64_t(k));

  // The observer's estimate at the sample instant (its held inputs updated).
  const Coeffs<L>& pc = p.plant;
  const Coeffs<L>& mc = p.model;
  ObserverInputs<L> in{i_meas, {zero, zero}, x.ctrl.u_prev, speed_prof, h, {zero, zero}};
  const Estimate<L> est = O::template sample<L>(cfg, opt, mc, p.gains, x.obs, in);
  const L omega_hat = est.omega;  // the speed this sample's observer and controller use

  // Metrics at the sample instant (before the step), inside the window.
  const L te = torque(pc, x.plant.psi, x.plant.i);
  const L te_hat = torque(mc, est.psi, est.i);
  const L speed_err = omega_hat - x.plant.omega;
  const Vec2<L> i_err = est.i - x.plant.i, psi_err = est.psi - x.plant.psi;
  const L err_sq = norm2(i_err) + norm2(psi_err) + speed_err * speed_err;

  // Control u[k] from the observer (sensorless) or the plant (sensored).
  const auto sensored = p.sensored > splat<L>(0.5);
  const Vec2<L> i_fb_sensorless = cfg.controller_uses_estimated_current ? est.i : i_meas;
  const L fb_omega = select(sensored, x.plant.omega, omega_hat);
  const Vec2<L> fb_psi = select(sensored, x.plant.psi, est.psi);
  const Vec2<L> fb_i = select(sensored, i_meas, i_fb_sensorless);
  mask_t<L> at_limit;
  const Vec2<L> u_cmd =
      speed_mode ? multiscalar_control<L, ControlMode::speed>(mc, p.control, x.ctrl, fb_omega, fb_psi, fb_i, speed_prof, at_limit)
                 : multiscalar_control<L, ControlMode::dynamometer>(mc, p.control, x.ctrl, fb_omega, fb_psi, fb_i, torque_prof,
                                                                    at_limit);
  const Vec2<L> u_applied = select(p.control.delay > splat<L>(0.5), x.ctrl.u_prev, u_cmd);
  x.ctrl.u_prev = u_cmd;
  const Vec2<L> u_plant = inverter_output(p.inverter, u_applied, x.plant.i);

  // Plant: sub-steps with the voltage held over the sample; then the
  // observer over the same sample (it does not act on the plant before the
  // next sample, so the order is the DSP's: sample i[k+1], then update).
  in.u = u_applied;
  const L mech = speed_mode ? one : zero;
  PlantState<L> pn = x.plant;
  OState on;
  if (cfg.observer_current == ObserverCurrent::continuous) {
    // The reference: plant and observer in one RK4 over the plant's
    // sub-steps, the observer fed the sensed plant current at every stage
    // (the sensor's static errors; the sample's noise draw held).
    using Joint = PlantAndObserver<L, OState>;
    const Vec2<L> noise_held =
        cfg.noise ? i_meas - measure_current<L, false>(p.sensors, x.plant.i, blk.noise_key, std::uint64_t(k))
                  : Vec2<L>{zero, zero};
    const L hs = h / splat<L>(double(cfg.plant_substeps));
    Joint jn{pn, x.obs};
    for (int sub = 0; sub < cfg.plant_substeps; ++sub)
      jn = rk4_step<L>(jn, hs, [&](const L&, const Joint& y) {
        ObserverInputs<L> is = in;
        is.i_meas = measure_current<L, false>(p.sensors, y.plant.i, blk.noise_key, std::uint64_t(k));
        if (cfg.noise) is.i_meas = is.i_meas + noise_held;
        return Joint{plant_rhs(pc, y.plant, u_plant, torque_prof, mech), O::template rhs<L>(cfg, opt, mc, p.gains, y.obs, is, est)};
      });
    pn = jn.plant;
    on = jn.obs;
  } else {
    if (plant_step(cfg) == PlantMethod::rk4) {
      const L hs = h / splat<L>(double(cfg.plant_substeps));
      for (int sub = 0; sub < cfg.plant_substeps; ++sub)
        pn = rk4_step<L>(pn, hs, [&](const L&, const PlantState<L>& y) { return plant_rhs(pc, y, u_plant, torque_prof, mech); });
    } else {
      // Exact for the electrical part with omega frozen; omega by the
      // trapezoidal rule on the torque at both ends of the sample.
      const Complex2x2<L> pm = plant_matrix(pc, x.plant.omega);
      linear_hold_step(pm, pc.a4 * u_plant, Vec2<L>{zero, zero}, pn.i, pn.psi, h, cfg.hold_terms);
      const L te1 = torque(pc, pn.psi, pn.i);
      pn.omega = x.plant.omega + mech * h * (splat<L>(0.5) * (te + te1) - torque_prof) * pc.inv_J;
    }

    // Observer: one step with u held and the current as cfg.observer_current says.
    if (cfg.observer_current == ObserverCurrent::interpolated) {
      const Vec2<L> i_next = cfg.noise ? measure_current<L, true>(p.sensors, pn.i, blk.noise_key, std::uint64_t(k + 1))
                                       : measure_current<L, false>(p.sensors, pn.i, blk.noise_key, std::uint64_t(k + 1));
      in.i_slope = (one / h) * (i_next - i_meas);
    }
    if constexpr (SelfAdvancing<O, L>) {
      on = O::template advance<L>(cfg, opt, mc, p.gains, x.obs, in, est);
    } else if (cfg.observer_current == ObserverCurrent::interpolated) {
      on = rk4_step<L>(x.obs, h, [&](const L& tau, const OState& y) {
        return O::template rhs<L>(cfg, opt, mc, p.gains, y, in.at(tau), est);
      });
    } else {
      on = rk4_step<L>(x.obs, h, [&](const L&, const OState& y) { return O::template rhs<L>(cfg, opt, mc, p.gains, y, in, est); });
    }
  }

  // Divergence: a non-finite state or an error beyond the threshold freezes
  // the lane at its last good state; its neighbours are untouched.
  const auto finite = is_finite(pn.i.a + pn.i.b + pn.psi.a + pn.psi.b + pn.omega + sum_all(on));
  const L dthr = splat<L>(cfg.diverge_error);
  const auto bad = (!finite) | (!(err_sq <= dthr * dthr));
  const auto keep = blk.active & !bad;
  x.plant = PlantState<L>{select(keep, pn.i, before.plant.i), select(keep, pn.psi, before.plant.psi),
                          select(keep, pn.omega, before.plant.omega)};
  if constexpr (requires { O::template select<L>(keep, on, before.obs); })
    x.obs = O::template select<L>(keep, on, before.obs);
  else
    x.obs = select_all(keep, on, before.obs);
  x.ctrl = ControllerState<L>{select(keep, x.ctrl.i_speed, before.ctrl.i_speed),
                              select(keep, x.ctrl.i_x12, before.ctrl.i_x12),
                              select(keep, x.ctrl.i_flux, before.ctrl.i_flux),
                              select(keep, x.ctrl.i_x22, before.ctrl.i_x22),
                              select(keep, x.ctrl.u_prev, before.ctrl.u_prev)};
  MetricAccum<L>& m = blk.m;
  m.diverged_at = select(blk.active & bad, t, m.diverged_at);
  const auto live = keep;
  blk.active = keep;

  if (k >= cfg.window_start) {
    const bool second = k >= cfg.window_mid;
    const L w = select(live, one, zero);
    if (second) {
      m.n2 = m.n2 + w;
      m.err_sq2 = m.err_sq2 + w * err_sq;
    } else {
      m.n1 = m.n1 + w;
      m.err_sq1 = m.err_sq1 + w * err_sq;
    }
    m.speed_err_sum = m.speed_err_sum + w * speed_err;
    m.speed_err_min = select(live, lane_min(m.speed_err_min, speed_err), m.speed_err_min);
    m.speed_err_max = select(live, lane_max(m.speed_err_max, speed_err), m.speed_err_max);
    m.torque_err_sum = m.torque_err_sum + w * lane_abs(te_hat - te);
    m.flux_cross_sum = m.flux_cross_sum + w * cross(est.psi, before.plant.psi);
    m.flux_dot_sum = m.flux_dot_sum + w * dot(est.psi, before.plant.psi);
    m.psi_sq_sum = m.psi_sq_sum + w * norm2(before.plant.psi);
    m.psi_hat_sq_sum = m.psi_hat_sq_sum + w * norm2(est.psi);
    m.te_sum = m.te_sum + w * te;
    m.te_sq_sum = m.te_sq_sum + w * te * te;
    m.limit_steps = m.limit_steps + select(live & at_limit, one, zero);
  }

  if constexpr (Sink::enabled) {
    sink(k, Signals<L>{t, before.plant.omega, omega_hat, speed_prof, te, te_hat, est.s_omega, est.s_filt,
                       norm2(before.plant.psi), norm2(est.psi), est.i - i_meas, u_applied});
  }
}

// The step with the block's own options (`opt` above lets a caller fold
// them into the code as constants).
template <class L, class O, class Sink = NoTrace>
  requires SpeedObserver<O>
[[gnu::always_inline]] inline void drive_step(BlockFor<L, O>& blk, const DriveConfig& cfg, long k, Sink& sink) {
  drive_step<L, O, Sink>(blk, cfg, blk.opt, k, sink);
}

// The time loop of one block: all `steps` samples, then the metrics are
// final. A block whose lanes have all diverged stops early.
template <class L, class O, class Sink, class C = DriveConfig, class OC = typename O::Options>
  requires SpeedObserver<O>
[[gnu::flatten]] inline long run_block_t(BlockFor<L, O>& blk, const C& cfg, const OC& opt, long first, long steps,
                                         Sink& sink) {
  for (long k = first; k < first + steps; ++k) {
    drive_step<L, O, Sink, C, OC>(blk, cfg, opt, k, sink);
    if ((k & 31) == 31 && none_of(blk.active)) return k + 1;
  }
  return first + steps;
}
template <class L, class O, class Sink>
  requires SpeedObserver<O>
inline long run_block_t(BlockFor<L, O>& blk, const DriveConfig& cfg, long first, long steps, Sink& sink) {
  return run_block_t<L, O, Sink>(blk, cfg, blk.opt, first, steps, sink);
}
// A block of observer O (its type fixes the instantiation).
template <class O, class L, class Sink = NoTrace>
  requires SpeedObserver<O>
inline long run_block_of(BlockFor<L, O>& blk, const DriveConfig& cfg, long first, long steps, Sink&& sink = Sink{}) {
  using S = std::remove_reference_t<Sink>;
  return run_block_t<L, O, S>(blk, cfg, first, steps, sink);
}

}  // namespace imr
