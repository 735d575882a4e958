// Following a cell's equilibrium along one parameter e (a model or plant
// error): the slope of max Re(s) with respect to e, and the largest e in
// one direction that keeps the cell linearly stable. The path is a
// callable `spec_at(e)` giving the drive at e (e = 0: the nominal drive).
// Notes: kernels/LINEAR.md, "Tolerance along one error".
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/linear.h"

namespace imr {

// d max_real / d e at `r`, the equilibrium of spec_at(e0): the dominant
// eigenvalue's first-order perturbation dlambda = y^H M' x / (y^H x) (right
// and left eigenvectors of the analysed matrix M), and max_real =
// ln|lambda|/Ts moves by Re(dlambda/lambda)/Ts. M' is dM/de along the
// equilibrium's tangent: the fixed point moves with e as (J - I) dz/de =
// -dF/de with the phase held, and M' is the central difference of the
// dual-number Jacobians at (z +- h dz, omega_s +- h dws, e +- h), exact to
// O(h^2) without solving for the neighbouring equilibria. NaN without an
// equilibrium or spectrum.
template <class SpecAt>
double max_real_slope(const SpecAt& spec_at, double e0, double h, const DriveConfig& cfg, const OperatingPoint& op,
                      const LinearOptions& opt, const LinearResult& r) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!r.equilibrium || r.n_eig == 0 || r.fixed_point.size() == 0) return kNaN;
  const CellMap c0 = make_cell_map(spec_at(e0), cfg, op, opt.analysis);
  const CellMap cp = make_cell_map(spec_at(e0 + h), cfg, op, opt.analysis);
  const CellMap cm = make_cell_map(spec_at(e0 - h), cfg, op, opt.analysis);
  const int n = c0.lay.n;
  if (r.fixed_point.size() != n) return kNaN;
  const VecX& z = r.fixed_point;
  const double ws = r.omega_s;
  // The tangent (dz/de, dws/de) from the bordered system Newton solves.
  const MapJacobian j0 = map_jacobian(c0, z, ws);
  const VecX dFde = (map_value(cp, z, ws) - map_value(cm, z, ws)) / (2 * h);
  MatX A = MatX::Zero(n + 1, n + 1);
  A.topLeftCorner(n, n + 1) = j0.J;
  for (int k = 0; k < n; ++k) A(k, k) -= 1.0;
  A(n, c0.lay.phase) = 1.0;
  VecX rhs = VecX::Zero(n + 1);
  rhs.head(n) = -dFde;
  const VecX t = A.partialPivLu().solve(rhs);
  if (!t.allFinite()) return kNaN;
  const VecX zp = z + h * t.head(n), zm = z - h * t.head(n);
  const double wp = ws + h * t[n], wm = ws - h * t[n];
  const MapJacobian jp = map_jacobian(cp, zp, wp), jm = map_jacobian(cm, zm, wm);
  // One quotient basis for all three (closed loop): the pivot of the
  // rotation generator may change between z +- h dz where two of its
  // components tie, and M' compares entries.
  int pivot = -1;
  const MatX M = analysed_matrix(c0, j0.J.leftCols(n), z, nullptr, &pivot);
  const MatX dM = (analysed_matrix(cp, jp.J.leftCols(n), zp, nullptr, &pivot) -
                   analysed_matrix(cm, jm.J.leftCols(n), zm, nullptr, &pivot)) / (2 * h);
  if (!M.allFinite() || !dM.allFinite() || M.rows() != dM.rows()) return kNaN;
  const Eigen::EigenSolver<MatX> es(M, true);
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::FullPivLU<Eigen::MatrixXcd> lu(V);
  if (!lu.isInvertible()) return kNaN;  // defective: no derivative
  const Eigen::MatrixXcd W = lu.inverse();  // rows: left eigenvectors with y_k^H x_k = 1
  const Eigen::MatrixXcd dMc = dM.cast<std::complex<double>>();
  double rho = 0;
  for (int k = 0; k < int(M.rows()); ++k) rho = std::max(rho, std::abs(es.eigenvalues()[k]));
  // Several eigenvalues of the largest modulus (a complex pair, or two at
  // once): max_real follows the one that grows fastest.
  double slope = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < int(M.rows()); ++k) {
    const std::complex<double> lambda = es.eigenvalues()[k];
    if (std::abs(lambda) < rho * (1 - 1e-9)) continue;
    const std::complex<double> dl = (W.row(k) * dMc * V.col(k))(0, 0);
    slope = std::max(slope, (dl / lambda).real() / c0.cfg.Ts);
  }
  return std::isfinite(slope) ? slope : kNaN;
}

// How the search along one direction ended.
enum class LimitKind {
  reach,           // stable over the whole searched range
  unstable,        // max Re(s) crosses zero
  marginal,        // the class turns marginal (within the accuracy of max Re(s)) and stays so
  no_equilibrium,  // the equilibrium's branch is lost (a fold) or leaves |bias| <= max_bias
  discontinuity,   // the equilibrium reaches a sign rule's switching surface
  out_of_range,    // the error moves the point beyond the torque or voltage limit
  nominal,         // not stable at e = 0: no tolerance at all
};
inline constexpr int kLimitKindCount = 7;
inline constexpr const char* kLimitKindNames[kLimitKindCount] = {
    "reach", "unstable", "marginal", "no_equilibrium", "discontinuity", "out_of_range", "nominal"};
inline const char* limit_kind_name(LimitKind k) { return kLimitKindNames[int(k)]; }

