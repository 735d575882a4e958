// The paper's full-order speed observers as SpeedObservers: the AFO (6)-(9)
// with an adaptive speed law (21), (23) or (28)-(30), and the NAFO (48)
// whose speed is algebraic. Their study keys (gains, gain design, sign rules,
// Remark 4's filter, discretization, the readings of the paper's signs) are
// declared here like any observer's; the readings are argued in
// kernels/README.md.
#pragma once

#include <cmath>
#include <charconv>
#include <iomanip>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <tuple>
#include <type_traits>

#include "kernels/observer.h"
#include "kernels/observer_concept.h"

namespace imr {

namespace detail {

template <class L, class OC>
[[gnu::always_inline]] inline L kf_multiplier(const OC& cfg, const ObserverGains<L>& g,
                                              const L& omega_hat, const L& omega_ref, const L& k_f_rule) {
  switch (cfg.kf) {
    case KfMode::constant: return g.k_f_const;
    case KfMode::omega_hat: return omega_hat;  // (30)
    case KfMode::sign_ref: return sign_with_zero(omega_ref, cfg.sgn_zero);
    case KfMode::sign_hat: return sign_with_zero(omega_hat, cfg.sgn_zero);
    case KfMode::eq49:
    case KfMode::eq50: return k_f_rule;
  }
  return g.k_f_const;
}

// (44)/(48): the algebraic speed of the NAFO.
template <class L, class OC>
[[gnu::always_inline]] inline L nafo_speed(const OC& cfg, const ObserverGains<L>& g,
                                           const L& ex, const L& kc_term, const Vec2<L>& psi_hat) {
  return splat<L>(double(cfg.nafo_sign)) * g.gamma * (ex + kc_term) / norm2(psi_hat);
}

}  // namespace detail

// The full-order observers' keys, in the order of their values.
namespace fo_key {
enum : int {
  gamma, gamma1, gamma_p, c_alpha, c_psi, c_psi1, k_c, gain, pole_factor, lambda_s, lambda_s_im, lambda_r,
  lambda_r_im, lambda0, omega_lambda, kappa, k_f, k_f_const, shift_angle, filter, filter_bandwidth, filter_reading,
  hysteresis, method, hold_terms, inputs, sgn_zero, reading, nafo_sign, kf_rule_sign, filter_bandwidth_value, count
};
}  // namespace fo_key

inline constexpr double kNoLimit = std::numeric_limits<double>::infinity();
// Table II's gains and MODEL.md's defaults; the gain designs' own defaults
// are this project's choices where the sources give none (kernels/README.md).
inline constexpr std::array<ObserverKey, fo_key::count> kFullOrderKeys{{
    {"gamma", 0.8, 0, kNoLimit, "adaptation gain of (21)/(23)/(28) (Table II), or gamma of the NAFO's (48)",
     KeyKind::number, nullptr, true},
    {"gamma1", 0, 0, kNoLimit, "leakage term of (23) (AFO), or of (48) (NAFO)"},
    {"gamma_p", 0, 0, kNoLimit,
     "AFO only: a proportional part of the speed law on (21)'s bracket, Kubota et al.'s PI law: the speed the model and "
     "controller use is the integrator minus `gamma_p` a3 (i~ x psi^ + k_c k_f s_omega) (`kernels/README.md`, \"Gain "
     "designs\"); refused beside `gamma1`"},
    {"c_alpha", 1.0, 0, kNoLimit, "stabilizing function (19); only with `gain = \"paper\"`"},
    {"c_psi", 0.2, -kNoLimit, kNoLimit, "stabilizing function (20), times w^ (Table II's c_beta); only with `gain = \"paper\"`"},
    {"c_psi1", 0, -kNoLimit, kNoLimit, "constant part of (20); only with `gain = \"paper\"`"},
    {"k_c", 0, 0, kNoLimit, "robust feedback gain of (28)/(48); 0 is the classical AFO"},
    {"gain", 0, 0, 5,
     "how the observer gain is made from the model's speed (`kernels/README.md`, \"Gain designs\"): `\"paper\"` "
     "((19)-(20) with `c_alpha`, `c_psi`, `c_psi1`), `\"zero\"` (no correction: the open-loop model), `\"kubota\"` "
     "(poles at `pole_factor` x the machine's), `\"inverse_gamma\"` (Hinkkanen-Luomi's structure, `lambda_*` keys), "
     "`\"hinkkanen_luomi\"` (a reconstruction of their speed-scheduled gain: `lambda0`, `omega_lambda`), "
     "`\"sangwongwanich\"` (a reconstruction of Suwankawin-Sangwongwanich's Routh-Hurwitz design: `kappa`)",
     KeyKind::choice, "paper|zero|kubota|inverse_gamma|hinkkanen_luomi|sangwongwanich"},
    {"pole_factor", 1.5, 1, kNoLimit, "Kubota's k (1 is no correction); only with `gain = \"kubota\"`"},
    {"lambda_s", 0, -kNoLimit, kNoLimit,
     "inverse-Gamma stator-flux gain lambda_s = `lambda_s` + j `lambda_s_im` sgn(w^); only with `gain = \"inverse_gamma\"`"},
    {"lambda_s_im", 0, -kNoLimit, kNoLimit, "its imaginary part, times sgn(w^)"},
    {"lambda_r", 0, -kNoLimit, kNoLimit, "rotor-flux gain lambda_R, the same way; only with `gain = \"inverse_gamma\"`"},
    {"lambda_r_im", 0, -kNoLimit, kNoLimit, "its imaginary part, times sgn(w^)"},
    {"lambda0", 1.0, 0, kNoLimit,
     "`gain = \"hinkkanen_luomi\"` only: lambda_s = lambda'(1 + j sgn w^), lambda_R = lambda'(-1 + j sgn w^), "
     "lambda' = `lambda0` for |w^| <= `omega_lambda`, `lambda0 omega_lambda/|w^|` above"},
    {"omega_lambda", 0.5, 0, kNoLimit, "`gain = \"hinkkanen_luomi\"` only: the speed above which lambda' falls as 1/|w^| (p.u.)",
     KeyKind::number, nullptr, true},
    {"kappa", 6.0, 0, kNoLimit,
     "`gain = \"sangwongwanich\"` only: lambda_s = -Rs + `kappa` (Rr/Lr + j w^), lambda_R = 0 (below about 5 the "
     "sensorless loop is unstable at low speed)"},
    {"k_f", 0, 0, 5,
     "multiplier of k_c: `\"const\"` (`k_f_const`), `\"omega_hat\"` (30), `\"sign_ref\"`, `\"sign_hat\"`, `\"eq49\"`, `\"eq50\"`",
     KeyKind::choice, "const|omega_hat|sign_ref|sign_hat|eq49|eq50"},
    {"k_f_const", 1.0, -kNoLimit, kNoLimit, "k_f when `k_f = \"const\"`"},
    {"shift_angle", 0, -90, 90,
     "AFO only: the rotated-error (\"shift angle\") speed law of the paper's refs. [1], [2], in degrees: (21)'s current "
     "error turned by phi, which is (28) with k_c = tan(phi) and `gamma`, `gamma1` times cos(phi) (`kernels/README.md`); "
     "the angle's sign follows `k_f`: `\"sign_hat\"` (phi sgn(w^), set unless `k_f` is given beside it), `\"sign_ref\"` "
     "or `\"const\"`. Refused with `k_c` or `k_f_const` != 1, and in sweeps of `k_c`, `gamma`, `gamma1`; a constant "
     "angle (a speed-scheduled one is not offered)",
     KeyKind::number, nullptr, true, true},
    {"filter", 0, 0, 2, "Remark 4's low-pass: `\"none\"`, `\"s_omega\"`, `\"speed\"` (NAFO only)", KeyKind::choice,
     "none|s_omega|speed"},
    {"filter_bandwidth", 0, 0, kNoLimit,
     "1/T_i in rad per p.u. time, or Remark 4's and Table II's values by name from the nominal model: `\"simulation\"` "
     "(1/T_i = 1/(a3 psi_ref^2), 0.184 for Table I), `\"laboratory\"` (1/T_i = 0.01 a3, 0.0543), `\"table2\"` (1/T_i = "
     "0.01, Table II's upper value). Not given: `\"laboratory\"` for `filter = \"s_omega\"`, `\"table2\"` for "
     "`\"speed\"` (the evidence: `remark4.toml`). The manifest records the number as `filter_bandwidth_value`",
     KeyKind::number_or_name, "simulation|laboratory|table2", true, false, "by the filter's place"},
    {"filter_reading", 0, 0, 1,
     "what a named `filter_bandwidth`'s 1/T_i is: the filter's bandwidth (`\"bandwidth\"`) or its time constant in p.u. "
     "(`\"time_constant\"`: bandwidth T_i, 5.43, 18.4 and 100)",
     KeyKind::choice, "bandwidth|time_constant"},
    {"hysteresis", 0, 0, kNoLimit, "band around zero of the sign rules"},
    {"method", 0, 0, 2,
     "observer discretization: `\"rk4\"`, `\"euler\"`, `\"exact_hold\"` (implies `current_input = \"held\"`)",
     KeyKind::choice, "rk4|euler|exact_hold"},
    {"hold_terms", 12, 2, 40,
     "series terms of the observer's exact-hold solution (`method = \"exact_hold\"`; the plant's are `[run] "
     "hold_terms`)"},
    {"inputs", 0, 0, 1, "speed-law inputs held per sample (`\"held\"`, as a DSP) or re-evaluated per RK stage (`\"per_stage\"`)",
     KeyKind::choice, "held|per_stage"},
    {"sgn_zero", 1.0, -1, 1, "value of sgn(0) in every sign rule"},
    {"reading", 0, 0, 1,
     "preset for the paper's signs: `\"working\"` (nafo_sign -1, kf_rule_sign +1) or `\"literal\"` (+1, -1), see "
     "`kernels/README.md`",
     KeyKind::choice, "working|literal"},
    {"nafo_sign", -1, -1, 1, "the sign in front of (44)/(48), expanded from `reading`; set to override the preset",
     KeyKind::sign, nullptr, false, false, "from `reading`"},
    {"kf_rule_sign", 1, -1, 1, "the sign of the rules (49)/(50), expanded from `reading`; set to override the preset",
     KeyKind::sign, nullptr, false, false, "from `reading`"},
    {"filter_bandwidth_value", 0.2, 0, kNoLimit, "the filter's bandwidth in force (a named one resolved)",
     KeyKind::hidden},
}};

template <ObserverKind kKind>
struct FullOrderLinear;  // the linearization's hooks (kernels/linear_paper.h)

// Options with their branchy choices as compile-time constants (kernels/folded.h).
template <KfMode Kf, FilterPlace F, ObserverMethod M = ObserverMethod::rk4, SpeedLawInputs I = SpeedLawInputs::held,
          GainDesign G = GainDesign::paper, bool Pi = false>
struct FoldedFullOrderOptions : FullOrderOptions {
  static constexpr KfMode kf = Kf;
  static constexpr FilterPlace filter = F;
  static constexpr ObserverMethod method = M;
  static constexpr SpeedLawInputs inputs = I;
  static constexpr GainDesign gain = G;
  static constexpr bool pi_law = Pi;
  static bool matches(const FullOrderOptions& o) {
    return o.kf == Kf && o.filter == F && o.method == M && o.inputs == I && o.gain == G && o.pi_law == Pi;
  }
};

template <ObserverKind kKind>
struct FullOrder {
  template <class L>
  using State = ObserverState<L>;
  template <class L>
  using Params = ObserverGains<L>;
  using Options = FullOrderOptions;
  using Linear = FullOrderLinear<kKind>;
  // Folded (kernels/folded.h): the default study's observers, the classical
  // and the robust AFO (k_c sgn(w^) with Remark 4's s_omega filter) and the
  // NAFO (k_c sgn(w^), its speed filtered); every other choice runs the
  // generic step.
  using FoldedOptions =
      std::conditional_t<kKind == ObserverKind::afo,
                         std::tuple<FoldedFullOrderOptions<KfMode::constant, FilterPlace::none>,
                                    FoldedFullOrderOptions<KfMode::sign_hat, FilterPlace::s_omega>>,
                         std::tuple<FoldedFullOrderOptions<KfMode::sign_hat, FilterPlace::speed>>>;
  static constexpr const char* name = kKind == ObserverKind::afo ? "afo" : "nafo";
  static constexpr ObserverKind kind = kKind;
  static constexpr const auto& keys = kFullOrderKeys;
  static constexpr unsigned current_inputs = current_bit(ObserverCurrent::held) |
                                             current_bit(ObserverCurrent::error_held) |
                                             current_bit(ObserverCurrent::interpolated) |
                                             current_bit(ObserverCurrent::continuous);

