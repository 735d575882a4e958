// The linearization's scans of a study: sweeps of one parameter at an
// operating point, model errors as ratios and their tolerance box, and the
// headline scan (the smallest |omega_s| held stably for every error of the
// box). Each point is one kernels/linear.h linearize().
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/linear.h"

namespace imr::engine {

// One parameter of a sweep (kernels/linear_names.h) set on a drive.
// A gain is the observer's key of that name (filter_bw: filter_bandwidth);
// the study refuses a gain the observer does not have.
inline void set_observer_key(InstanceSpec& s, const char* name, double v) {
  with_observer(s.observer, [&]<class O>() {
    const int k = key_index(O::keys, name);
    if (k < 0) throw std::invalid_argument(std::string("observer '") + O::name + "' has no key '" + name + "'");
    s.observer_keys[std::size_t(k)] = v;
  });
}
inline void apply_sweep_param(InstanceSpec& s, OperatingPoint& op, SweepParam p, double v) {
  const MachineParams<double> nom = s.plant_machine;
  MachineParams<double>& m = s.model_machine;
  switch (p) {
    case SweepParam::speed: op.speed = v; break;
    case SweepParam::torque: op.torque = v; break;
    case SweepParam::k_c:
    case SweepParam::c_alpha:
    case SweepParam::c_psi:
    case SweepParam::gamma:
    case SweepParam::gamma1:
    case SweepParam::filter_bw: set_observer_key(s, sweep_observer_key(p), v); break;
    case SweepParam::Rs_ratio: m.Rs = v * nom.Rs; break;
    case SweepParam::Rr_ratio: m.Rr = v * nom.Rr; break;
    case SweepParam::Lm_ratio: set_inductances(m, v * nom.Lm, leakage_s(m), leakage_r(m)); break;
    case SweepParam::Lsigma_ratio: set_inductances(m, m.Lm, v * leakage_s(nom), v * leakage_r(nom)); break;
  }
}

struct SweepPoint {
  double value;
  LinearResult r;
};

// Spectra (and every criterion) along one parameter; the other settings from
// the spec, the config and the operating point.
inline std::vector<SweepPoint> sweep(const InstanceSpec& spec, const DriveConfig& cfg, const OperatingPoint& op,
                                     SweepParam p, const std::vector<double>& values, const LinearOptions& opt = {}) {
  std::vector<SweepPoint> out;
  out.reserve(values.size());
  for (double v : values) {
    InstanceSpec s = spec;
    OperatingPoint o = op;
    apply_sweep_param(s, o, p, v);
    out.push_back({v, linearize(s, cfg, o, opt)});
  }
  return out;
}

// A model error as ratios (model / plant), on the physically independent set.
struct ModelError {
  double Rs = 1, Rr = 1, Lm = 1, Lsigma = 1;
};
inline void apply_model_error(InstanceSpec& s, const ModelError& e) {
  OperatingPoint op;
  // The drive's torque limit stays what it was, in the new model's x12*.
  const double torque_limit = torque_of_x12_limit(s.p.control.speed.limit, s.model_machine);
  s.model_machine = s.plant_machine;
  apply_sweep_param(s, op, SweepParam::Rs_ratio, e.Rs);
  apply_sweep_param(s, op, SweepParam::Rr_ratio, e.Rr);
  apply_sweep_param(s, op, SweepParam::Lm_ratio, e.Lm);
  apply_sweep_param(s, op, SweepParam::Lsigma_ratio, e.Lsigma);
  s.p.control.speed.limit = x12_limit_of_torque(torque_limit, s.model_machine);
}
// The corners of a box of ratios (each parameter at 1 - d, 1 + d; d = 0 is
// left out), plus the nominal point: 2^k + 1 model errors (the nominal
// point alone when every d is 0).
inline std::vector<ModelError> tolerance_box(double dRs, double dRr, double dLm, double dLsigma) {
  std::vector<ModelError> out{ModelError{}};
  const double d[4] = {dRs, dRr, dLm, dLsigma};
  if (d[0] == 0 && d[1] == 0 && d[2] == 0 && d[3] == 0) return out;
  for (int mask = 0; mask < 16; ++mask) {
    bool skip = false;
    double f[4];
    for (int k = 0; k < 4; ++k) {
      const bool hi = (mask >> k) & 1;
      if (d[k] == 0 && hi) skip = true;
      f[k] = 1 + (hi ? d[k] : -d[k]);
    }
    if (!skip) out.push_back({f[0], f[1], f[2], f[3]});
  }
  return out;
}

// The headline number: the smallest |omega_s| at which the torque (rated
// regenerating: -0.74 p.u.) is held stably for every model error of the
// set. Scans `speeds` from deepest in regeneration (speed * torque most
// negative) towards and past zero speed; the boundary is the last speed before the first cell where
// some error is not stable (unstable, marginal, no equilibrium or on a
// discontinuity). Returns the |omega_s| there (plant nominal, so omega_s
// depends on the speed only).
struct Headline {
  bool found = false;        // false: unstable already at the highest speed scanned
  double speed = 0;          // the lowest stable speed of the scan
  double omega_s = 0;        // its synchronous frequency
  double first_failure = 0;  // the speed just below, where some error fails
  LinearClass failure = LinearClass::stable;  // the class there (stable: the scan never failed)
  int cells = 0;
};
// The scan itself, for the headline and for imrobust tolerance's curve:
// `judge(w, cells, on_stable)` linearizes the drives of speed w (counting
// them in `cells`, handing each stable one to `on_stable`) and returns the
// first that is not stable, or the last one. Each stable drive sets
// omega_s, also those before the failing one at the failing speed (as the
// headline always did: its omega_s can be a step below `speed`'s).
template <class Judge>
Headline scan_min_omega_s(double torque_pu, std::vector<double> speeds, Judge&& judge) {
  // Deepest into regeneration first (speed * torque most negative).
  const double side = torque_pu < 0 ? 1.0 : -1.0;
  std::sort(speeds.begin(), speeds.end(), [&](double a, double b) { return side * a > side * b; });
  Headline h;
  for (double w : speeds) {
    const auto on_stable = [&](const LinearResult& r) {
      if (!h.found || std::fabs(w) <= std::fabs(h.speed)) h.omega_s = r.omega_s;
    };
    const LinearResult r = judge(w, h.cells, on_stable);
    if (r.cls != LinearClass::stable) {
      h.first_failure = w;
      h.failure = r.cls;
      break;
    }
    h.found = true;
    h.speed = w;
  }
  return h;
}
inline Headline headline_min_omega_s(const InstanceSpec& spec, const DriveConfig& cfg, double torque_pu,
                                     std::vector<double> speeds, const std::vector<ModelError>& errors,
                                     const LinearOptions& opt = {}) {
  return scan_min_omega_s(torque_pu, std::move(speeds), [&](double w, int& cells, const auto& on_stable) {
    LinearResult r;
    r.cls = LinearClass::stable;  // no error at all: nothing fails
    for (const ModelError& e : errors) {
      InstanceSpec s = spec;
      apply_model_error(s, e);
      r = linearize(s, cfg, {w, torque_pu}, opt);
      ++cells;
      if (r.cls != LinearClass::stable) break;
      on_stable(r);
    }
    return r;
  });
}

}  // namespace imr::engine
