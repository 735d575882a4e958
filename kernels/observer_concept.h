// What a speed observer is to the kernel (the extension point): its
// per-lane state and parameters, what it estimates at a sample instant, and
// its right-hand side over the sample. drive_step runs any type meeting
// `SpeedObserver`; kernels/observers.h lists the registered ones, and the
// engine, the linearization and the benchmarks take every observer from that
// list. kernels/README.md ("Adding an observer") has a complete example.
#pragma once

#include <array>
#include <concepts>
#include <cstddef>

#include "kernels/controller.h"
#include "kernels/observer.h"

namespace imr {

// Choices uniform over a block (template or per-block, never per lane).
enum class PlantMethod { rk4, exact_hold };
// What the observer's integration over one sample sees of the measured
// current (kernels/README.md, "The observer step"). The plant's current moves
// over the sample; an observer integrated against i[k] held while its own i^
// responds to the new voltage sees an error that is not there.
enum class ObserverCurrent {
  held,          // i[k] over the whole sample
  error_held,    // the current error e[k] = i^[k] - i[k] held (full-order observers)
  interpolated,  // i linear from i[k] to i[k+1]: the update k -> k+1 runs once i[k+1] is sampled
  continuous,    // reference: the observer integrated with the plant, fed the sensed plant current
};
struct DriveConfig {
  ObserverConfig observer;
  ObserverCurrent observer_current = ObserverCurrent::interpolated;
  ControlMode mode = ControlMode::dynamometer;
  PlantMethod plant = PlantMethod::rk4;
  int plant_substeps = 4;
  int hold_terms = 12;        // series terms of the exact-hold solution
  double Ts = 0.0471238898038469;  // 150 us in p.u. time (omega_b = 2*pi*50)
  bool noise = false;         // draw sensor noise (the stream costs even at zero sigma)
  long window_start = 0;      // first sample of the metrics window
  long window_mid = 0;        // first sample of its second half
  double diverge_error = 1.0; // estimation-error norm at which a lane is frozen
};

// What the observer sees of the drive during one sample [k Ts, (k+1) Ts):
// the measured current i[k] and the voltage the drive commands (held over
// the sample), the speed reference and the sample period.
template <class L>
struct ObserverInputs {
  Vec2<L> i_meas;  // measured stator current at the sample instant
  Vec2<L> u;       // commanded stator voltage, held over the sample (zero in sample())
  // The controller's previous command u[k-1]. It was in force over the last
  // sample only when control.delay = 0; under delay = 1 that was u[k-2]. An
  // observer that needs the voltage it integrated over the last sample keeps
  // `u` from its own previous step (reduced_order.h does): the drive's state
  // does not hold u[k-2], and the paper's rule (49) reads the command.
  Vec2<L> u_last_cmd;
  L omega_ref;     // speed reference (speed mode) or imposed speed (dynamometer)
  L h;             // sample period, p.u. time
  // d i_meas / d tau over the sample: (i[k+1] - i[k]) / h when the observer
  // current is interpolated, zero otherwise. `at(tau)` is what a stage at
  // tau (from the sample's start) sees.
  Vec2<L> i_slope;

  [[gnu::always_inline]] ObserverInputs at(const L& tau) const {
    ObserverInputs r = *this;
    r.i_meas = i_meas + tau * i_slope;
    return r;
  }
};

// What the drive takes from the observer at a sample instant: the
// controller's feedback (speed, rotor flux, and the current when the
// controller is fed the estimate) and the error metrics. `s_omega`, `s_filt`
// only feed traces (zero where an observer has no such signal).
template <class L>
struct Estimate {
  Vec2<L> i, psi;  // stator current and rotor flux (the (1)-(2) model's psi_r) estimates
  L omega;         // rotor speed estimate
  L s_omega, s_filt;
};

// Which elements of the state are states of the sampled system (for the
// linearization): space vectors rotate with the synchronous frame, scalars do
// not. Elements not listed are held (piecewise constant, zero derivative).
// `elem` is the index of a leaf of the state (kernels/members.h, leaf_pointers). `phase`: the closed-loop
// analysis fixes this pair's beta component to zero (one rotating pair with
// a nonzero equilibrium, usually the flux).
enum class ElemKind { pair, scalar };
struct StateElem {
  int elem = 0;
  ElemKind kind = ElemKind::scalar;
  bool phase = false;
};
inline constexpr int kMaxObserverElems = 12;

// A study key of the observer's (in its `[[observers]]` table): name,
// default, the accepted closed range and one line of documentation. The
// values reach `params` in the order of the observer's `keys`.
struct ObserverKey {
  const char* name;
  double value, lo, hi;
  const char* doc;
};
inline constexpr int kMaxObserverKeys = 16;

// The leaf index of a member of a per-lane struct of doubles (its offset in
// doubles: leaf_pointers asserts there is no padding).
#define IMR_ELEM(S, member) int(offsetof(S, member) / sizeof(double))

// `O::State<L>` and `O::Params<L>` are aggregates of lanes only (they are
// loaded lane by lane); State has + and scalar * (the kernel integrates
// `rhs` with RK4 over the sample unless O has its own `advance`).
//   name                      the study's `observer.kind` value
//   keys                      std::array<ObserverKey, N>
//   params(model, v, Ts)      Params<double> from the drive's model machine and the key values v
//   start(model, p, guess)    State<double> from the initial estimate `guess` (current, flux, speed)
//   sample(cfg, mc, p, x, in) Estimate at the sample instant (may update held elements of x)
//   rhs(cfg, mc, p, y, in, e) d/dtau of the state over the sample, e = the sample's Estimate
//   layout(cfg, out)          the sampled system's states (StateElem), returns their count
// `mc` is the model's coefficients (4)-(5).
template <class O>
concept SpeedObserver =
    requires(const DriveConfig& cfg, const Coeffs<double>& mc, const MachineParams<double>& mp,
             const typename O::template Params<double>& p, typename O::template State<double>& x,
             const ObserverInputs<double>& in, const Estimate<double>& est, const double* v, StateElem* lay) {
      { O::name } -> std::convertible_to<const char*>;
      { O::keys.size() } -> std::convertible_to<std::size_t>;
      { O::params(mp, v, 1.0) } -> std::same_as<typename O::template Params<double>>;
      { O::start(mc, p, est) } -> std::same_as<typename O::template State<double>>;
      { O::template sample<double>(cfg, mc, p, x, in) } -> std::same_as<Estimate<double>>;
      { O::template rhs<double>(cfg, mc, p, x, in, est) } -> std::same_as<typename O::template State<double>>;
      { O::layout(cfg, lay) } -> std::same_as<int>;
    } && (O::keys.size() <= std::size_t(kMaxObserverKeys));

// An observer that integrates itself over the sample (the paper's AFO has
// Euler and exact-hold options beside RK4).
template <class O, class L>
concept SelfAdvancing = requires(const DriveConfig& cfg, const Coeffs<L>& mc,
                                 const typename O::template Params<L>& p, const typename O::template State<L>& x,
                                 const ObserverInputs<L>& in, const Estimate<L>& e) {
  { O::template advance<L>(cfg, mc, p, x, in, e) } -> std::same_as<typename O::template State<L>>;
};

}  // namespace imr