  static Options options(const double* v) {
    using namespace fo_key;
    Options o;
    o.kf = KfMode(int(v[k_f]));
    o.filter = FilterPlace(int(v[filter]));
    o.method = ObserverMethod(int(v[method]));
    o.hold_terms = int(v[hold_terms]);
    o.inputs = SpeedLawInputs(int(v[inputs]));
    o.gain = GainDesign(int(v[gain]));
    o.nafo_sign = int(v[nafo_sign]);
    o.kf_rule_sign = int(v[kf_rule_sign]);
    o.sgn_zero = v[sgn_zero];
    o.pi_law = v[gamma_p] != 0;
    return o;
  }

  // The gains; a shift angle phi makes (28) with k_c k_f = tan(phi) and
  // gamma, gamma1 times cos(phi) (kernels/README.md).
  static Params<double> params(const MachineParams<double>&, const double* v, double Ts) {
    using namespace fo_key;
    Params<double> g{};
    g.gamma = v[gamma];
    g.gamma1 = v[gamma1];
    g.gamma_p = v[gamma_p];
    g.c_alpha = v[c_alpha];
    g.c_psi = v[c_psi];
    g.c_psi1 = v[c_psi1];
    g.k_c = v[k_c];
    g.k_f_const = v[k_f_const];
    g.filter_bw = v[filter_bandwidth] > 0 ? v[filter_bandwidth] : v[filter_bandwidth_value];
    g.filter_alpha = 1.0 - std::exp(-g.filter_bw * Ts);
    g.hysteresis = v[hysteresis];
    g.pole_factor = v[pole_factor];
    g.lambda_s = {v[lambda_s], v[lambda_s_im]};
    g.lambda_r = {v[lambda_r], v[lambda_r_im]};
    g.lambda0 = v[lambda0];
    g.omega_lambda = v[omega_lambda];
    g.kappa = v[kappa];
    if (v[shift_angle] != 0) {
      const double a = v[shift_angle] * std::numbers::pi / 180;
      g.k_c = std::tan(a);
      g.gamma *= std::cos(a);
      g.gamma1 *= std::cos(a);
    }
    return g;
  }

