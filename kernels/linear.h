// Linearized stability: the one-sample map of exactly what the
// kernel runs, written in coordinates rotating with the synchronous
// frequency, its fixed point solved by Newton, and its spectrum. Jacobians
// come from running drive_step on the dual-number lane; nothing here
// differentiates the kernel by hand. The continuous-time estimator matrix
// written from first principles, and the paper's printed (53), live in
// kernels/linear_paper.h as cross-checks. Notes: kernels/LINEAR.md.
//
// Host-side code (Eigen, no threads, no allocation beyond Eigen's fixed-max
// matrices): one call per map cell.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <complex>
#include <cstddef>
#include <functional>
#include <vector>

#include "kernels/instance.h"
#include "kernels/linear_names.h"
#include "kernels/linear_paper.h"
#include "kernels/observers.h"

namespace imr {

// ---- what is analysed --------------------------------------------------------

enum class Analysis {
  estimator,    // observer driven by the true plant (sensored controller): (51)-(53)
  closed_loop,  // plant + controller + observer, sensorless
};

// The operating point of a cell. Dynamometer mode: `speed` is the imposed
// rotor speed and `torque` the torque reference. Speed mode: `speed` is the
// speed reference and `torque` the load torque.
struct OperatingPoint {
  double speed = 0, torque = 0;
};

struct LinearOptions {
  Analysis analysis = Analysis::estimator;
  // Classification band on max_real = ln(spectral radius)/Ts, in 1/(p.u.
  // time). 0 (default): each cell's own accuracy of max_real
  // (LinearResult::tolerance, from the dominant eigenvalue's condition
  // number); > 0: that fixed band for every cell.
  double tol = 0;
  // A sign rule's argument closer to zero than this (or inside the rule's
  // hysteresis band) puts the equilibrium on the discontinuity.
  double discontinuity_tol = 1e-7;
  int max_newton = 40;
  // A fixed point whose speed estimate is further than this from the true
  // speed is another branch, not this operating point's equilibrium.
  double max_bias = 0.5;
  double newton_tol = 1e-11;  // on the step and the residual (max norm)
  bool check_limits = true;   // classify cells beyond |T| or |u| limits as out_of_range
};

// ---- the state vector of the map ---------------------------------------------

inline constexpr int kMaxState = 23;

enum class StateGroup { plant, control, observer };

// Which elements of DriveState form the map's state, in order. Rotating
// pairs (space vectors) come as (a, b) at consecutive positions; the
// observer's elements are last and contiguous.
struct StateLayout {
  int n = 0;
  int elem[kMaxState]{};        // index into DriveState seen as an array of lanes
  bool pair_a[kMaxState]{};     // first component of a rotating pair (b follows)
  StateGroup group[kMaxState]{};
  int obs_first = 0, obs_count = 0;
  int phase = 0;                // state index fixed to zero (the phase condition)
};

namespace lin_detail {

template <class M>
constexpr int elem_of(std::size_t offset) {
  return int(offset / sizeof(double));
}
using DS = DriveState<double>;
inline constexpr int kPlantIa = elem_of<DS>(offsetof(DS, plant.i.a));
inline constexpr int kPlantPsiA = elem_of<DS>(offsetof(DS, plant.psi.a));
inline constexpr int kPlantOmega = elem_of<DS>(offsetof(DS, plant.omega));
// The observer's elements start here whatever the observer (DriveState
// puts it last).
inline constexpr int kObsFirst = elem_of<DS>(offsetof(DS, obs));
inline constexpr int kObsOmega = elem_of<DS>(offsetof(DS, obs.omega));
inline constexpr int kCtrlSpeed = elem_of<DS>(offsetof(DS, ctrl.i_speed));
inline constexpr int kCtrlX12 = elem_of<DS>(offsetof(DS, ctrl.i_x12));
inline constexpr int kCtrlFlux = elem_of<DS>(offsetof(DS, ctrl.i_flux));
inline constexpr int kCtrlX22 = elem_of<DS>(offsetof(DS, ctrl.i_x22));
inline constexpr int kCtrlUPrevA = elem_of<DS>(offsetof(DS, ctrl.u_prev.a));
inline constexpr int kStateElems = int(sizeof(DS) / sizeof(double));

template <class L>
inline L variable(double v, int k) {
  if constexpr (is_dual_v<L>)
    return L::variable(v, k);
  else
    return L(v);
}
template <class L>
inline double value_of(const L& x) {
  if constexpr (is_dual_v<L>)
    return x.v;
  else
    return double(x);
}
template <class L>
inline void cos_sin(const L& th, L& c, L& s) {
  if constexpr (is_dual_v<L>) {
    const double cv = std::cos(th.v), sv = std::sin(th.v);
    c = L(cv, th.d * (-sv));
    s = L(sv, th.d * cv);
  } else {
    c = std::cos(th);
    s = std::sin(th);
  }
}

template <class O, class L>
inline void step_once(BlockFor<L, O>& b, const DriveConfig& cfg) {
  NoTrace sink;
  drive_step<L, O, NoTrace>(b, cfg, 0, sink);
}
}  // namespace lin_detail

// The state of the map for a configuration and an analysis. Held fixed (not
// states): the imposed speed (dynamometer), the held sign k_f of the sign
// rules (piecewise constant: zero derivative), metrics and profiles; the
// NAFO's speed when it is algebraic (it is recomputed from i^, psi^ at every
// sample); u_prev unless it is read (delay = 1 or rule (49)).
inline StateLayout make_layout(const InstanceSpec& spec, const DriveConfig& cfg, Analysis analysis) {
  using namespace lin_detail;
  StateLayout l;
  auto pair = [&](int e, StateGroup g) {
    l.elem[l.n] = e, l.pair_a[l.n] = true, l.group[l.n] = g, ++l.n;
    l.elem[l.n] = e + 1, l.pair_a[l.n] = false, l.group[l.n] = g, ++l.n;
  };
  auto scalar = [&](int e, StateGroup g) { l.elem[l.n] = e, l.pair_a[l.n] = false, l.group[l.n] = g, ++l.n; };
  pair(kPlantIa, StateGroup::plant);
  pair(kPlantPsiA, StateGroup::plant);
  if (cfg.mode == ControlMode::speed) scalar(kPlantOmega, StateGroup::plant);
  if (cfg.mode == ControlMode::speed) scalar(kCtrlSpeed, StateGroup::control);
  scalar(kCtrlX12, StateGroup::control);
  scalar(kCtrlFlux, StateGroup::control);
  scalar(kCtrlX22, StateGroup::control);
  (void)analysis;
  l.obs_first = l.n;
  int phase = -1;
  with_observer(spec.observer, [&]<class O>() {
    StateElem e[kMaxObserverElems];
    const int m = O::layout(cfg, O::options(spec.observer_keys.data()), e);
    for (int k = 0; k < m; ++k) {
      if (e[k].kind == ElemKind::pair) {
        if (e[k].phase) phase = l.n + 1;
        pair(kObsFirst + e[k].elem, StateGroup::observer);
      } else {
        scalar(kObsFirst + e[k].elem, StateGroup::observer);
      }
    }
  });
  l.obs_count = l.n - l.obs_first;
  // psi.b of the plant / the observer's phase pair (its flux).
  l.phase = analysis == Analysis::estimator || phase < 0 ? 3 : phase;
  return l;
}

// u_prev enters the state (before the observer block) when it is read.
inline StateLayout make_layout(const InstanceSpec& spec, const DriveConfig& cfg, Analysis analysis,
                               bool u_prev_is_state) {
  StateLayout l = make_layout(spec, cfg, analysis);
  if (!u_prev_is_state) return l;
  StateLayout m;
  m.n = 0;
  for (int k = 0; k < l.obs_first; ++k) {
    m.elem[m.n] = l.elem[k], m.pair_a[m.n] = l.pair_a[k], m.group[m.n] = l.group[k], ++m.n;
  }
  m.elem[m.n] = lin_detail::kCtrlUPrevA, m.pair_a[m.n] = true, m.group[m.n] = StateGroup::control, ++m.n;
  m.elem[m.n] = lin_detail::kCtrlUPrevA + 1, m.pair_a[m.n] = false, m.group[m.n] = StateGroup::control, ++m.n;
  m.obs_first = m.n;
  for (int k = l.obs_first; k < l.n; ++k) {
    m.elem[m.n] = l.elem[k], m.pair_a[m.n] = l.pair_a[k], m.group[m.n] = l.group[k], ++m.n;
  }
  m.obs_count = l.obs_count;
  m.phase = l.phase < l.obs_first ? l.phase : l.phase + 2;
  return m;
}

// ---- the map ------------------------------------------------------------------

using MatX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxState + 1, kMaxState + 1>;
using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxState + 1, 1>;

// One cell's map, prepared: the instance at the operating point, the
// configuration (metrics off, divergence freezing off), the layout and the
// analytic warm start.
struct CellMap {
  InstanceSpec spec;
  DriveConfig cfg;
  StateLayout lay;
  Analysis analysis = Analysis::estimator;
  OperatingPoint op;
  VecX z0;          // warm start (analytic steady state, observer = plant)
  double omega_s0;  // analytic synchronous frequency
  SteadyState<double> ss;
};

inline CellMap make_cell_map(const InstanceSpec& spec_in, const DriveConfig& cfg_in, const OperatingPoint& op,
                             Analysis analysis) {
  CellMap c;
  c.spec = spec_in;
  c.cfg = cfg_in;
  c.analysis = analysis;
  c.op = op;
  c.cfg.noise = false;
  c.cfg.window_start = LONG_MAX;  // no metrics
  c.cfg.window_mid = LONG_MAX;
  c.cfg.diverge_error = 1e150;    // never freeze
  c.spec.p.sensored = analysis == Analysis::estimator ? 1.0 : 0.0;
  start_at_operating_point(c.spec, op.speed, op.torque, 0, 0);
  prepare(c.spec, c.cfg.Ts);
  bool reads_u_prev = c.spec.p.control.delay > 0.5;
  with_observer(c.spec.observer, [&]<class O>() {
    if constexpr (requires { O::Linear::reads_last_command(O::options(nullptr)); })
      reads_u_prev = reads_u_prev || O::Linear::reads_last_command(O::options(c.spec.observer_keys.data()));
  });
  c.lay = make_layout(c.spec, c.cfg, analysis, reads_u_prev);
  c.ss = steady_state(c.spec.plant_machine, op.speed, op.torque, c.spec.p.control.x21_ref);
  c.omega_s0 = c.ss.omega_s;
  c.z0.resize(c.lay.n);
  with_observer(c.spec.observer, [&]<class O>() {
    // The observer's own initial state, as load_lane makes it from the spec.
    const auto b = make_block<double, O>({c.spec});
    const auto x0 = leaf_pointers<double>(b.x);
    for (int k = 0; k < c.lay.n; ++k) c.z0[k] = *x0[std::size_t(c.lay.elem[k])];
  });
  return c;
}

// The map (z, omega_s) -> F: load z into the state (rotating frame at angle
// 0 = the stationary frame at this sample), run one drive_step, rotate the
// result back by omega_s*Ts. On the dual lane, direction k < n is z[k] and
// direction n is omega_s.
template <class O, class L>
inline void eval_map_lane(BlockFor<L, O>& b, const DriveState<L, O::template State>& x_base, const CellMap& c,
                          const double* z, double omega_s, L* out) {
  using namespace lin_detail;
  const StateLayout& l = c.lay;
  b.x = x_base;
  b.active = true;
  const auto leaves = leaf_pointers<L>(b.x);
  const auto xs = [&](int e) -> L& { return *leaves[std::size_t(e)]; };
  for (int k = 0; k < l.n; ++k) xs(l.elem[k]) = variable<L>(z[k], k);
  const L theta = variable<L>(omega_s, l.n) * L(c.cfg.Ts);
  step_once<O>(b, c.cfg);
  L cs, sn;
  cos_sin(theta, cs, sn);
  for (int k = 0; k < l.n; ++k) {
    if (l.pair_a[k]) {
      const L a = xs(l.elem[k]), bb = xs(l.elem[k + 1]);
      out[k] = a * cs + bb * sn;
      out[k + 1] = bb * cs - a * sn;
      ++k;
    } else {
      out[k] = xs(l.elem[k]);
    }
  }
}

// The map on plain doubles (for finite differences and simulations).
inline VecX map_value(const CellMap& c, const VecX& z, double omega_s) {
  VecX f(c.lay.n);
  with_observer(c.spec.observer, [&]<class O>() {
    auto b = make_block<double, O>({c.spec});
    const auto xb = b.x;
    double out[kMaxState];
    eval_map_lane<O, double>(b, xb, c, z.data(), omega_s, out);
    for (int k = 0; k < c.lay.n; ++k) f[k] = out[k];
  });
  return f;
}

// Value and Jacobian n x (n+1) (last column: d/d omega_s) from the dual lane.
struct MapJacobian {
  VecX f;
  MatX J;
};

namespace lin_detail {
template <int N, class O>
struct DualMapper {
  BlockFor<Dual<N>, O> b;
  DriveState<Dual<N>, O::template State> xb;
  explicit DualMapper(const CellMap& c) : b(make_block<Dual<N>, O>({c.spec})), xb(b.x) {}
  void eval(const CellMap& c, const VecX& z, double omega_s, MapJacobian& r) {
    Dual<N> out[kMaxState];
    eval_map_lane<O, Dual<N>>(b, xb, c, z.data(), omega_s, out);
    const int n = c.lay.n;
    r.f.resize(n);
    r.J.resize(n, n + 1);
    for (int i = 0; i < n; ++i) {
      r.f[i] = out[i].v;
      for (int k = 0; k <= n; ++k) r.J(i, k) = out[i].d[k];
    }
  }
};
}  // namespace lin_detail

// Runs `fn(mapper)` with a dual width that holds n + 1 directions.
template <class Fn>
inline void with_dual_mapper(const CellMap& c, Fn&& fn) {
  // The smallest layout (dynamometer, NAFO) has 11 states: 12 directions.
  const int dirs = c.lay.n + 1;
  with_observer(c.spec.observer, [&]<class O>() {
    if (dirs <= 16) {
      lin_detail::DualMapper<16, O> m(c);
      fn(m);
    } else {
      lin_detail::DualMapper<24, O> m(c);
      fn(m);
    }
  });
}

inline MapJacobian map_jacobian(const CellMap& c, const VecX& z, double omega_s) {
  MapJacobian r;
  with_dual_mapper(c, [&](auto& m) { m.eval(c, z, omega_s, r); });
  return r;
}

// ---- the result ----------------------------------------------------------------

inline constexpr int kMaxEig = kMaxState;

struct LinearResult {
  LinearClass cls = LinearClass::no_equilibrium;
  bool equilibrium = false;    // Newton converged to a finite fixed point
  bool continuation = false;   // found by continuation from the exact model (see linearize)
  int newton_iterations = 0;
  double residual = 0;         // max norm of F(z*) - z* at the fixed point
  // Spectrum: the observer block (estimator) or the closed loop with the
  // rotation's eigenvalue 1 removed. Sorted by decreasing modulus.
  int n_eig = 0;
  std::array<std::complex<double>, kMaxEig> z{};  // discrete-time eigenvalues (per sample)
  std::array<std::complex<double>, kMaxEig> s{};  // log(z)/Ts: continuous-time equivalents
  double spectral_radius = 0;  // max |z|
  double max_real = 0;         // ln(spectral_radius)/Ts = max Re(s), 1/(p.u. time)
  double least_damping = 1;    // min over complex pairs of -Re(s)/|s| (1 if no pair)
  double least_damping_freq = 0;  // |Im(s)| of that pair, rad per p.u. time
  double invariance_residual = 0; // closed loop: |J v - v| for the rotation generator v
  // The accuracy of max_real, 1/(p.u. time): the band the class uses
  // (LinearOptions::tol, or the bound below when that is 0).
  double tolerance = 0;
  double condition = 0;  // condition number of the dominant eigenvalue(s)
  // Equilibrium.
  double omega = 0;       // true rotor speed
  double omega_hat = 0;   // the estimate the drive uses
  double speed_bias = 0;  // omega_hat - omega
  double omega_s = 0;     // synchronous frequency (rad per p.u. time)
  double torque = 0;      // plant electromagnetic torque
  double cross_err = 0;   // i~ x psi^ at the sample instant (adaptation bracket)
  double s_omega = 0;     // i~ . psi^ (29)
  double sign_arg = 0;    // the argument of the sign rule in use (0 if none)
  // The adaptation loop (speed loop opened), from the continuous estimator
  // model at this equilibrium (kernels/linear_paper.h): DC gain of the
  // transfer function from speed error to the adaptation bracket; the
  // adaptation is locally stable at low frequency only where it is positive.
  double dc_gain = 0;
  int dc_sign = 0;
  DriveState<double> x{};  // the equilibrium, at a sample instant, in the phase-condition frame
  VecX fixed_point;        // the map's state there (StateLayout order): a warm start for a neighbour
};

namespace lin_detail {

// A first-order bound on the error of max_real: the dominant eigenvalue
// moves by at most its condition number kappa = |x| |y| / |y^H x| times the
// error of the matrix, which is rounding of the dual-number Jacobian and of
// the similarity transform (16 n u |M|) plus what the fixed point's own
// inaccuracy leaves in it (`matrix_error`, relative); max_real =
// ln(rho)/Ts then moves by kappa |dM| / (rho Ts). A defective dominant
// eigenvalue (kappa infinite) gives an infinite bound: marginal.
inline void accuracy_bound(LinearResult& r, const MatX& M, const Eigen::EigenSolver<MatX>& es, double Ts,
                           double matrix_error) {
  const int m = int(M.rows());
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  double kappa = std::numeric_limits<double>::infinity();
  if (lu.isInvertible()) {
    const Eigen::MatrixXcd W = lu.inverse();  // rows: left eigenvectors, y_k^H x_k = 1
    kappa = 1;
    for (int k = 0; k < m; ++k)
      if (std::abs(es.eigenvalues()[k]) >= r.spectral_radius * (1 - 1e-9))
        kappa = std::max(kappa, V.col(k).norm() * W.row(k).norm());
  }
  const double norm = M.norm();
  const double dM = norm * (16.0 * m * std::numeric_limits<double>::epsilon() + matrix_error);
  r.condition = kappa;
  r.tolerance = r.spectral_radius > 1e-300 ? kappa * dM / (r.spectral_radius * Ts) : std::numeric_limits<double>::infinity();
  if (!std::isfinite(r.tolerance)) r.tolerance = std::numeric_limits<double>::infinity();
}

inline void fill_spectrum(LinearResult& r, const MatX& M, double Ts, double matrix_error = 0) {
  const int m = int(M.rows());
  r.n_eig = m;
  if (m == 0) return;
  Eigen::EigenSolver<MatX> es(M, true);
  std::array<std::complex<double>, kMaxEig> ev{};
  for (int k = 0; k < m; ++k) ev[k] = es.eigenvalues()[k];
  std::sort(ev.begin(), ev.begin() + m, [](auto a, auto b) { return std::abs(a) > std::abs(b); });
  r.spectral_radius = 0;
  r.least_damping = 1;
  r.least_damping_freq = 0;
  for (int k = 0; k < m; ++k) {
    r.z[k] = ev[k];
    const double mod = std::abs(ev[k]);
    r.s[k] = mod > 1e-300 ? std::log(ev[k]) / Ts : std::complex<double>(-std::numeric_limits<double>::infinity(), 0);
    r.spectral_radius = std::max(r.spectral_radius, mod);
    const double im = std::fabs(r.s[k].imag());
    if (im > 1e-9 && std::isfinite(r.s[k].real())) {
      const double zeta = -r.s[k].real() / std::abs(r.s[k]);
      if (zeta < r.least_damping) r.least_damping = zeta, r.least_damping_freq = im;
    }
  }
  r.max_real = r.spectral_radius > 1e-300 ? std::log(r.spectral_radius) / Ts
                                          : -std::numeric_limits<double>::infinity();
  accuracy_bound(r, M, es, Ts, matrix_error);
}

}  // namespace lin_detail

// Newton on F(z, omega_s) - z = 0 with the phase condition z[phase] = 0.
// Returns false if it did not converge. `z`, `omega_s` in/out; `jac` is the
// map's Jacobian at the solution (to Newton's last step).
inline bool solve_fixed_point(const CellMap& c, VecX& z, double& omega_s, MapJacobian& jac, int max_iter,
                              double tol, int* iterations = nullptr, double* residual = nullptr) {
  const int n = c.lay.n;
  bool ok = false;
  int it = 0;
  double res = 0;
  with_dual_mapper(c, [&](auto& m) {
    MatX A(n + 1, n + 1);
    VecX rhs(n + 1);
    for (it = 0; it < max_iter; ++it) {
      m.eval(c, z, omega_s, jac);
      A.setZero();
      A.topLeftCorner(n, n + 1) = jac.J;
      for (int k = 0; k < n; ++k) A(k, k) -= 1.0;
      A(n, c.lay.phase) = 1.0;
      rhs.head(n) = jac.f - z;
      rhs[n] = z[c.lay.phase];
      res = rhs.head(n).cwiseAbs().maxCoeff();
      if (!std::isfinite(res)) break;
      VecX dy = A.partialPivLu().solve(-rhs);
      if (!dy.allFinite()) break;
      // Trust region: a step beyond 0.1 p.u. is shortened, so Newton stays on
      // the operating point's branch rather than jumping to a far root.
      const double big = dy.cwiseAbs().maxCoeff();
      if (big > 0.1) dy *= 0.1 / big;
      z += dy.head(n);
      omega_s += dy[n];
      if (dy.cwiseAbs().maxCoeff() < tol && res < 1e3 * tol) {
        ok = true;
        ++it;
        break;
      }
    }
    if (ok) m.eval(c, z, omega_s, jac);  // the Jacobian at the solution
  });
  if (ok) res = (jac.f - z).cwiseAbs().maxCoeff();
  if (iterations) *iterations = it;
  if (residual) *residual = res;
  return ok && res < 1e3 * tol;
}

// The spectrum the analysis reports, from the map's Jacobian (n x n part).
// Estimator: the observer block (the observer does not act on the plant,
// so the Jacobian is block-triangular). Closed loop: the quotient by the
// rotation generator v (J v = v by rotation invariance): in the basis
// [v, e_k (k != p)] with p the largest component of v, drop the first row
// and column. `pivot`: p, when given >= 0 (matrices of neighbouring fixed
// points compared entry by entry need one basis); set to the p used.
inline MatX analysed_matrix(const CellMap& c, const MatX& Jz, const VecX& z, double* invariance_residual,
                            int* pivot = nullptr) {
  const StateLayout& l = c.lay;
  const int n = l.n;
  if (c.analysis == Analysis::estimator) {
    if (invariance_residual) *invariance_residual = 0;
    return Jz.block(l.obs_first, l.obs_first, l.obs_count, l.obs_count);
  }
  VecX v = VecX::Zero(n);
  for (int k = 0; k < n; ++k)
    if (l.pair_a[k]) v[k] = -z[k + 1], v[k + 1] = z[k];
  if (invariance_residual) *invariance_residual = (Jz * v - v).cwiseAbs().maxCoeff() / v.cwiseAbs().maxCoeff();
  int p = 0;
  if (pivot && *pivot >= 0)
    p = *pivot;
  else
    v.cwiseAbs().maxCoeff(&p);
  if (pivot) *pivot = p;
  MatX Q = MatX::Identity(n, n);
  Q.col(p) = v;
  // Reorder so v is the first column.
  MatX P = MatX::Zero(n, n);
  P(0, p) = 1;
  for (int k = 0, r = 1; k < n; ++k)
    if (k != p) P(r++, k) = 1;
  const MatX Qo = Q * P.transpose();  // columns: v, then e_k (k != p)
  const MatX M = Qo.partialPivLu().solve(Jz * Qo);
  return M.bottomRightCorner(n - 1, n - 1);
}

// The equilibrium state of a fixed point z (into *x when given) and the
// speed the drive uses at that sample (what the next step's first line
// computes), with the observer's estimate in the full-order state's current,
// flux and speed (an observer's Linear::equilibrium gives its own).
inline double equilibrium_omega_hat(const CellMap& c, const VecX& z, DriveState<double>* x_out) {
  double omega_hat = 0;
  with_observer(c.spec.observer, [&]<class O>() {
    auto b = make_block<double, O>({c.spec});
    const auto xs = leaf_pointers<double>(b.x);
    for (int k = 0; k < c.lay.n; ++k) *xs[std::size_t(c.lay.elem[k])] = z[k];
    if (c.cfg.mode == ControlMode::dynamometer) b.x.plant.omega = c.op.speed;
    DriveState<double> x = c.spec.x0;
    x.plant = b.x.plant;
    x.ctrl = b.x.ctrl;
    const Vec2<double> i_meas = measure_current<double, false>(c.spec.p.sensors, b.x.plant.i, b.noise_key, 0);
    const ObserverInputs<double> in{i_meas, {0, 0}, b.x.ctrl.u_prev, c.op.speed, c.cfg.Ts, {0, 0}};
    if constexpr (requires { O::Linear::equilibrium(c.cfg, b.opt, b.p.model, b.p.gains, b.x.obs, in); }) {
      x.obs = O::Linear::equilibrium(c.cfg, b.opt, b.p.model, b.p.gains, b.x.obs, in);
    } else {
      auto o = b.x.obs;
      const Estimate<double> e = O::template sample<double>(c.cfg, b.opt, b.p.model, b.p.gains, o, in);
      x.obs = {};
      x.obs.i = e.i, x.obs.psi = e.psi, x.obs.omega = e.omega, x.obs.omega_filt = e.omega, x.obs.k_f = 1;
    }
    omega_hat = x.obs.omega;
    if (x_out) *x_out = x;
  });
  return omega_hat;
}

inline constexpr int kContinuationSteps = 2;
inline constexpr int kSpeedSteps = 8;

inline bool same_machine(const MachineParams<double>& a, const MachineParams<double>& b) {
  return a.Rs == b.Rs && a.Rr == b.Rr && a.Lm == b.Lm && a.Ls == b.Ls && a.Lr == b.Lr;
}
inline MachineParams<double> lerp_machine(const MachineParams<double>& a, const MachineParams<double>& b, double t) {
  const auto f = [&](double x, double y) { return t == 1 ? y : x + t * (y - x); };
  return {f(a.Rs, b.Rs), f(a.Rr, b.Rr), f(a.Lm, b.Lm), f(a.Ls, b.Ls), f(a.Lr, b.Lr), f(a.J, b.J)};
}

// The equilibrium of the exact model (model = plant) at an operating point,
// from which linearize continues to a model error. Shared by every sample
// of a cell under parameter Monte Carlo (the plant is the same).
struct ExactStart {
  bool found = false;
  VecX z;
  double omega_s = 0;
  int newton_iterations = 0;
  double residual = 0;
};

inline bool near_operating_point(const CellMap& m, const VecX& z, bool ok, const LinearOptions& opt) {
  return ok && z.allFinite() && std::fabs(equilibrium_omega_hat(m, z, nullptr) - m.op.speed) <= opt.max_bias;
}

// `final_map`: the cell's own map when the spec is already exact (saves a
// make_cell_map); a stalled Newton there is judged by linearize. `jac_out`:
// the map's Jacobian at the solution.
inline ExactStart exact_start(const InstanceSpec& spec, const DriveConfig& cfg, const OperatingPoint& op,
                              const LinearOptions& opt, const CellMap* final_map = nullptr,
                              MapJacobian* jac_out = nullptr) {
  // - The NAFO's speed (48) (and the AFO's with the leakage gamma1: dw^/dt =
  //   -gamma a3 (eps + gamma1 w^) needs eps = -gamma1 w^) needs i~ != 0, so
  //   observer = plant is exact only at zero speed: ramp the operating point
  //   from op/kSpeedSteps to op (speed and torque together, so omega_s keeps
  //   its sign and the ramp never crosses omega_s = 0, where the fixed point
  //   is not isolated), carrying the observer's offset from the plant.
  bool biased = true;
  with_observer(spec.observer, [&]<class O>() {
    if constexpr (requires { O::Linear::exact_start_is_equilibrium(spec.observer_keys.data()); })
      biased = !O::Linear::exact_start_is_equilibrium(spec.observer_keys.data());
  });
  const int speed_steps = biased ? kSpeedSteps : 1;
  InstanceSpec exact = spec;
  exact.model_machine = spec.plant_machine;
  ExactStart e;
  VecX dz;
  double dws = 0;
  bool ok = true;
  MapJacobian jac;
  for (int k = 1; k <= speed_steps && ok; ++k) {
    const double t = double(k) / speed_steps;
    const OperatingPoint o = k == speed_steps ? op : OperatingPoint{op.speed * t, op.torque * t};
    const bool last = k == speed_steps && final_map;
    const CellMap ck = last ? *final_map : make_cell_map(exact, cfg, o, opt.analysis);
    if (k == 1) dz = VecX::Zero(ck.lay.n);
    e.z = ck.z0 + dz, e.omega_s = ck.omega_s0 + dws;
    int it = 0;
    ok = solve_fixed_point(ck, e.z, e.omega_s, jac, opt.max_newton, opt.newton_tol, &it, &e.residual);
    e.newton_iterations += it;
    if (!last) ok = near_operating_point(ck, e.z, ok, opt);
    dz = e.z - ck.z0, dws = e.omega_s - ck.omega_s0;
  }
  e.found = ok;
  if (jac_out) *jac_out = jac;
  return e;
}

namespace lin_detail {

// The torque beyond the drive's limit (in its model's terms) or the
// steady state's voltage beyond the circle.
inline bool beyond_limits(const CellMap& c) {
  const double tlim = c.spec.p.control.speed.limit * c.spec.p.model.lm_lr;
  return std::fabs(c.op.torque) > tlim * (1 + 1e-12) ||
         norm2(c.ss.u) > c.spec.p.control.u_max * c.spec.p.control.u_max;
}

// The cell without a fixed point on its branch. Where an eigenvalue of the
// map sits at 1 (a real pole crossing s = 0, e.g. the outer edge of the
// classical AFO's unstable band, or omega_s = 0 at no load) the fixed point
// is not isolated and Newton stalls: judged at the analytic warm start, such
// a cell is marginal, not missing.
inline void judge_without_equilibrium(const CellMap& c, const LinearOptions& opt, LinearResult& r) {
  r.equilibrium = false;
  r.cls = LinearClass::no_equilibrium;
  const MapJacobian j0 = map_jacobian(c, c.z0, c.omega_s0);
  const MatX M0 = analysed_matrix(c, j0.J.leftCols(c.lay.n), c.z0, nullptr);
  if (M0.allFinite()) {
    LinearResult t;
    fill_spectrum(t, M0, c.cfg.Ts);
    for (int k = 0; k < t.n_eig; ++k)
      if (std::abs(t.s[k]) <= 10 * std::max(opt.tol, 1e-3)) r.cls = LinearClass::marginal;
    r.n_eig = t.n_eig, r.z = t.z, r.s = t.s, r.spectral_radius = t.spectral_radius, r.max_real = t.max_real;
    r.least_damping = t.least_damping, r.least_damping_freq = t.least_damping_freq;
  }
}

// The cell at its fixed point (z, omega_s) with the map's Jacobian there:
// the equilibrium's readings, the spectrum and the class.
inline void judge_fixed_point(const CellMap& c, const LinearOptions& opt, const VecX& z, double ws,
                              const MapJacobian& jac, LinearResult& r) {
  const InstanceSpec& spec = c.spec;
  const OperatingPoint& op = c.op;
  if (!r.equilibrium || !z.allFinite()) {
    judge_without_equilibrium(c, opt, r);
    return;
  }
  r.fixed_point = z;
  r.omega_hat = equilibrium_omega_hat(c, z, &r.x);
  r.omega = r.x.plant.omega;
  r.speed_bias = r.omega_hat - r.omega;
  if (!(std::fabs(r.speed_bias) <= opt.max_bias)) {
    r.equilibrium = false;
    r.cls = LinearClass::no_equilibrium;
    return;
  }
  r.omega_s = ws;
  r.torque = torque(c.spec.p.plant, r.x.plant.psi, r.x.plant.i);
  const Vec2<double> e = r.x.obs.i - r.x.plant.i;
  r.cross_err = cross_error(e, r.x.obs.psi);
  r.s_omega = s_omega(e, r.x.obs.psi);
  // A sign rule's switching surface, and the adaptation loop's DC gain, where the observer has them.
  bool on_switching_surface = false;
  with_observer(spec.observer, [&]<class O>() {
    if constexpr (requires { typename O::Linear; }) {
      const auto b = make_block<double, O>({c.spec});
      const SwitchingRule sw = O::Linear::switching(b.opt, b.p.gains, r.x, op.speed);
      r.sign_arg = sw.argument;
      on_switching_surface = sw.rule && std::fabs(sw.argument) <= std::max(opt.discontinuity_tol, sw.band);
      const EstimatorPoint ep =
          O::Linear::estimator_point(b.opt, b.p.gains, r.x, r.omega, r.omega_hat, r.omega_s, r.sign_arg, op.speed);
      const double g0 = O::Linear::adaptation_tf(b.p.model, b.p.gains, b.opt, ep, {0.0, 0.0}).real();
      r.dc_gain = g0;
      r.dc_sign = g0 > 0 ? 1 : (g0 < 0 ? -1 : 0);
    }
  });

  const MatX Jz = jac.J.leftCols(c.lay.n);
  const MatX M = analysed_matrix(c, Jz, z, &r.invariance_residual);
  // The fixed point's inaccuracy: Newton's residual, and (closed loop) how
  // far the rotation's generator is from an eigenvector of the Jacobian.
  lin_detail::fill_spectrum(r, M, c.cfg.Ts, r.residual + r.invariance_residual);
  if (opt.tol > 0) r.tolerance = opt.tol;

  if (on_switching_surface) {
    r.cls = LinearClass::discontinuity;
  } else if (r.max_real > r.tolerance) {
    r.cls = LinearClass::unstable;
  } else if (r.max_real < -r.tolerance) {
    r.cls = LinearClass::stable;
  } else {
    r.cls = LinearClass::marginal;
  }
}

}  // namespace lin_detail

// One cell: equilibrium, spectrum, class and criteria. `start`: the exact
// model's equilibrium at this point (exact_start), when the caller has it.
inline LinearResult linearize(const InstanceSpec& spec, const DriveConfig& cfg, const OperatingPoint& op,
                              const LinearOptions& opt = {}, const ExactStart* start = nullptr) {
  LinearResult r;
  const CellMap c = make_cell_map(spec, cfg, op, opt.analysis);
  r.omega = op.speed;
  if (opt.check_limits && lin_detail::beyond_limits(c)) {
    r.cls = LinearClass::out_of_range;
    return r;
  }
  VecX z = c.z0;
  double ws = c.omega_s0;
  MapJacobian jac;
  // The operating point's own equilibrium is the one connected to an exact
  // warm start, followed there by continuation, each Newton warm-started
  // from the last. Newton from the analytic warm start (observer = plant)
  // alone can settle on another root: a far branch (bias -0.58, -31 p.u.) or
  // a spurious near one (bias -0.43, max Re(s) ~ +10: the NAFO at isolated
  // speeds 0.34..0.35, T = -0.74), which made the NAFO's headline number
  // jump (0.48, then 0.33 p.u.). First the exact model (exact_start), then
  // the model from the plant's parameters to the given ones in
  // kContinuationSteps steps (4 times as many if the branch is lost). A cell
  // is no_equilibrium where the branch is lost (a fold) or leaves
  // |bias| <= max_bias.
  const bool mismatch = !same_machine(spec.model_machine, spec.plant_machine);
  if (start && mismatch) {
    r.equilibrium = start->found;
    z = start->z, ws = start->omega_s;
  } else {
    const ExactStart e = exact_start(spec, cfg, op, opt, mismatch ? nullptr : &c, &jac);
    r.equilibrium = e.found;
    z = e.z, ws = e.omega_s;
    r.newton_iterations += e.newton_iterations;
    r.residual = e.residual;
  }
  if (mismatch && r.equilibrium) {
    // Then the model, from the plant's parameters to the given ones.
    r.continuation = true;
    const VecX z_exact = z;
    const double ws_exact = ws;
    InstanceSpec s = spec;
    for (int steps = kContinuationSteps; steps <= 4 * kContinuationSteps; steps *= 4) {
      z = z_exact, ws = ws_exact;
      bool ok = true;
      for (int k = 1; k <= steps && ok; ++k) {
        s.model_machine = lerp_machine(spec.plant_machine, spec.model_machine, double(k) / steps);
        const CellMap ck = k == steps ? c : make_cell_map(s, cfg, op, opt.analysis);
        int it = 0;
        ok = near_operating_point(
            ck, z, solve_fixed_point(ck, z, ws, jac, opt.max_newton, opt.newton_tol, &it, &r.residual), opt);
        r.newton_iterations += it;
      }
      r.equilibrium = ok;
      if (ok) break;
    }
  }
  lin_detail::judge_fixed_point(c, opt, z, ws, jac, r);
  return r;
}

// One cell whose fixed point is continued from `near`, the equilibrium of a
// neighbouring drive on a parameter path (a model or plant a little off
// this one's): Newton from its fixed point alone, no exact start. Following
// the branch in small steps keeps the operating point's own equilibrium
// where a fresh start could settle on another root (see linearize); where
// Newton fails or leaves |bias| <= max_bias the branch is lost here.
inline LinearResult linearize_from(const InstanceSpec& spec, const DriveConfig& cfg, const OperatingPoint& op,
                                   const LinearOptions& opt, const LinearResult& near) {
  LinearResult r;
  const CellMap c = make_cell_map(spec, cfg, op, opt.analysis);
  r.omega = op.speed;
  if (opt.check_limits && lin_detail::beyond_limits(c)) {
    r.cls = LinearClass::out_of_range;
    return r;
  }
  if (!near.equilibrium || near.fixed_point.size() != c.lay.n) {
    lin_detail::judge_without_equilibrium(c, opt, r);
    return r;
  }
  VecX z = near.fixed_point;
  double ws = near.omega_s;
  MapJacobian jac;
  int it = 0;
  r.equilibrium = near_operating_point(
      c, z, solve_fixed_point(c, z, ws, jac, opt.max_newton, opt.newton_tol, &it, &r.residual), opt);
  r.newton_iterations = it;
  r.continuation = true;
  lin_detail::judge_fixed_point(c, opt, z, ws, jac, r);
  return r;
}

// ---- the adaptation loop ------------------------------------------------------

// The adaptation loop's frequency response G(j w) (the observer's
// Linear::adaptation_tf, kernels/linear_paper.h for the full-order ones) at a
// cell's equilibrium `r` (from linearize with the same spec, config and
// point), for each w in rad per p.u. time; empty for an observer without
// one. G(0) is r.dc_gain.
inline std::vector<std::complex<double>> adaptation_response(const InstanceSpec& spec, const DriveConfig& cfg,
                                                             const OperatingPoint& op, const LinearResult& r,
                                                             const std::vector<double>& w,
                                                             Analysis analysis = Analysis::estimator) {
  std::vector<std::complex<double>> g;
  with_observer(spec.observer, [&]<class O>() {
    if constexpr (requires { typename O::Linear; }) {
      const CellMap c = make_cell_map(spec, cfg, op, analysis);
      const auto b = make_block<double, O>({c.spec});
      const EstimatorPoint ep =
          O::Linear::estimator_point(b.opt, b.p.gains, r.x, r.omega, r.omega_hat, r.omega_s, r.sign_arg, c.op.speed);
      g.reserve(w.size());
      for (double x : w) g.push_back(O::Linear::adaptation_tf(b.p.model, b.p.gains, b.opt, ep, {0.0, x}));
    }
  });
  return g;
}

}  // namespace imr
