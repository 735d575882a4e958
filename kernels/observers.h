// The registered observers: the engine (study keys, Monte Carlo runs,
// traces, linearization) and the benchmarks take every observer from this
// list. To add one: write its header (kernels/observer_concept.h says what
// it must define; kernels/README.md "Adding an observer" has an example),
// include it here and add its type to the list. A build can also register
// more without editing this file: IMROBUST_EXTRA_OBSERVERS_HEADER names a
// header that defines them and IMROBUST_EXTRA_OBSERVERS (their types, each
// after a comma), as tests/toy_observer does.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>
#include <utility>

#include "kernels/full_order.h"
#include "kernels/mras.h"
#include "kernels/reduced_order.h"
#ifdef IMROBUST_EXTRA_OBSERVERS_HEADER
#include IMROBUST_EXTRA_OBSERVERS_HEADER
#else
#define IMROBUST_EXTRA_OBSERVERS
#endif

namespace imr {

template <class... O>
struct ObserverList {
  static constexpr std::size_t size = sizeof...(O);
};

using Observers = ObserverList<  //
    FullOrderAfo,                // "afo": the paper's adaptive full-order observer
    FullOrderNafo,               // "nafo": the paper's nonadaptive full-order observer
    ReducedOrderObserver,        // "reduced_order": Hinkkanen, Harnefors, Luomi (2010)
    ReducedOrderRsObserver,      // "reduced_order_rs": the same with stator-resistance adaptation
    MrasObserver                 // "mras": Schauder's rotor-flux MRAS (1992)
    IMROBUST_EXTRA_OBSERVERS>;

namespace detail {
template <class F, class O0, class... O>
inline bool visit_observer(std::size_t k, F& f) {
  if (k == 0) {
    f.template operator()<O0>();
    return true;
  }
  if constexpr (sizeof...(O) > 0)
    return visit_observer<F, O...>(k - 1, f);
  else
    return false;
}
template <class... O>
inline int index_of(std::string_view name, ObserverList<O...>) {
  int k = 0, found = -1;
  ((std::string_view(O::name) == name ? (found = found < 0 ? k : found, ++k) : ++k), ...);
  return found;
}
template <class F, class... O>
inline bool visit(std::size_t k, F& f, ObserverList<O...>) {
  return visit_observer<F, O...>(k, f);
}
}  // namespace detail

// The index of the observer named `name` (its study `observer.kind`), or -1.
inline int observer_index(std::string_view name) { return detail::index_of(name, Observers{}); }

// Calls `f.template operator()<O>()` with the registered observer of index `k`.
template <class F>
inline void with_observer(int k, F&& f) {
  detail::visit(std::size_t(k), f, Observers{});
}

// An observer's key values at their defaults (what a study without the keys runs).
template <class O>
inline ObserverKeyValues default_keys() {
  return default_key_values(O::keys);
}

// Whether the observer has an adaptation loop the linearization analyses
// (its Linear hooks, kernels/linear.h: the DC gain and [[linear.tf]]).
inline bool has_adaptation_tf(int observer) {
  bool has = false;
  with_observer(observer, [&]<class O>() { has = requires { typename O::Linear; }; });
  return has;
}

// The value of the observer's key `name` among `keys`; false if it has no such key.
inline bool observer_key_value(int observer, const ObserverKeyValues& keys, std::string_view name, double& v) {
  bool found = false;
  with_observer(observer, [&]<class O>() {
    const int k = key_index(O::keys, name);
    if ((found = k >= 0)) v = keys[std::size_t(k)];
  });
  return found;
}

// Calls `f.template operator()<O>()` for every registered observer, in order.
template <class F, class... O>
inline void for_each_observer_in(F& f, ObserverList<O...>) {
  (f.template operator()<O>(), ...);
}
template <class F>
inline void for_each_observer(F&& f) {
  for_each_observer_in(f, Observers{});
}

}  // namespace imr