  // The sign rules' held k_f starts with the sign of the speed.
  static State<double> start(const Coeffs<double>&, const Params<double>&, const Estimate<double>& g) {
    State<double> x{};
    x.i = g.i, x.psi = g.psi, x.omega = g.omega, x.omega_filt = g.omega, x.k_f = g.omega >= 0 ? 1 : -1;
    return x;
  }

  // The name from the gain design and the speed law: the robust AFO is the
  // AFO with the k_c term ("rec." marks the reconstructions, H-L is
  // Hinkkanen-Luomi, kernels/README.md).
  static std::string title(const double* v) {
    using namespace fo_key;
    if (kKind == ObserverKind::nafo) return "NAFO";
    static constexpr const char* designs[] = {"", "AFO, no correction", "AFO, Kubota", "AFO, inverse-\\Gamma",
                                              "AFO, H-L rec.", "AFO, Sangwongwanich rec."};
    if (int(v[gain]) != 0) return designs[int(v[gain])];
    if (v[shift_angle] != 0) return "AFO, shift angle";
    return v[k_c] != 0 ? "robust AFO" : "classical AFO";
  }

  // "k_c = 6, k_f = sgn(w^)" and the like: what tells apart two of these
  // observers on a figure.
  static std::string subtitle(const double* v) {
    using namespace fo_key;
    std::ostringstream t;
    const GainDesign d = GainDesign(int(v[gain]));
    if (d == GainDesign::kubota) t << "k = " << v[pole_factor] << ", ";
    if (d == GainDesign::hinkkanen_luomi)
      t << "\\lambda'_0 = " << v[lambda0] << ", \\omega_\\lambda = " << v[omega_lambda] << ", ";
    if (d == GainDesign::sangwongwanich) t << "\\kappa = " << v[kappa] << ", ";
    if (d == GainDesign::inverse_gamma) {
      const std::pair<int, const char*> ks[] = {{lambda_s, "\\lambda_s"}, {lambda_s_im, "\\lambda_{s,j}"},
                                                {lambda_r, "\\lambda_R"}, {lambda_r_im, "\\lambda_{R,j}"}};
      for (const auto& [key, sym] : ks)
        if (v[key] != 0.0) t << sym << " = " << v[key] << ", ";
    }
    t << "\\gamma = " << v[gamma];
    if (v[gamma1] != 0.0) t << ", \\gamma_1 = " << v[gamma1];
    // The k_c term's multiplier k_f, or the sign a shift angle follows.
    static constexpr const char* kf[] = {"", " \\hat{\\omega}", " sgn \\omega_{ref}", " sgn \\hat{\\omega}",
                                         " k_f(49)", " k_f(50)"};
    const char* kf_text = kf[int(v[k_f])];
    if (v[shift_angle] != 0.0)
      t << ", \\phi = " << v[shift_angle] << "\\deg" << kf_text;
    else if (v[k_c] != 0.0)
      t << ", k_c = " << v[k_c] << kf_text;
    const FilterPlace f = FilterPlace(int(v[filter]));
    if (f == FilterPlace::s_omega) t << ", filter s_\\omega";
    if (f == FilterPlace::speed) t << ", filter \\hat{\\omega}";
    // Its bandwidth (where known), which tells apart Remark 4's two values and readings.
    if (const double bw = v[filter_bandwidth] > 0 ? v[filter_bandwidth] : v[filter_bandwidth_value];
        f != FilterPlace::none && std::isfinite(bw)) {
      std::ostringstream b;
      b << std::setprecision(3) << bw;
      t << " at 1/T_i = " << b.str();
    }
    return t.str();
  }

