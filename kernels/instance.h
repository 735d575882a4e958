// One instance described in double precision (host side, outside the step),
// and its transfer into and out of a lane of a Block.
#pragma once

#include <cmath>
#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "kernels/drive.h"

namespace imr {

// A drive's observer carries no parameters in the instance: they are made
// from its key values for the lane's model machine (load_lane).
template <class L>
struct NoObserverParams {};

struct InstanceSpec {
  MachineParams<double> plant_machine = table1_pu();
  MachineParams<double> model_machine = table1_pu();
  DriveParams<double, NoObserverParams> p{};  // coefficients filled from the machines by prepare()
  // The initial state: plant, controller, and the observer's initial
  // estimate (current, flux, speed) from which its own start makes its state.
  DriveState<double> x0{};
  std::vector<ProfilePoint> speed{{0, 0}};
  std::vector<ProfilePoint> torque{{0, 0}};
  std::uint64_t noise_key = 0;
  // The observer: its index in kernels/observers.h's list and its key values
  // (in the order of its `keys`), from which load_lane makes its options and
  // its parameters for the model machine.
  int observer = 0;
  ObserverKeyValues observer_keys = default_key_values(kFullOrderKeys);
  double Ts = 0;  // set by prepare()
  // A change of the plant during the run (Table III steps Rs and Rr in
  // operation): from sample `plant_step_at` on (-1: never) the plant is
  // `plant_after`. The runner applies it between two calls of the step
  // (step_plant_lane); the step itself never tests the time.
  long plant_step_at = -1;
  MachineParams<double> plant_after = table1_pu();
};

// The value of key `name` of the spec's observer keys `keys` (a choice by its index).
template <class Keys>
double& observer_key(InstanceSpec& s, const Keys& keys, std::string_view name) {
  const int k = key_index(keys, name);
  if (k < 0) throw std::invalid_argument("no observer key '" + std::string(name) + "'");
  return s.observer_keys[std::size_t(k)];
}

inline ControllerParams<double> paper_control(const MachineParams<double>& model) {
  ControllerParams<double> c{};
  c.speed = {6.0, 0.01, x12_limit_of_torque(kPaperTorqueLimit, model)};
  c.x12 = {5.0, 0.028, 4.0};
  c.flux = {6.0, 0.01, 2.0};
  c.x22 = {5.0, 0.028, 4.0};
  c.x21_ref = 1.0;
  c.u_max = 1.2;
  c.delay = 0;
  return c;
}

inline InverterParams<double> ideal_inverter() { return {0, 0, 0, 0, 0.02, 0}; }
inline SensorParams<double> ideal_sensors() { return {0, 0, 0, 0, 0, 0}; }

inline InstanceSpec paper_instance() {
  InstanceSpec s;
  s.p.control = paper_control(s.model_machine);
  s.p.inverter = ideal_inverter();
  s.p.sensors = ideal_sensors();
  s.p.sensored = 0;
  return s;
}

// Coefficients from the machines.
inline void prepare(InstanceSpec& s, double Ts) {
  s.p.plant = coefficients(s.plant_machine);
  s.p.model = coefficients(s.model_machine);
  s.Ts = Ts;
}

// Magnetised standstill: psi = (1, 0), i = (1/Lm, 0), observer equal to the
// plant, omega_hat = 0, controller integrators at the flux equilibrium.
inline void start_at_standstill(InstanceSpec& s) {
  const double lm = s.plant_machine.Lm;
  s.x0 = {};
  s.x0.plant = {{1.0 / lm, 0}, {1, 0}, 0};
  s.x0.obs.i = s.x0.plant.i;
  s.x0.obs.psi = s.x0.plant.psi;
  s.x0.ctrl.i_flux = 1.0 / s.model_machine.Lm;  // x22* holding x21 = 1
  s.x0.ctrl.i_x22 = 1.0 / s.model_machine.Lm;
}

// At an operating point's steady state, with the observer off by the given
// speed error (p.u.) and relative flux error, and the controller integrators
// at their equilibrium for the drive's model.
inline void start_at_operating_point(InstanceSpec& s, double omega, double torque_pu, double speed_error,
                                     double flux_error) {
  const SteadyState<double> ss = steady_state(s.plant_machine, omega, torque_pu, s.p.control.x21_ref);
  s.x0 = {};
  s.x0.plant = {ss.i, ss.psi, omega};
  s.x0.obs.i = ss.i;
  s.x0.obs.psi = (1.0 + flux_error) * ss.psi;
  s.x0.obs.omega = omega + speed_error;
  const double x12 = cross(ss.psi, ss.i), x22 = dot(ss.psi, ss.i);
  s.x0.ctrl.i_speed = x12;
  s.x0.ctrl.i_x12 = x12;
  s.x0.ctrl.i_flux = x22;
  s.x0.ctrl.i_x22 = x22;
  s.x0.ctrl.u_prev = ss.u;
  s.speed = {{0, omega}};
  s.torque = {{0, torque_pu}};
}

// Leaf-wise transfer between a struct of doubles and the same struct of
// lanes (kernels/members.h).
template <class L, template <class> class S>
void set_lane(S<L>& dst, int lane, const S<double>& src) {
  for_each_leaf([&](L& to, const double& from) { lane_set(to, lane, scalar_t<L>(from)); }, dst, src);
}
template <class L, template <class> class S>
S<double> get_lane(const S<L>& src, int lane) {
  S<double> out{};
  for_each_leaf(
      [&](double& to, const L& from) {
        if constexpr (requires { lane_get(from, lane).v; })
          to = lane_get(from, lane).v;
        else
          to = double(lane_get(from, lane));
      },
      out, src);
  return out;
}

// One lane of a block of observer O: its options (the same in every lane of
// a block), its parameters for the lane's model machine and its state from
// the initial estimate.
template <class O, class L>
void load_lane(BlockFor<L, O>& b, int lane, const InstanceSpec& s) {
  set_lane(b.p.plant, lane, s.p.plant);
  set_lane(b.p.model, lane, s.p.model);
  set_lane(b.p.control, lane, s.p.control);
  set_lane(b.p.inverter, lane, s.p.inverter);
  set_lane(b.p.sensors, lane, s.p.sensors);
  lane_set(b.p.sensored, lane, scalar_t<L>(s.p.sensored));
  set_profile_lane(b.p.speed, lane, s.speed);
  set_profile_lane(b.p.torque, lane, s.torque);
  set_lane(b.x.plant, lane, s.x0.plant);
  set_lane(b.x.ctrl, lane, s.x0.ctrl);
  b.opt = O::options(s.observer_keys.data());
  const typename O::template Params<double> g = O::params(s.model_machine, s.observer_keys.data(), s.Ts);
  set_lane(b.p.gains, lane, g);
  const Estimate<double> guess{s.x0.obs.i, s.x0.obs.psi, s.x0.obs.omega, 0, 0};
  set_lane(b.x.obs, lane, O::start(s.p.model, g, guess));
  lane_set(b.noise_key, lane, s.noise_key);
  if constexpr (width_v<L> == 1) {
    b.active = true;
  } else {
    b.active[lane] = true;
  }
  MetricAccum<double> m0;
  reset(m0);
  set_lane(b.m, lane, m0);
}
// The stepped plant of the spec into lane `lane` (its coefficients only:
// the state goes on from where it is).
template <class L, template <class> class OS, template <class> class OP, class OO>
void step_plant_lane(Block<L, OS, OP, OO>& b, int lane, const InstanceSpec& s) {
  set_lane(b.p.plant, lane, coefficients(s.plant_after));
}

// The whole block from one spec per lane (missing lanes repeat the last).
template <class L, class O = FullOrderAfo>
BlockFor<L, O> make_block(const std::vector<InstanceSpec>& specs) {
  BlockFor<L, O> b{};
  for (int k = 0; k < width_v<L>; ++k)
    load_lane<O>(b, k, specs[std::size_t(k) < specs.size() ? k : specs.size() - 1]);
  return b;
}

// Metrics window for a horizon of `steps` samples: the final `fraction`.
inline void set_window(DriveConfig& cfg, long steps, double fraction) {
  cfg.window_start = steps - long(double(steps) * fraction);
  cfg.window_mid = (cfg.window_start + steps) / 2;
}

template <class B>
LaneMetrics lane_metrics(const B& b, int lane, const DriveConfig& cfg, long steps,
                         const OutcomeThresholds& th) {
  const double half_span = 0.5 * double(steps - cfg.window_start) * cfg.Ts;
  return finish_lane(b.m, lane, half_span, double(steps) * cfg.Ts, th);
}

}  // namespace imr