struct StabilityLimit {
  LimitKind kind = LimitKind::reach;
  double stable = 0;  // the farthest e found stable, in the searched direction (0 when kind = nominal)
  // The nearest e beyond it found not stable (|beyond - stable| <= the
  // accuracy); NaN when kind = reach or nominal.
  double beyond = std::numeric_limits<double>::quiet_NaN();
  double slope_at_limit = std::numeric_limits<double>::quiet_NaN();  // d max_real / d e at `stable`
  int linearizations = 0;  // equilibria solved (linearize_from), the nominal one not counted
  int slopes = 0;          // max_real_slope evaluations (three Jacobians each)
};

struct LimitSearch {
  double end = 1;           // the direction's far end (signed): e runs from 0 to `end`
  int steps = 20;           // continuation steps from 0 to `end`
  double accuracy = 1e-3;   // on e: |beyond - stable| at most this
  double slope_step = 1e-6; // h of max_real_slope
  int max_linearizations = 400;
};

// The farthest e from 0 towards `search.end` at which spec_at(e) is
// linearly stable, the equilibrium followed from `nominal` (the linearize
// of spec_at(0)) by continuation (linearize_from, each step warm-started
// from the last stable point). A step that turns the class brackets the
// limit; it is then located to `accuracy` by Newton on max_real with
// max_real_slope, kept inside the bracket (else by bisection), and where
// the limit is no fold or sign surface but max Re(s) = 0, by regula falsi
// between the bracket's ends. An unstable island narrower than a step can
// be stepped over: the steps set the resolution.
template <class SpecAt>
StabilityLimit stability_limit(const SpecAt& spec_at, const DriveConfig& cfg, const OperatingPoint& op,
                               const LinearOptions& opt, const LinearResult& nominal, const LimitSearch& search) {
  StabilityLimit out;
  if (nominal.cls != LinearClass::stable) {
    out.kind = LimitKind::nominal;
    return out;
  }
  // Without a fixed point the class is the warm start's (marginal where an
  // eigenvalue sits at s = 0, as at a fold): the branch is what ended.
  const auto kind_of = [](const LinearResult& r) {
    if (!r.equilibrium && r.cls != LinearClass::out_of_range) return LimitKind::no_equilibrium;
    switch (r.cls) {
      case LinearClass::unstable: return LimitKind::unstable;
      case LinearClass::marginal: return LimitKind::marginal;
      case LinearClass::discontinuity: return LimitKind::discontinuity;
      case LinearClass::out_of_range: return LimitKind::out_of_range;
      default: return LimitKind::no_equilibrium;
    }
  };
  const auto lin = [&](double e, const LinearResult& near) {
    ++out.linearizations;
    return linearize_from(spec_at(e), cfg, op, opt, near);
  };
  // Continuation to the first point that is not stable.
  double a = 0;  // the farthest stable e so far
  LinearResult ra = nominal;
  double b = search.end;
  LinearResult rb;
  bool bracketed = false;
  const double step = search.end / search.steps;
  for (int k = 1; k <= search.steps && !bracketed; ++k) {
    const double e = k == search.steps ? search.end : step * k;
    LinearResult r = lin(e, ra);
    if (r.cls == LinearClass::stable) {
      a = e, ra = std::move(r);
    } else {
      b = e, rb = std::move(r), bracketed = true;
    }
  }
  if (!bracketed) {
    out.kind = LimitKind::reach;
    out.stable = a;
    out.slope_at_limit = max_real_slope(spec_at, a, search.slope_step, cfg, op, opt, ra);
    ++out.slopes;
    return out;
  }
  // Locate the limit inside [a, b]. Newton (else regula falsi) only where
  // the far end is unstable at an equilibrium: a fold or a sign surface has
  // no smooth max_real to follow, so bisection there, and after two moves
  // of the same end in a row.
  double fa = ra.max_real, fb = rb.max_real;
  double slope_a = std::numeric_limits<double>::quiet_NaN();
  bool slope_known = false;
  int same_end = 0, last_end = 0;  // +1: a moved, -1: b moved
  while (std::fabs(b - a) > search.accuracy && out.linearizations < search.max_linearizations) {
    double e = 0.5 * (a + b);
    const bool smooth = rb.equilibrium && rb.cls == LinearClass::unstable && std::isfinite(fa) && std::isfinite(fb);
    if (smooth && same_end < 2) {
      if (!slope_known) {
        slope_a = max_real_slope(spec_at, a, search.slope_step, cfg, op, opt, ra);
        ++out.slopes, slope_known = true;
      }
      const double lo = std::min(a, b), hi = std::max(a, b);
      double guess = std::isfinite(slope_a) && slope_a != 0 ? a - fa / slope_a : std::numeric_limits<double>::quiet_NaN();
      if (!(guess > lo && guess < hi)) guess = a + (b - a) * fa / (fa - fb);  // regula falsi
      if (guess > lo && guess < hi) {
        // A quarter of the accuracy past the root's estimate, towards the
        // end that did not move last, so the bracket closes from both sides.
        const double towards_b = b > a ? 1 : -1;
        const double nudge = 0.25 * search.accuracy * (last_end < 0 ? -towards_b : towards_b);
        e = std::clamp(guess + nudge, lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo));
      }
    }
    LinearResult r = lin(e, ra);
    const int moved = r.cls == LinearClass::stable ? 1 : -1;
    same_end = moved == last_end ? same_end + 1 : 1;
    last_end = moved;
    if (moved > 0) {
      a = e, fa = r.max_real, ra = std::move(r);
      slope_known = false;
    } else {
      b = e, fb = r.max_real, rb = std::move(r);
    }
  }
  out.kind = kind_of(rb);
  out.stable = a;
  out.beyond = b;
  out.slope_at_limit = slope_known ? slope_a : max_real_slope(spec_at, a, search.slope_step, cfg, op, opt, ra);
  out.slopes += !slope_known;
  return out;
}

}  // namespace imr