  // The study's cross-key rules and presets (kernels/full_order_keys.h).
  static void check_keys(ObserverKeyTable& t);

  // The speed-law inputs held over the sample: current error, (29), the sign
  // rules and the filters; the NAFO's speed (48).
  template <class L, class C = DriveConfig, class OC = Options>
  [[gnu::always_inline]] static Estimate<L> sample(const C& cfg, const OC& oc, const Coeffs<L>& mc,
                                                   const Params<L>& g, State<L>& o, const ObserverInputs<L>& in) {
    (void)cfg;
    const Vec2<L> e0 = o.i - in.i_meas;
    const L ex0 = cross_error(e0, o.psi);
    const L s0 = s_omega(e0, o.psi);
    if (oc.kf == KfMode::eq49 || oc.kf == KfMode::eq50) {
      // (49): u_beta*i^_alpha - u_alpha*i^_beta = i^ x u with the applied voltage;
      // (50): the bracket of (44). Printed: k_f = +1 when negative.
      const L bracket = oc.kf == KfMode::eq49 ? cross(o.i, in.u_last_cmd) : ex0;
      o.k_f = sign_hysteresis(splat<L>(double(oc.kf_rule_sign)) * bracket, o.k_f, g.hysteresis, oc.sgn_zero);
    }
    const bool filt_s = oc.filter == FilterPlace::s_omega;
    if (filt_s && oc.inputs == SpeedLawInputs::held) o.s_filt = o.s_filt + g.filter_alpha * (s0 - o.s_filt);
    if constexpr (kKind == ObserverKind::nafo) {
      const L s_used0 = filt_s ? o.s_filt : s0;
      const L kc_term = g.k_c * detail::kf_multiplier(oc, g, o.omega, in.omega_ref, o.k_f) * s_used0;
      const L alg = detail::nafo_speed(oc, g, ex0, kc_term, o.psi);
      if (oc.filter == FilterPlace::speed) {
        o.omega_filt = o.omega_filt + g.filter_alpha * (alg - o.omega_filt);
        o.omega = o.omega_filt;
      } else {
        o.omega = alg;
      }
    }
    if constexpr (kKind == ObserverKind::afo) {
      if (oc.pi_law) {
        const L s_used0 = filt_s ? o.s_filt : s0;
        return {o.i, o.psi, pi_speed(oc, mc, g, o, ex0, in, s_used0), s0, o.s_filt};
      }
    }
    return {o.i, o.psi, o.omega, s0, o.s_filt};
  }

