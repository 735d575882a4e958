// Test helpers: the paper's full-order observers set on a spec by their
// study keys (kernels/full_order.h), as a study would set them.
#pragma once

#include <string_view>

#include "kernels/instance.h"
#include "kernels/observers.h"

namespace imr::testing {

// A key of the spec's full-order observer (a choice by its index).
inline double& key(InstanceSpec& s, std::string_view name) { return observer_key(s, kFullOrderKeys, name); }
inline void set_kf(InstanceSpec& s, KfMode m) { key(s, "k_f") = double(m); }
inline void set_filter(InstanceSpec& s, FilterPlace f) { key(s, "filter") = double(f); }
inline void set_method(InstanceSpec& s, ObserverMethod m) { key(s, "method") = double(m); }
inline void set_inputs(InstanceSpec& s, SpeedLawInputs i) { key(s, "inputs") = double(i); }
inline void set_gain(InstanceSpec& s, GainDesign d) { key(s, "gain") = double(d); }
// The AFO or the NAFO (both take the same keys).
inline void set_kind(InstanceSpec& s, ObserverKind k) {
  s.observer = observer_index(k == ObserverKind::afo ? FullOrderAfo::name : FullOrderNafo::name);
}
inline bool is_nafo(const InstanceSpec& s) { return s.observer == observer_index(FullOrderNafo::name); }

// What the kernel makes of the spec's keys.
inline ObserverGains<double> gains_of(const InstanceSpec& s) {
  return FullOrderAfo::params(s.model_machine, s.observer_keys.data(), s.Ts);
}
inline FullOrderOptions options_of(const InstanceSpec& s) { return FullOrderAfo::options(s.observer_keys.data()); }

// A block of the paper's observers run as the spec's kind says (AFO and NAFO share the block's type).
template <class L, class Sink = NoTrace>
long run_paper(const InstanceSpec& s, Block<L>& b, const DriveConfig& cfg, long first, long steps,
               Sink&& sink = Sink{}) {
  if (is_nafo(s)) return run_block_of<FullOrderNafo>(b, cfg, first, steps, sink);
  return run_block_of<FullOrderAfo>(b, cfg, first, steps, sink);
}

}  // namespace imr::testing
