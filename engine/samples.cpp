#include "engine/samples.h"

#include "engine/draws.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "kernels/rng.h"

namespace imr::engine {

std::vector<Cell> make_cells(const Study& st) {
  std::vector<Cell> cells;
  for (double t : st.grid_torque)
    for (double w : st.grid_speed) {
      double omega = w;
      // Stator-frequency axis: omega = omega_s - Rr*T/|psi|^2 on the nominal
      // machine at the flux reference (the steady state's slip).
      if (st.speed_axis == SpeedAxis::stator_frequency) omega = rotor_speed_of(w, t, st.machine.Rr, st.control.x21_ref);
      cells.push_back({w, omega, t});
    }
  return cells;
}

namespace {

// Stream of sample `s` for quantity `q`: independent of the cell, the
// observer and the number of cells.
std::uint64_t draw_key(const Study& st, std::size_t sample) { return stream_key(st.seed, sample, 0x5a); }

// Uniform in [0, 1): plain counter-based draws, or Latin-hypercube strata
// (a keyed permutation per quantity, so each stratum is hit once).
std::vector<std::vector<double>> unit_draws(const Study& st) {
  const std::size_t n = std::size_t(st.samples);
  std::vector<std::vector<double>> u(n, std::vector<double>(kQuantityCount));
  for (std::size_t s = 0; s < n; ++s)
    for (int q = 0; q < kQuantityCount; ++q) u[s][q] = uniform01(draw_key(st, s), std::uint64_t(q));
  if (st.sampling == Sampling::lhs) {
    for (int q = 0; q < kQuantityCount; ++q) {
      std::vector<std::size_t> perm(n);
      std::iota(perm.begin(), perm.end(), 0);
      const std::uint64_t key = stream_key(st.seed, 0x1a75, std::uint64_t(q), n);
      for (std::size_t i = n; i > 1; --i) {  // Fisher-Yates, keyed
        const std::size_t j = std::size_t(uniform01(key, i) * double(i));
        std::swap(perm[i - 1], perm[std::min(j, i - 1)]);
      }
      for (std::size_t s = 0; s < n; ++s) u[s][q] = (double(perm[s]) + u[s][q]) / double(n);
    }
  }
  return u;
}

// Inverse normal CDF (Acklam's rational approximation, then one Newton step
// on erfc): host side, so libm is fine here.
double inverse_normal(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  p = std::clamp(p, 1e-300, 1 - 1e-16);
  double x;
  if (p < 0.02425) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p > 1 - 0.02425) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  }
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2 * 3.14159265358979323846) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

}  // namespace

double nominal_value(const Study& st, Quantity q) {
  const QuantityInfo& i = quantity_info(q);
  if (i.inverter) return st.inverter.*i.inverter;
  if (i.sensor) return st.sensors.*i.sensor;
  return i.kind == QuantityInfo::Kind::temperature ? 0 : 1;
}

DrawRange draw_range(const Study& st, Quantity q) {
  const Distribution& d = st.uncertainty[int(q)];
  const double centre = nominal_value(st, q);
  switch (d.kind) {
    case Distribution::Kind::none: break;
    case Distribution::Kind::fixed: return {d.value, d.value};
    case Distribution::Kind::uniform: return {centre - d.spread, centre + d.spread};
    case Distribution::Kind::normal: return {centre - d.spread * d.truncate, centre + d.spread * d.truncate};
    case Distribution::Kind::list: {
      const auto [lo, hi] = std::minmax_element(d.values.begin(), d.values.end());
      if (lo != d.values.end()) return {*lo, *hi};
      break;
    }
  }
  return {centre, centre};
}

double half_width(const Study& st, Quantity q) {
  const Distribution& d = st.uncertainty[int(q)];
  const double centre = nominal_value(st, q);
  switch (d.kind) {
    case Distribution::Kind::none: break;
    case Distribution::Kind::fixed: return std::fabs(d.value - centre);
    case Distribution::Kind::uniform: return d.spread;
    case Distribution::Kind::normal: return d.spread * d.truncate;
    case Distribution::Kind::list: {
      double w = 0;
      for (double v : d.values) w = std::max(w, std::fabs(v - centre));
      return w;
    }
  }
  return 0;
}

std::vector<SampleDraw> draw_samples(const Study& st) {
  const std::vector<std::vector<double>> u = unit_draws(st);
  std::vector<SampleDraw> out(u.size());
  for (std::size_t s = 0; s < u.size(); ++s) {
    for (int qi = 0; qi < kQuantityCount; ++qi) {
      const Quantity q = Quantity(qi);
      const Distribution& d = st.uncertainty[qi];
      const double centre = nominal_value(st, q);
      // Ratio quantities spread relative to 1; additive ones by absolute amounts.
      double v = centre;
      switch (d.kind) {
        case Distribution::Kind::none: break;
        case Distribution::Kind::fixed: v = d.value; break;
        case Distribution::Kind::uniform: v = centre + d.spread * (2 * u[s][qi] - 1); break;
        case Distribution::Kind::normal: {
          // Truncated normal by inversion of the CDF restricted to +-truncate.
          const double lo = 0.5 * std::erfc(d.truncate / std::sqrt(2.0));
          const double z = inverse_normal(lo + (1 - 2 * lo) * u[s][qi]);
          v = centre + d.spread * std::clamp(z, -d.truncate, d.truncate);
          break;
        }
        case Distribution::Kind::list: v = d.values[s % d.values.size()]; break;
      }
      out[s].q[qi] = v;
    }
  }
  return out;
}