  // Stage right-hand side. The gain design is checked in every stage: two
  // RK4 paths (one per design family) chosen once per sample were slower
  // at x16 than this branch, which the predictor always gets right.
  template <class L, class C = DriveConfig, class OC = Options>
  [[gnu::always_inline]] static State<L> rhs(const C& cfg, const OC& oc, const Coeffs<L>& mc,
                                             const Params<L>& g, const State<L>& y, const ObserverInputs<L>& in,
                                             const Estimate<L>& e0) {
    const L zero = splat<L>(0.0);
    const bool filt_s = oc.filter == FilterPlace::s_omega;
    const bool held = oc.inputs == SpeedLawInputs::held;
    // Built field by field: a zero-initialised aggregate becomes a memset call.
    State<L> d;
    d.omega = zero;
    d.s_filt = zero;
    d.omega_filt = zero;
    // error_held: the stage sees e[k] = i^[k] - i[k] whatever i^ does.
    const bool e_held = cfg.observer_current == ObserverCurrent::error_held;
    const Vec2<L> e = e_held ? e0.i - in.i_meas : y.i - in.i_meas;
    const Vec2<L> i_meas = e_held ? y.i - e : in.i_meas;
    const L s_now = s_omega(e, y.psi);
    L om = y.omega;
    L s_used = filt_s ? e0.s_filt : e0.s_omega;
    if (!held) s_used = filt_s ? y.s_filt : s_now;
    if constexpr (kKind == ObserverKind::afo) {
      if (oc.pi_law) om = pi_speed(oc, mc, g, y, cross_error(e, y.psi), in, s_used);
    }
    if constexpr (kKind == ObserverKind::nafo) {
      if (!held) {
        const L kc_term = g.k_c * detail::kf_multiplier(oc, g, y.omega_filt, in.omega_ref, y.k_f) * s_used;
        const L alg = detail::nafo_speed(oc, g, cross_error(e, y.psi), kc_term, y.psi);
        om = oc.filter == FilterPlace::speed ? y.omega_filt : alg;
        d.omega_filt = g.filter_bw * (alg - y.omega_filt);
      }
    }
    if (oc.gain == GainDesign::paper)
      observer_electrical_rhs(mc, g, y.i, y.psi, om, in.u, i_meas, d.i, d.psi);
    else
      observer_electrical_rhs(mc, designed_gain(oc.gain, mc, g, om), y.i, y.psi, om, in.u, i_meas, d.i, d.psi);
    if constexpr (kKind == ObserverKind::afo) d.omega = speed_law(oc, mc, g, y, e, in, om, s_used);
    if (!held && filt_s) d.s_filt = g.filter_bw * (s_now - y.s_filt);
    d.k_f = zero;
    return d;
  }

