// The scalar peer's plain structs filled from the kernel's InstanceSpec, so
// both run exactly the same instances.
#pragma once

#include "bench/common.h"
#include "bench/scalar_peer.h"

namespace imr::bench {

inline peer::Coeffs to_peer(const Coeffs<double>& c) { return {c.a1, c.a2, c.a3, c.a4, c.a5, c.a6, c.lm_lr, c.inv_J}; }
inline peer::Pi to_peer(const PiGains<double>& g) { return {g.kp, g.ki, g.limit}; }

inline peer::Plant to_peer(const PlantSetting& ps) {
  if (ps.method == PlantMethod::rk4) return {peer::Plant::rk4, ps.substeps};
  return {peer::Plant::exact_hold, ps.hold_terms};
}

inline peer::Params to_peer(const InstanceSpec& s, Variant v) {
  const auto& p = s.p;
  const ObserverGains<double> g = FullOrderAfo::params(s.model_machine, s.observer_keys.data(), s.Ts);
  peer::Params q{};
  q.plant = to_peer(p.plant);
  q.model = to_peer(p.model);
  q.gamma = g.gamma, q.gamma1 = g.gamma1, q.c_alpha = g.c_alpha, q.c_psi = g.c_psi;
  q.c_psi1 = g.c_psi1, q.k_c = g.k_c, q.k_f = g.k_f_const;
  q.speed = to_peer(p.control.speed), q.x12 = to_peer(p.control.x12);
  q.flux = to_peer(p.control.flux), q.x22 = to_peer(p.control.x22);
  q.x21_ref = p.control.x21_ref, q.u_max = p.control.u_max, q.delay = p.control.delay > 0.5;
  q.dead_voltage = p.inverter.dead_voltage, q.compensation = p.inverter.compensation;
  q.threshold = p.inverter.threshold, q.r_on = p.inverter.r_on, q.i_linear = p.inverter.i_linear;
  q.dc_gain_error = p.inverter.dc_gain_error;
  q.offset_a = p.sensors.offset_a, q.offset_b = p.sensors.offset_b, q.gain_a = p.sensors.gain_a;
  q.gain_b = p.sensors.gain_b, q.quantum = p.sensors.quantum;
  for (const ProfilePoint& k : s.speed) q.speed_ref.knots.push_back({k.t, k.v});
  for (const ProfilePoint& k : s.torque) q.torque_ref.knots.push_back({k.t, k.v});
  q.nafo = v == Variant::nafo;
  q.nafo_sign = -1;
  return q;
}

inline peer::State to_peer_state(const InstanceSpec& s) {
  const DriveState<double>& x = s.x0;
  peer::State q;
  q.i = {x.plant.i.a, x.plant.i.b}, q.psi = {x.plant.psi.a, x.plant.psi.b}, q.omega = x.plant.omega;
  q.ih = {x.obs.i.a, x.obs.i.b}, q.psih = {x.obs.psi.a, x.obs.psi.b}, q.omega_hat = x.obs.omega;
  q.i_speed = x.ctrl.i_speed, q.i_x12 = x.ctrl.i_x12, q.i_flux = x.ctrl.i_flux, q.i_x22 = x.ctrl.i_x22;
  q.u_prev = {x.ctrl.u_prev.a, x.ctrl.u_prev.b};
  return q;
}

}  // namespace imr::bench
