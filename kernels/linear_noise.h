// The speed estimate's noise gain at a closed-loop equilibrium: how much of
// the current sensors' noise reaches the observer's speed estimate, from the
// linearized map of one sampling period.
//
// The phases' readings carry white noise, independent per phase and sample
// (standard deviation 1 p.u. each). A period's map sees two readings: i[k]
// at its start (controller, observer) and i[k+1] at its end (the observer's
// interpolated current), the same draw the next period starts from
// (kernels/drive.h). Around the fixed point (z, omega_s):
//   z[k+1] = J z[k] + B_s n[k] + B_e n[k+1],  omega^[k] = C z[k].
// B_s and B_e come from the map run with the kernel's own noise at small
// amplitudes of either sign (central differences) for several noise keys,
// whose draws of steps 0 and 1 are known (kernels/rng.h): a least-squares
// solve. With z~ = z - B_e n the input is white again:
//   z~[k+1] = J z~[k] + (J B_e + B_s) n[k],  omega^ = C z~ + C B_e n,
// so var(omega^) = C P C^T + |C B_e|^2, P = sum_j J^j B~ B~^T J^jT (per unit
// noise; see below for the angle). In
// closed loop J has the rotation's eigenvalue 1 (the drive's angle is
// free), which the speed does not see: P is taken on the quotient by the
// rotation, in analysed_matrix's basis [v, e_k (k != p)], where the rest of
// the spectrum is stable, by doubling. The gain is omega^'s standard
// deviation per unit noise per phase.
#pragma once

#include <cmath>
#include <limits>

#include "kernels/linear.h"

namespace imr {

namespace lin_detail {

// The basis of analysed_matrix for the closed loop at z: the rotation's
// generator v, then the unit vectors but the largest component p of v.
inline MatX rotation_basis(const CellMap& c, const VecX& z) {
  const int n = c.lay.n;
  VecX v = VecX::Zero(n);
  for (int k = 0; k < n; ++k)
    if (c.lay.pair_a[k]) v[k] = -z[k + 1], v[k + 1] = z[k];
  int p = 0;
  v.cwiseAbs().maxCoeff(&p);
  MatX Q = MatX::Zero(n, n);
  Q.col(0) = v;
  for (int k = 0, col = 1; k < n; ++k)
    if (k != p) Q(k, col++) = 1;
  return Q;
}

}  // namespace lin_detail

// NaN where there is no stable closed-loop equilibrium in `r` (computed by
// linearize with Analysis::closed_loop for the same spec, config and point)
// or the observer has no speed state.
inline double speed_noise_gain(const InstanceSpec& spec, const DriveConfig& cfg, const OperatingPoint& op,
                               const LinearResult& r) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (!r.equilibrium || r.cls != LinearClass::stable || r.fixed_point.size() == 0) return kNaN;
  const CellMap c = make_cell_map(spec, cfg, op, Analysis::closed_loop);
  const int n = c.lay.n;
  if (r.fixed_point.size() != n) return kNaN;
  int out = -1;
  for (int k = 0; k < n; ++k)
    if (c.lay.elem[k] == lin_detail::kObsOmega) out = k;
  if (out < 0) return kNaN;
  const VecX& z = r.fixed_point;
  // [B_s B_e] (n x 4) from the map with noise of amplitude +-h under keys
  // 1..8: each key's difference is B_s nu_s + B_e nu_e, nu its draws.
  const double h = 1e-6;
  constexpr int kKeys = 8;
  MatX D(n, kKeys), N(kKeys, 4);
  for (int key = 0; key < kKeys; ++key) {
    CellMap up = c, down = c;
    for (CellMap* m : {&up, &down}) {
      m->cfg.noise = true;
      m->spec.noise_key = std::uint64_t(key + 1);
      m->spec.p.sensors.noise = m == &up ? h : -h;
    }
    D.col(key) = (map_value(up, z, r.omega_s) - map_value(down, z, r.omega_s)) / (2 * h);
    for (int step = 0; step < 2; ++step)
      for (int ph = 0; ph < 2; ++ph) N(key, 2 * step + ph) = unit_noise<double>(std::uint64_t(key + 1), std::uint64_t(step), std::uint64_t(ph));
  }
  // D = [B_s B_e] N^T: each row of [B_s B_e] by least squares.
  const MatX BsBe = N.colPivHouseholderQr().solve(D.transpose()).transpose();
  // Per alpha-beta noise instead of per phase: alpha = a, beta = (a + 2 b)/sqrt 3.
  MatX T(2, 2);
  T << 1, 0, 1 / std::sqrt(3.0), 2 / std::sqrt(3.0);
  const MatX Tinv = T.inverse();
  // The end reading's noise is the next sample's, drawn in the next
  // period's frame, turned by omega_s Ts from this one's (the map rotates
  // its result back by omega_s Ts).
  const double th = r.omega_s * c.cfg.Ts;
  MatX R(2, 2);
  R << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  const MatX Bs = BsBe.leftCols(2) * Tinv, Be = BsBe.rightCols(2) * Tinv * R;
  // The per-phase noise in alpha-beta has covariance T T^T, which is not
  // isotropic: in the rotating frame it turns with the drive's angle, and
  // over the angles (the slow modes see many turns) it averages to
  // tr(T T^T)/2 = 4/3 on each axis.
  const double iso = (T * T.transpose()).trace() / 2;
  const MatX J = map_jacobian(c, z, r.omega_s).J.leftCols(n);
  const MatX B = J * Be + Bs;
  const MatX Q = lin_detail::rotation_basis(c, z);
  const Eigen::PartialPivLU<MatX> lu(Q);
  const MatX Jw = lu.solve(J * Q), Bw = lu.solve(B);
  const MatX M = Jw.bottomRightCorner(n - 1, n - 1);
  const MatX Bq = Bw.bottomRows(n - 1);
  // omega^ = C z = C Q w; the rotation's coordinate w_0 moves the angle only
  // (C v is 0 up to the fixed point's accuracy), so C Q's first column is left out.
  const Eigen::RowVectorXd Cq = (Q.row(out)).tail(n - 1);
  MatX P = Bq * Bq.transpose(), A = M;
  for (int it = 0; it < 64; ++it) {
    const MatX add = A * P * A.transpose();
    P += add;
    A = A * A;
    if (!A.allFinite() || !P.allFinite()) return kNaN;
    if (A.cwiseAbs().maxCoeff() < 1e-18 * (1 + M.cwiseAbs().maxCoeff())) break;
    if (it == 63) return kNaN;  // not converging: a spectral radius of 1 or more
  }
  const double direct = Be.row(out).squaredNorm();
  return std::sqrt(iso * std::max(0.0, double(Cq * P * Cq.transpose()) + direct));
}

}  // namespace imr
