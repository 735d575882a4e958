// What a speed observer is to the kernel (the extension point): its
// per-lane state and parameters, what it estimates at a sample instant, and
// its right-hand side over the sample. drive_step runs any type meeting
// `SpeedObserver`; kernels/observers.h lists the registered ones, and the
// engine, the linearization and the benchmarks take every observer from that
// list. kernels/README.md ("Adding an observer") has a complete example.
#pragma once

#include <algorithm>
#include <array>
#include <concepts>
#include <cstddef>
#include <string>
#include <string_view>

#include "kernels/controller.h"
#include "kernels/observer.h"

namespace imr {

// Choices uniform over a block (template or per-block, never per lane).
enum class PlantMethod { rk4, exact_hold, by_mode };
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
inline constexpr const char* kObserverCurrentNames[] = {"held", "error_held", "interpolated", "continuous"};
struct DriveConfig {
  ObserverCurrent observer_current = ObserverCurrent::interpolated;
  // The controller's current feedback: the observer's estimate (true) or the
  // measured current.
  bool controller_uses_estimated_current = false;
  ControlMode mode = ControlMode::dynamometer;
  PlantMethod plant = PlantMethod::by_mode;  // plant_step() below
  int plant_substeps = 2;     // rk4, and the continuous reference's joint RK4
  int hold_terms = 5;         // series terms of the plant's exact-hold solution
  double Ts = 0.0471238898038469;  // 150 us in p.u. time (omega_b = 2*pi*50)
  bool noise = false;         // draw sensor noise (the stream costs even at zero sigma)
  long window_start = 0;      // first sample of the metrics window
  long window_mid = 0;        // first sample of its second half
  double diverge_error = 1.0; // estimation-error norm at which a lane is frozen
};

// The plant's step a config runs. by_mode (the default) is the cheapest one
// inside the error budget, 1e-6 p.u. against RK4 with 256 sub-steps through
// the studies' transients (tests/kernels/plant_step_test.cpp; bench/README.md
// counts the candidates' flops): in dynamometer mode the exact hold with
// `hold_terms` = 5 (the speed is imposed, constant over the sample), in speed
// mode RK4 with `plant_substeps` = 2 (the exact hold freezes a moving speed
// over the sample: first order, 3e-2 p.u. off through a start-up).
template <class C>
[[gnu::always_inline]] constexpr PlantMethod plant_step(const C& cfg) {
  if (cfg.plant != PlantMethod::by_mode) return cfg.plant;
  return cfg.mode == ControlMode::speed ? PlantMethod::rk4 : PlantMethod::exact_hold;
}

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
// default, the accepted range and one line of documentation. The values
// reach `options` and `params` as doubles, in the order of the observer's
// `keys`: a number as it is, a choice as the index of its name in
// `choices` ("a|b|c"), a sign as -1 or +1.
// number_or_name: a number, or one of `choices` by name (its value then
// -1 - the name's index; 0 where the study gave neither and the observer's
// rules choose). hidden: not a study key, a value the observer's rules set.
enum class KeyKind { number, choice, sign, number_or_name, hidden };
struct ObserverKey {
  const char* name;
  double value, lo, hi;
  const char* doc;
  KeyKind kind = KeyKind::number;
  const char* choices = nullptr;
  bool lo_open = false, hi_open = false;
  const char* default_text = nullptr;  // the key reference's default when the rules choose it
};
inline constexpr int kMaxObserverKeys = 32;
using ObserverKeyValues = std::array<double, kMaxObserverKeys>;

// Every key at its default.
template <class Keys>
constexpr ObserverKeyValues default_key_values(const Keys& keys) {
  ObserverKeyValues v{};
  for (std::size_t k = 0; k < keys.size(); ++k) v[k] = keys[k].value;
  return v;
}
// The position of key `name` in `keys`, or -1.
template <class Keys>
constexpr int key_index(const Keys& keys, std::string_view name) {
  for (std::size_t k = 0; k < keys.size(); ++k)
    if (name == keys[k].name) return int(k);
  return -1;
}
// The index of `choice` among a choice key's names ("a|b|c"), or -1.
constexpr int choice_index(const ObserverKey& key, std::string_view choice) {
  std::string_view all = key.choices ? key.choices : "";
  for (int k = 0;; ++k) {
    const std::size_t bar = all.find('|');
    if (all.substr(0, bar) == choice) return k;
    if (bar == std::string_view::npos) return -1;
    all.remove_prefix(bar + 1);
  }
}
// The name of a choice key's value.
inline std::string_view choice_name(const ObserverKey& key, double v) {
  std::string_view all = key.choices ? key.choices : "";
  for (int k = 0; k < int(v); ++k) all.remove_prefix(std::min(all.size(), all.find('|') + 1));
  return all.substr(0, all.find('|'));
}

// The leaf index of a member of a per-lane struct of doubles (its offset in
// doubles: leaf_pointers asserts there is no padding).
#define IMR_ELEM(S, member) int(offsetof(S, member) / sizeof(double))

// `O::State<L>` and `O::Params<L>` are aggregates of lanes only (they are
// loaded lane by lane); State has + and scalar * (the kernel integrates
// `rhs` with RK4 over the sample unless O has its own `advance`). `Options`
// are the observer's choices that are uniform over a block (a block holds
// one; the step branches on them, never per lane).
//   name                         the study's `observer.kind` value
//   keys                         std::array<ObserverKey, N>
//   options(v)                   Options from the key values v
//   params(model, v, Ts)         Params<double> from the drive's model machine and the key values
//   start(mc, p, guess)          State<double> from the initial estimate `guess` (current, flux, speed)
//   sample(cfg, o, mc, p, x, in) Estimate at the sample instant (may update held elements of x)
//   rhs(cfg, o, mc, p, y, in, e) d/dtau of the state over the sample, e = the sample's Estimate
//   layout(cfg, o, out)          the sampled system's states (StateElem), returns their count
// `mc` is the model's coefficients (4)-(5), `o` the block's Options.
// Optional: `advance` (below), `select` (the freeze of a diverged lane),
// `title(v)` and `subtitle(v)` (its name on figures and what tells apart two
// of its configurations, in the renderer's markup; without them a figure
// names it by its study label),
// `current_inputs` (which ObserverCurrent its step takes), `check_keys`
// (cross-key rules of the study, with ObserverKeyTable below), `Linear` (the
// linearization's hooks, kernels/linear.h) and `FoldedOptions` (option sets
// compiled as constants, kernels/folded.h).
template <class O>
concept SpeedObserver =
    requires(const DriveConfig& cfg, const typename O::Options& opt, const Coeffs<double>& mc,
             const MachineParams<double>& mp, const typename O::template Params<double>& p,
             typename O::template State<double>& x, const ObserverInputs<double>& in, const Estimate<double>& est,
             const double* v, StateElem* lay) {
      { O::name } -> std::convertible_to<const char*>;
      { O::keys.size() } -> std::convertible_to<std::size_t>;
      { O::options(v) } -> std::same_as<typename O::Options>;
      { O::params(mp, v, 1.0) } -> std::same_as<typename O::template Params<double>>;
      { O::start(mc, p, est) } -> std::same_as<typename O::template State<double>>;
      { O::template sample<double>(cfg, opt, mc, p, x, in) } -> std::same_as<Estimate<double>>;
      { O::template rhs<double>(cfg, opt, mc, p, x, in, est) } -> std::same_as<typename O::template State<double>>;
      { O::layout(cfg, opt, lay) } -> std::same_as<int>;
    } && (O::keys.size() <= std::size_t(kMaxObserverKeys));

// An observer that integrates itself over the sample (the paper's AFO has
// Euler and exact-hold options beside RK4).
template <class O, class L>
concept SelfAdvancing = requires(const DriveConfig& cfg, const typename O::Options& opt, const Coeffs<L>& mc,
                                 const typename O::template Params<L>& p, const typename O::template State<L>& x,
                                 const ObserverInputs<L>& in, const Estimate<L>& e) {
  { O::template advance<L>(cfg, opt, mc, p, x, in, e) } -> std::same_as<typename O::template State<L>>;
};

// Which ObserverCurrent values an observer's step takes (a bit per value).
// Unless it says: none if it advances itself (the key does not apply),
// otherwise every one but error_held (which needs a current estimate).
inline constexpr unsigned current_bit(ObserverCurrent c) { return 1u << unsigned(c); }
template <class O>
constexpr unsigned current_inputs() {
  if constexpr (requires { O::current_inputs; })
    return O::current_inputs;
  else if constexpr (SelfAdvancing<O, double>)
    return 0;
  else
    return current_bit(ObserverCurrent::held) | current_bit(ObserverCurrent::interpolated) |
           current_bit(ObserverCurrent::continuous);
}

// An observer with no block-uniform choices.
struct NoOptions {};

// What an observer's `check_keys` sees of one of its tables in a study
// (engine/study.cpp implements it), once every key is read: the values in
// force (inherited from [observer] unless this table gives them), whether
// this table gives a key, and the nominal drive for presets computed from
// the machine. `set` changes a value in force (later tables inherit it) and
// records it in the resolved study unless the key is hidden; `record`
// records a value without setting it; `refuse` reports a combination, with
// the key to blame.
class ObserverKeyTable {
 public:
  virtual bool given(const char* key) const = 0;
  virtual double get(const char* key) const = 0;
  virtual void set(const char* key, double v) = 0;
  virtual void record(const char* key, double v) = 0;
  virtual void refuse(const char* key, const std::string& why) = 0;
  // What the observer's step sees of the measured current (a drive key of every observer).
  virtual ObserverCurrent current_input() const = 0;
  virtual void set_current_input(ObserverCurrent c) = 0;
  // The nominal model's a3 (4)-(5) and the reference of |psi|^2 (x21*).
  virtual double nominal_a3() const = 0;
  virtual double psi_sq_ref() const = 0;

 protected:
  ~ObserverKeyTable() = default;
};

}  // namespace imr