  template <class L, class C = DriveConfig, class OC = Options>
  [[gnu::always_inline]] static State<L> advance(const C& cfg, const OC& oc, const Coeffs<L>& mc,
                                                 const Params<L>& g, const State<L>& o, const ObserverInputs<L>& in,
                                                 const Estimate<L>& e0) {
    const L zero = splat<L>(0.0);
    const bool paper = oc.gain == GainDesign::paper;
    State<L> on = o;
    switch (oc.method) {
      case ObserverMethod::rk4:
        if (cfg.observer_current == ObserverCurrent::interpolated)
          on = rk4_step<L>(o, in.h, [&](const L& tau, const State<L>& y) { return rhs<L>(cfg, oc, mc, g, y, in.at(tau), e0); });
        else
          on = rk4_step<L>(o, in.h, [&](const L&, const State<L>& y) { return rhs<L>(cfg, oc, mc, g, y, in, e0); });
        break;
      case ObserverMethod::euler:
        on = o + in.h * rhs<L>(cfg, oc, mc, g, o, in, e0);
        break;
      case ObserverMethod::exact_hold: {
        // Electrical part exact with omega frozen; the adaptation integrator by
        // forward Euler from the sample's start, as on a DSP.
        const L& omega_hat = e0.omega;
        if (paper) {
          const Complex2x2<L> mm = observer_matrix(mc, g, omega_hat);
          const Vec2<L> b1 = mc.a4 * in.u + g.c_alpha * in.i_meas;
          const Vec2<L> b2 = g.c_psi1 * in.i_meas + (g.c_psi * omega_hat) * j(in.i_meas);
          linear_hold_step(mm, b1, b2, on.i, on.psi, in.h, oc.hold_terms);
        } else {
          const ComplexGain<L> kg = designed_gain(oc.gain, mc, g, omega_hat);
          linear_hold_step(observer_matrix(mc, kg, omega_hat), mc.a4 * in.u + cmul(kg.k_i, in.i_meas),
                           cmul(kg.k_psi, in.i_meas), on.i, on.psi, in.h, oc.hold_terms);
        }
        if constexpr (kKind == ObserverKind::afo) {
          const L s_used0 = oc.filter == FilterPlace::s_omega ? e0.s_filt : e0.s_omega;
          on.omega = o.omega + in.h * speed_law(oc, mc, g, o, o.i - in.i_meas, in, o.omega, s_used0);
        }
        break;
      }
    }
    if constexpr (kKind == ObserverKind::nafo) {
      if (oc.inputs == SpeedLawInputs::held) on.omega = o.omega;  // recomputed from the state at the next sample
    }
    (void)zero;
    return on;
  }

  // The freeze of a diverged lane, field by field: the generic element loop
  // (select_all) kept the state in memory, which was slower at x16.
  template <class L>
  [[gnu::always_inline]] static State<L> select(const mask_t<L>& m, const State<L>& a, const State<L>& b) {
    return {imr::select(m, a.i, b.i),         imr::select(m, a.psi, b.psi),
            imr::select(m, a.omega, b.omega), imr::select(m, a.s_filt, b.s_filt),
            imr::select(m, a.omega_filt, b.omega_filt), imr::select(m, a.k_f, b.k_f)};
  }

