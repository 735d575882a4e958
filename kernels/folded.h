// Block-uniform choices as compile-time constants. A folded config derives
// from DriveConfig and hides the choices it fixes behind static constexpr
// members of the same names; the step and an observer's hooks, templated on
// the config's type, read them as constants, so the untaken branches and the
// sub-step and series loops' bounds fold into straight-line code
// (bench/README.md measures what it buys). A block whose choices match no
// folded shape runs the generic code: the same operations in the same
// order, so the results are bit for bit the same either way.
#pragma once

#include <tuple>
#include <utility>

#include "kernels/observer_concept.h"

namespace imr {

// P is the plant step that runs (plant_step(), never by_mode); Sub and Terms
// are its sub-steps (rk4) or series terms (exact_hold).
template <ControlMode M, bool N, ObserverCurrent C, PlantMethod P, int Sub, int Terms>
struct FoldedConfig : DriveConfig {
  static constexpr ControlMode mode = M;
  static constexpr bool noise = N;
  static constexpr ObserverCurrent observer_current = C;
  static constexpr PlantMethod plant = P;
  static constexpr int plant_substeps = Sub;
  static constexpr int hold_terms = Terms;
  static bool matches(const DriveConfig& c) {
    return c.mode == M && c.noise == N && c.observer_current == C && plant_step(c) == P &&
           (P == PlantMethod::rk4 ? c.plant_substeps == Sub : c.hold_terms == Terms);
  }
};

// The default drive (what a study runs unless it says otherwise), with the
// observer's current and the plant's step as they are by default.
inline constexpr DriveConfig kDefaultDrive{};
using FoldedConfigs =
    std::tuple<FoldedConfig<kDefaultDrive.mode, kDefaultDrive.noise, kDefaultDrive.observer_current,
                            plant_step(kDefaultDrive), kDefaultDrive.plant_substeps, kDefaultDrive.hold_terms>>;

// Calls f(cfg, opt) with the first folded config and the first of O's folded
// option sets (`O::FoldedOptions`, a std::tuple of types constructible from
// O::Options with a static `matches`) that match, else with the run-time
// values themselves.
template <class O, class F>
void with_folded(const DriveConfig& cfg, const typename O::Options& opt, F&& f) {
  if constexpr (requires { typename O::FoldedOptions; }) {
    bool done = false;
    const auto try_options = [&]<class C>(const C& folded_cfg) {
      [&]<class... OC>(std::tuple<OC...>*) {
        ((!done && OC::matches(opt) ? (done = true, f(folded_cfg, OC{opt}), 0) : 0), ...);
      }(static_cast<typename O::FoldedOptions*>(nullptr));
    };
    [&]<class... C>(std::tuple<C...>*) {
      ((!done && C::matches(cfg) ? (try_options(C{cfg}), 0) : 0), ...);
    }(static_cast<FoldedConfigs*>(nullptr));
    if (!done) f(cfg, opt);
  } else {
    f(cfg, opt);
  }
}

}  // namespace imr