namespace {

void apply_profiles(const Study& st, InstanceSpec& spec, const Cell& cell) {
  spec.speed.clear();
  spec.torque.clear();
  for (const ProfilePoint& p : st.speed_shape) spec.speed.push_back({p.t, p.v * cell.omega});
  for (const ProfilePoint& p : st.torque_shape) spec.torque.push_back({p.t, p.v * cell.torque});
}

void start(const Study& st, InstanceSpec& spec, const Cell& cell, double speed_error, double flux_error) {
  if (st.start == StartKind::operating_point)
    start_at_operating_point(spec, cell.omega, cell.torque, speed_error, flux_error);
  else
    start_at_standstill(spec);
  apply_profiles(st, spec, cell);
  prepare(spec, st.base_config.Ts);
}

}  // namespace

InstanceSpec base_instance(const Study& st) {
  InstanceSpec spec = paper_instance();
  spec.plant_machine = st.machine;
  spec.model_machine = st.machine;
  spec.p.control = st.control;
  spec.p.inverter = st.inverter;
  spec.p.sensors = st.sensors;
  return spec;
}

MachineParams<double> drawn_machine(const Study& st, const SampleDraw& draw) {
  const auto r = [&](Quantity q) { return draw.q[int(q)]; };
  // Drawn on physically independent quantities: Lm and the two leakages, so
  // w_sigma = Ls*Lr - Lm^2 stays positive; temperature moves Rs and Rr together.
  const double heat = 1 + st.copper_alpha * r(Quantity::temperature);
  MachineParams<double> m = st.machine;
  m.Rs *= r(Quantity::Rs) * heat;
  m.Rr *= r(Quantity::Rr) * heat;
  set_inductances(m, m.Lm * r(Quantity::Lm), leakage_s(st.machine) * r(Quantity::Lsigma_s),
                  leakage_r(st.machine) * r(Quantity::Lsigma_r));
  m.J *= r(Quantity::J);
  return m;
}

InstanceSpec make_instance(const Study& st, const Cell& cell, std::size_t cell_index, const SampleDraw& draw,
                           std::size_t sample, const ObserverChoice& obs) {
  InstanceSpec spec = base_instance(st);
  const auto r = [&](Quantity q) { return draw.q[int(q)]; };
  (st.perturb_model ? spec.model_machine : spec.plant_machine) = drawn_machine(st, draw);
  if (st.plant_step_at >= 0) {
    // The drawn plant from the step on; nominal (and started so) before it.
    spec.plant_after = spec.plant_machine;
    spec.plant_machine = st.machine;
    spec.plant_step_at = st.plant_step_at;
  }
  // The torque limit is a limit on x12* in the drive's own (model) terms.
  spec.p.control.speed.limit = st.control.speed.limit;
  for (int q = 0; q < kQuantityCount; ++q) {
    const QuantityInfo& i = quantity_info(Quantity(q));
    if (i.inverter) spec.p.inverter.*i.inverter = r(Quantity(q));
    if (i.sensor) spec.p.sensors.*i.sensor = r(Quantity(q));
  }
  spec.observer = obs.observer;
  spec.observer_keys = obs.keys;
  spec.p.sensored = 0;
  start(st, spec, cell, st.init_speed_error, st.init_flux_error);
  spec.noise_key = stream_key(st.seed, sample, cell_index);
  return spec;
}

int sensored_observer() { return observer_index(FullOrderAfo::name); }

InstanceSpec make_sensored_instance(const Study& st, const Cell& cell, std::size_t cell_index) {
  InstanceSpec spec = base_instance(st);
  // An open-loop observer (the paper's AFO without adaptation, exact start)
  // that only watches: the controller is fed the plant's true state.
  spec.observer = sensored_observer();
  spec.observer_keys = default_keys<FullOrderAfo>();
  spec.observer_keys[fo_key::gamma] = 0;
  spec.observer_keys[fo_key::k_c] = 0;
  spec.p.sensored = 1;
  start(st, spec, cell, 0.0, 0.0);
  spec.noise_key = stream_key(st.seed, ~std::uint64_t(0), cell_index);
  return spec;
}

DriveConfig block_config(const Study& st, const ObserverChoice& obs) {
  DriveConfig c = st.base_config;
  c.observer_current = obs.current_input;
  c.mode = st.mode;
  c.noise = st.sensors.noise > 0;
  set_window(c, st.steps, st.window);
  return c;
}

DriveConfig sensored_config(const Study& st) {
  DriveConfig c = st.base_config;
  c.controller_uses_estimated_current = false;  // fed the plant's current
  c.mode = st.mode;
  c.noise = st.sensors.noise > 0;
  // The watching observer may drift in speed mode; it must not freeze the lane.
  c.diverge_error = 1e30;
  set_window(c, st.steps, st.window);
  return c;
}

}  // namespace imr::engine
