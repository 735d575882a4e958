// A machine's per-unit system from its nameplate, in the paper's convention
// (Table I: U_b = U_n, I_b = sqrt(3) I_n, P_b = U_b I_b), and the rated
// operating point in it. The model's space vectors are power-invariant
// (|u| = sqrt(3) U_phase,rms), so at the nameplate's voltage and current
// |u| = |i| = 1 p.u. and the equivalent circuit's per-phase star values in
// ohm and henry divide by Z_b = U_b / I_b (inductances after omega_b).
#pragma once

#include <cmath>
#include <numbers>

namespace imr {

struct Nameplate {
  double voltage = 0;    // V, line-to-line rms
  double current = 0;    // A, line rms
  double frequency = 0;  // Hz
  double power = 0;      // W, rated shaft output
  double speed = 0;      // rpm, rated rotor speed
  int pole_pairs = 0;
};

struct PerUnitBase {
  double voltage = 0, current = 0, impedance = 0, power = 0;  // V, A, ohm, W
  double omega = 0;                                           // rad/s (electrical): the p.u. time is omega * t
  double torque = 0;                                          // N m: P_b / (omega_b / p)
  double speed_rpm = 0;                                       // rpm of 1 p.u. rotor speed: 60 f_b / p
};

inline PerUnitBase per_unit_base(const Nameplate& n) {
  PerUnitBase b{};
  b.voltage = n.voltage;
  b.current = std::numbers::sqrt3 * n.current;
  b.impedance = b.voltage / b.current;
  b.power = b.voltage * b.current;
  b.omega = 2 * std::numbers::pi * n.frequency;
  b.torque = b.power * n.pole_pairs / b.omega;
  b.speed_rpm = 60 * n.frequency / n.pole_pairs;
  return b;
}

// The pole pairs a rated speed below synchronous implies: the largest p with
// 60 f / p above the speed (0 when the speed is not below 60 f).
inline int pole_pairs_of(double frequency, double speed_rpm) {
  return speed_rpm > 0 && speed_rpm < 60 * frequency ? int(std::floor(60 * frequency / speed_rpm)) : 0;
}

// Rated speed and shaft torque in p.u. (Table I's machine: 1430 rpm is
// 0.953 p.u., 5.5 kW at it 0.757 p.u., the paper's "about 0.74").
struct RatedPoint {
  double speed, torque;
};
inline RatedPoint rated_point(const Nameplate& n, const PerUnitBase& b) {
  const double omega_m = n.speed * 2 * std::numbers::pi / 60;  // rad/s, mechanical
  return {n.speed / b.speed_rpm, n.power / omega_m / b.torque};
}

// The inertia in p.u. (J = omega_b T_M) of one in kg m^2.
inline double inertia_pu(double j_si, const PerUnitBase& b, int pole_pairs) {
  const double omega_mb = b.omega / pole_pairs;
  return b.omega * j_si * omega_mb * omega_mb / b.power;
}

}  // namespace imr