  // Held (not states): the sign k_f of the sign rules (piecewise constant),
  // the NAFO's speed when it is algebraic (recomputed from i^, psi^ at every
  // sample).
  static int layout(const DriveConfig&, const Options& oc, StateElem* out) {
    using S = State<double>;
    int n = 0;
    out[n++] = {IMR_ELEM(S, i.a), ElemKind::pair};
    out[n++] = {IMR_ELEM(S, psi.a), ElemKind::pair, true};
    if (kKind == ObserverKind::afo)
      out[n++] = {IMR_ELEM(S, omega), ElemKind::scalar};
    else if (oc.filter == FilterPlace::speed)
      out[n++] = {IMR_ELEM(S, omega_filt), ElemKind::scalar};
    else if (oc.kf == KfMode::omega_hat)
      out[n++] = {IMR_ELEM(S, omega), ElemKind::scalar};  // k_f reads the previous sample's speed
    if (oc.filter == FilterPlace::s_omega) out[n++] = {IMR_ELEM(S, s_filt), ElemKind::scalar};
    return n;
  }

 private:
  // Kubota's PI law: the speed the model and the controller use is the
  // integrator plus the proportional part on the same bracket (k_f from the
  // integrator's speed where it is omega_hat, to keep the law explicit).
  template <class L, class OC>
  [[gnu::always_inline]] static L pi_speed(const OC& oc, const Coeffs<L>& mc, const Params<L>& g,
                                           const State<L>& y, const L& ex, const ObserverInputs<L>& in,
                                           const L& s_used) {
    const L kc_term = g.k_c * detail::kf_multiplier(oc, g, y.omega, in.omega_ref, y.k_f) * s_used;
    return y.omega - (g.gamma_p * mc.a3) * (ex + kc_term);
  }
  template <class L, class OC>
  [[gnu::always_inline]] static L speed_law(const OC& oc, const Coeffs<L>& mc, const Params<L>& g,
                                            const State<L>& y, const Vec2<L>& e, const ObserverInputs<L>& in,
                                            const L& om, const L& s_used) {
    const L kc_term = g.k_c * detail::kf_multiplier(oc, g, om, in.omega_ref, y.k_f) * s_used;
    return afo_speed_law(mc, g, cross_error(e, y.psi), om, kc_term);
  }
};

using FullOrderAfo = FullOrder<ObserverKind::afo>;
using FullOrderNafo = FullOrder<ObserverKind::nafo>;

// The study's rules for the full-order observers' keys: which keys apply to
// which design, the shift angle's constraints, Remark 4's filter bandwidth by
// name, the discretization's current input and the reading preset.
template <ObserverKind kKind>
void FullOrder<kKind>::check_keys(ObserverKeyTable& t) {
  const auto text = [](double x, bool shortest) {
    if (!shortest) {
      std::ostringstream o;
      o.precision(12);
      o << x;
      return o.str();
    }
    if (x == 0) return std::string("0");
    char buf[64];
    return std::string(buf, std::to_chars(buf, buf + sizeof buf, x).ptr);
  };
  const auto name_of = [](int key, double v) { return std::string(choice_name(kFullOrderKeys[std::size_t(key)], v)); };
  if (t.get("gamma_p") != 0) {
    if (kKind == ObserverKind::nafo)
      t.refuse("gamma_p", "a proportional part of the AFO's speed law (21); the NAFO's speed (48) is algebraic");
    else if (t.get("gamma1") != 0)
      t.refuse("gamma_p", "the PI speed law is offered without the leakage gamma1 (gamma1 = " + text(t.get("gamma1"), true) + ")");
  }
  // A design's own keys next to another design would be silently ignored.
  const GainDesign gain = GainDesign(int(t.get("gain")));
  const auto only_with = [&](GainDesign d, std::initializer_list<const char*> keys) {
    for (const char* k : keys)
      if (t.given(k) && gain != d)
        t.refuse(k, "applies to gain = \"" + name_of(fo_key::gain, double(d)) + "\" only (gain is \"" +
                        name_of(fo_key::gain, double(gain)) + "\")");
  };
  only_with(GainDesign::paper, {"c_alpha", "c_psi", "c_psi1"});
  only_with(GainDesign::kubota, {"pole_factor"});
  only_with(GainDesign::inverse_gamma, {"lambda_s", "lambda_s_im", "lambda_r", "lambda_r_im"});
  only_with(GainDesign::hinkkanen_luomi, {"lambda0", "omega_lambda"});
  only_with(GainDesign::sangwongwanich, {"kappa"});
  // The rotated-error speed law: its k_f is the sign the angle follows,
  // "sign_hat" unless given beside it.
  if (const double phi = t.get("shift_angle"); phi != 0) {
    const std::string why = t.given("shift_angle") ? "" : " (shift_angle = " + text(phi, false) +
                                                             " is inherited from [observer]; set it to 0 here to give this key)";
    if (kKind != ObserverKind::afo)
      t.refuse("shift_angle", "rotates the AFO's adaptation error; the NAFO's speed (48) is algebraic (kind = \"nafo\")" + why);
    if (t.given("k_c")) t.refuse("k_c", "shift_angle sets k_c = tan(shift_angle); give one of the two" + why);
    if (t.given("shift_angle") && !t.given("k_f")) t.set("k_f", double(KfMode::sign_hat));
    const KfMode kf = KfMode(int(t.get("k_f")));
    if (kf != KfMode::sign_hat && kf != KfMode::sign_ref && kf != KfMode::constant)
      t.refuse("k_f", "with shift_angle, k_f is the sign the angle follows: \"sign_hat\", \"sign_ref\" or \"const\"" + why);
    if (kf == KfMode::constant && t.get("k_f_const") != 1)
      t.refuse("k_f_const", "with shift_angle the angle carries its own sign; k_f_const must stay 1" + why);
  }
  const FilterPlace filter = FilterPlace(int(t.get("filter")));
  if (filter == FilterPlace::speed && kKind == ObserverKind::afo)
    t.refuse("filter", "\"speed\" filters the NAFO's algebraic speed; an AFO takes \"none\" or \"s_omega\"");
  // Remark 4's bandwidth by name, from the nominal model: "simulation" 1/T_i
  // = 1/(a3 psi^2), "laboratory" 1/T_i = 0.01 a3, "table2" 1/T_i = 0.01
  // (Table II's upper value); filter_reading says whether 1/T_i is the
  // bandwidth or T_i is. Unless named, the filter's place chooses
  // (studies/README.md, "remark4.toml"): s_omega "laboratory", the NAFO's
  // whole speed "table2"; the name in force is recorded where a filter runs.
  if (const double bw = t.get("filter_bandwidth"); bw > 0) {
    if (t.given("filter_reading"))
      t.refuse("filter_reading", "applies to a named filter_bandwidth (\"simulation\", \"laboratory\", \"table2\"); a number is the bandwidth itself");
  } else {
    const bool by_place = !t.given("filter_bandwidth") && bw == 0;
    const bool filtered = filter != FilterPlace::none;
    const int name = by_place ? (filter == FilterPlace::speed ? 2 : 1) : int(-1 - bw);
    if (!t.given("filter_bandwidth") && (!by_place || filtered)) t.record("filter_bandwidth", -1.0 - name);
    const double inv_ti = name == 0 ? 1.0 / (t.nominal_a3() * t.psi_sq_ref()) : name == 1 ? 0.01 * t.nominal_a3() : 0.01;
    const double value = t.get("filter_reading") == 0 ? inv_ti : 1.0 / inv_ti;
    t.set("filter_bandwidth_value", value);
    if (!by_place || filtered) t.record("filter_bandwidth_value", value);
  }
  // exact_hold solves the sample with i[k] held: it implies "held" unless told otherwise.
  const ObserverMethod method = ObserverMethod(int(t.get("method")));
  if (t.given("hold_terms")) {
    if (method != ObserverMethod::exact_hold)
      t.refuse("hold_terms", "applies to method = \"exact_hold\" only (method is \"" + name_of(fo_key::method, double(method)) + "\")");
    else if (t.get("hold_terms") != std::floor(t.get("hold_terms")))
      t.refuse("hold_terms", "a whole number of series terms (got " + text(t.get("hold_terms"), true) + ")");
  }
  if (method == ObserverMethod::exact_hold && t.current_input() != ObserverCurrent::held) {
    if (t.given("current_input"))
      t.refuse("current_input", "method = \"exact_hold\" solves the sample with i[k] held; it takes current_input = \"held\" (got \"" +
                                    std::string(kObserverCurrentNames[int(t.current_input())]) + "\")");
    t.set_current_input(ObserverCurrent::held);
  }
  if (method == ObserverMethod::euler && t.current_input() == ObserverCurrent::continuous)
    t.refuse(t.given("current_input") ? "current_input" : "method",
             "current_input = \"continuous\" integrates the observer with the plant by RK4; it takes method = \"rk4\"");
  // The reading preset expands to the two signs; keys given beside it win.
  const bool literal = t.get("reading") == 1;
  if (!t.given("nafo_sign")) t.set("nafo_sign", literal ? 1 : -1);
  if (!t.given("kf_rule_sign")) t.set("kf_rule_sign", literal ? -1 : 1);
}

}  // namespace imr
