// What every bench tool shares: the three working observer configurations,
// the plant discretizations, and the population of instances the kernel and
// both peers run (so their results can be compared lane by lane).
#pragma once

#include <string>
#include <vector>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr::bench {

enum class Variant { afo, robust_afo, nafo };
inline constexpr Variant kVariants[] = {Variant::afo, Variant::robust_afo, Variant::nafo};

inline const char* variant_name(Variant v) {
  switch (v) {
    case Variant::afo: return "afo";
    case Variant::robust_afo: return "robust_afo";
    case Variant::nafo: return "nafo";
  }
  return "?";
}

// How the plant is advanced over one sample.
struct PlantSetting {
  // The default in dynamometer mode (the benchmarks' mode): exact_hold.
  PlantMethod method = plant_step(DriveConfig{});
  int substeps = DriveConfig{}.plant_substeps;  // rk4
  int hold_terms = DriveConfig{}.hold_terms;  // exact_hold
  std::string name() const {
    return method == PlantMethod::rk4 ? "rk4x" + std::to_string(substeps) : "hold" + std::to_string(hold_terms);
  }
};

// RK4 with 4 sub-steps, the plant's default before the exact hold: the
// benchmarks and the peer checks keep it beside the default (before/after).
inline const PlantSetting kRk4x4{PlantMethod::rk4, 4};

// The plants the bench tools run: the default, and rk4x4 unless it is the default.
inline std::vector<PlantSetting> bench_plants() {
  std::vector<PlantSetting> out{PlantSetting{}};
  if (PlantSetting{}.name() != kRk4x4.name()) out.push_back(kRk4x4);
  return out;
}

inline ObserverKind variant_kind(Variant v) { return v == Variant::nafo ? ObserverKind::nafo : ObserverKind::afo; }

// Dynamometer mode, no noise, Ts = 150 us, the observer's current
// interpolated; the observer is the spec's (population_instance).
inline DriveConfig variant_config(Variant, const PlantSetting& ps = {}) {
  DriveConfig cfg;
  cfg.plant = ps.method;
  cfg.plant_substeps = ps.substeps;
  cfg.hold_terms = ps.hold_terms;
  return cfg;
}

// A spec that runs registered observer O, its keys at their defaults (the
// paper's observers keep the spec's, which are theirs).
template <class O>
InstanceSpec with_observer_of(InstanceSpec s) {
  s.observer = observer_index(O::name);
  if (O::keys.data() != kFullOrderKeys.data()) s.observer_keys = default_keys<O>();
  return s;
}

// Instance number n of the population: operating points spread over
// motoring speeds and loads, a few percent of resistance mismatch between
// the plant and the drive's model, a torque step and a speed ramp early on.
inline InstanceSpec population_instance(Variant v, long n, double Ts) {
  InstanceSpec s = paper_instance();
  s.observer = observer_index(v == Variant::nafo ? FullOrderNafo::name : FullOrderAfo::name);
  if (v != Variant::afo) s.observer_keys[fo_key::k_c] = 6.0;
  const int a = int(n % 16), b = int((n * 7 + 3) % 16);
  const double omega = 0.2 + 0.5 * a / 15.0, torque = 0.2 + 0.5 * b / 15.0;
  s.plant_machine.Rs *= 1.0 + 0.05 * double(n % 5 - 2);
  s.plant_machine.Rr *= 1.0 + 0.05 * double(n % 3 - 1);
  start_at_operating_point(s, omega, torque, 0.02, 0.02);
  s.speed = {{0, omega}, {3, omega}, {8, omega + 0.1}};
  s.torque = {{0, torque}, {5, torque}, {5, torque + 0.2}};
  prepare(s, Ts);
  return s;
}

template <class L>
Block<L> population_block(Variant v, long first, double Ts) {
  std::vector<InstanceSpec> specs;
  for (int k = 0; k < width_v<L>; ++k) specs.push_back(population_instance(v, first + k, Ts));
  return make_block<L>(specs);
}

// A block of the paper's observers (AFO and NAFO share its type) run as the variant's.
template <class L, class Sink = NoTrace>
long run_variant(Variant v, Block<L>& b, const DriveConfig& cfg, long first, long steps, Sink&& sink = Sink{}) {
  if (v == Variant::nafo) return run_block_of<FullOrderNafo>(b, cfg, first, steps, sink);
  return run_block_of<FullOrderAfo>(b, cfg, first, steps, sink);
}

}  // namespace imr::bench
