// A trace sink recording one lane of a block every `every` samples, into
// storage reserved up front (no allocation inside the time loop).
#pragma once

#include <vector>

#include "kernels/drive.h"

namespace imr {

struct TraceRow {
  double t, omega, omega_hat, omega_ref, te, te_hat, s_omega, s_filt, psi_sq, psi_hat_sq;
  double i_err_a, i_err_b, u_a, u_b;
};

inline constexpr const char* kTraceColumns =
    "t,omega,omega_hat,omega_ref,te,te_hat,s_omega,s_omega_filtered,psi_sq,psi_hat_sq,i_err_alpha,i_err_beta,u_alpha,"
    "u_beta";

struct TraceRecorder {
  static constexpr bool enabled = true;
  int lane = 0;
  long every = 1;
  std::vector<TraceRow> rows;

  TraceRecorder(int lane_, long every_, long steps) : lane(lane_), every(every_ < 1 ? 1 : every_) {
    rows.reserve(std::size_t(steps / every + 1));
  }
  template <class L>
  void operator()(long k, const Signals<L>& s) {
    if (k % every != 0 || rows.size() == rows.capacity()) return;
    auto g = [&](const L& x) { return double(lane_get(x, lane)); };
    rows.push_back({g(s.t), g(s.omega), g(s.omega_hat), g(s.omega_ref), g(s.te), g(s.te_hat), g(s.s_omega),
                    g(s.s_filt), g(s.psi_sq), g(s.psi_hat_sq), g(s.i_err.a), g(s.i_err.b), g(s.u.a), g(s.u.b)});
  }
};

}  // namespace imr
