// Peer (b): the same closed-loop step written the way a C++ user would write
// it by hand: one instance at a time, plain structs of doubles, if/else for
// limits and saturation, std::sqrt/std::clamp, nothing templated on a lane.
// Covers the benchmarked configurations only: dynamometer mode, constant
// k_f, no filter, speed-law inputs held, RK4 observer, the plant by RK4
// sub-steps or by the exact hold (Plant), no noise (the sensor and inverter
// models are kept in full).
// Numerically it follows the kernel's formulas; bench/peer_check verifies
// agreement with the kernel.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace peer {

struct V2 {
  double a = 0, b = 0;
};
inline V2 operator+(V2 x, V2 y) { return {x.a + y.a, x.b + y.b}; }
inline V2 operator-(V2 x, V2 y) { return {x.a - y.a, x.b - y.b}; }
inline V2 operator*(double s, V2 x) { return {s * x.a, s * x.b}; }
inline V2 jrot(V2 x) { return {-x.b, x.a}; }
inline double cross(V2 x, V2 y) { return x.a * y.b - x.b * y.a; }
inline double dot(V2 x, V2 y) { return x.a * y.a + x.b * y.b; }
inline double norm2(V2 x) { return x.a * x.a + x.b * x.b; }

struct Coeffs {
  double a1, a2, a3, a4, a5, a6, lm_lr, inv_J;
};
struct Pi {
  double kp, ki, limit;
};
struct Knot {
  double t, v;
};
struct Profile {
  std::vector<Knot> knots;
  double at(double t) const {  // piecewise linear, held outside the knots
    if (t < knots.front().t) return knots.front().v;
    for (std::size_t k = 1; k < knots.size(); ++k)
      if (t < knots[k].t) {
        const Knot& p = knots[k - 1];
        const Knot& q = knots[k];
        return p.v + (q.v - p.v) * ((t - p.t) / (q.t - p.t));
      }
    return knots.back().v;
  }
};

struct Params {
  Coeffs plant, model;
  double gamma, gamma1, c_alpha, c_psi, c_psi1, k_c, k_f;
  Pi speed, x12, flux, x22;
  double x21_ref, u_max;
  bool delay;
  double dead_voltage, compensation, threshold, r_on, i_linear, dc_gain_error;
  double offset_a, offset_b, gain_a, gain_b, quantum;
  Profile speed_ref, torque_ref;
  bool nafo;
  double nafo_sign;
};

struct State {
  V2 i, psi;          // plant
  double omega;
  V2 ih, psih;        // observer
  double omega_hat;
  double i_speed, i_x12, i_flux, i_x22;  // PI integrators
  V2 u_prev;
  bool active = true;
  // metrics (whole horizon is the window)
  long n = 0, limit_steps = 0;
  double err_sq = 0, speed_err_sum = 0, speed_err_min = INFINITY, speed_err_max = -INFINITY;
  double torque_err_sum = 0, flux_cross_sum = 0, flux_dot_sum = 0, te_sum = 0, te_sq_sum = 0;
  double diverged_at = INFINITY;
};

inline double pi_step(const Pi& g, double& integ, double err, bool& saturated) {
  const double y = g.kp * err + integ;
  saturated = y > g.limit || y < -g.limit;
  const bool push = (y > g.limit && err > 0) || (y < -g.limit && err < 0);
  if (!push) integ = std::clamp(integ + g.ki * err, -g.limit, g.limit);
  else integ = std::clamp(integ, -g.limit, g.limit);
  return std::clamp(y, -g.limit, g.limit);
}

// How the plant is advanced over one sample: n RK4 sub-steps, or the exact
// solution of its electrical part with u and the speed held, as a series
// truncated after n terms.
struct Plant {
  enum Method { rk4, exact_hold } method;
  int n;
};

struct ObsDeriv {
  V2 di, dpsi;
  double domega;
};

// One control period of one instance.
// `interpolated`: the observer's current input as the kernel's default
// (ObserverCurrent::interpolated); false: i[k] held.
inline void step(const Params& p, State& s, long k, double Ts, Plant plant, bool interpolated = true) {
  if (!s.active) return;
  const double t = double(k) * Ts;
  const double w_ref = p.speed_ref.at(t), t_load = p.torque_ref.at(t);
  s.omega = w_ref;  // dynamometer: the load machine imposes the speed

  // Current sensors on phases a and b, Clarke transform.
  auto measure = [&](V2 ip) {
    const double ph_a = ip.a, ph_b = -0.5 * ip.a + (0.5 * 1.7320508075688772) * ip.b;
    double ia = (1 + p.gain_a) * ph_a + p.offset_a;
    double ib = (1 + p.gain_b) * ph_b + p.offset_b;
    if (p.quantum > 0) {
      ia = p.quantum * std::nearbyint(ia / p.quantum);
      ib = p.quantum * std::nearbyint(ib / p.quantum);
    }
    return V2{ia, (ia + 2 * ib) * (1 / 1.7320508075688772)};
  };
  const V2 im = measure(s.i);

  const Coeffs& mc = p.model;
  const V2 e0 = s.ih - im;
  const double kc_term = p.k_c * p.k_f * dot(e0, s.psih);
  if (p.nafo) s.omega_hat = p.nafo_sign * p.gamma * (cross(e0, s.psih) + kc_term) / norm2(s.psih);
  const double w_hat = s.omega_hat;

  const double te = p.plant.lm_lr * cross(s.psi, s.i);
  const double te_hat = mc.lm_lr * cross(s.psih, s.ih);
  const double flux_cross = cross(s.psih, s.psi), flux_dot = dot(s.psih, s.psi);  // at the sample instant
  const double speed_err = w_hat - s.omega;
  const double err_sq = norm2(s.ih - s.i) + norm2(s.psih - s.psi) + speed_err * speed_err;

  // Multiscalar control from the estimates and the measured current.
  const double x11 = w_hat, x12 = cross(s.psih, im), x21 = norm2(s.psih), x22 = dot(s.psih, im);
  const double x12_cmd = t_load / mc.lm_lr;
  const bool sat_speed = std::fabs(x12_cmd) > p.speed.limit;
  const double x12_ref = std::clamp(x12_cmd, -p.speed.limit, p.speed.limit);
  bool sat1, sat2, sat3;
  const double m1 = pi_step(p.x12, s.i_x12, x12_ref - x12, sat1);
  const double x22_ref = pi_step(p.flux, s.i_flux, p.x21_ref - x21, sat2);
  const double m2 = pi_step(p.x22, s.i_x22, x22_ref - x22, sat3);
  const double inv_tv = -(mc.a1 + mc.a5);
  const double i_sq = (x12 * x12 + x22 * x22) / x21;
  const double u1 = (x11 * (x22 + mc.a3 * x21) + m1 * inv_tv) * (1 / mc.a4);
  const double u2 = (-(x11 * x12) - mc.a2 * x21 - mc.a6 * i_sq + m2 * inv_tv) * (1 / mc.a4);
  V2 u = (1 / x21) * (u2 * s.psih + u1 * jrot(s.psih));
  const double mag2 = norm2(u);
  const bool over = mag2 > p.u_max * p.u_max;
  if (over) u = (p.u_max / std::sqrt(mag2)) * u;
  const V2 ua = p.delay ? s.u_prev : u;
  s.u_prev = u;

  // Inverter: dead time, threshold and on-resistance per phase.
  const double ipa = s.i.a, ipb = -0.5 * s.i.a + (0.5 * 1.7320508075688772) * s.i.b, ipc = -0.5 * s.i.a - (0.5 * 1.7320508075688772) * s.i.b;
  const double drop = p.dead_voltage * (1 - p.compensation) + p.threshold;
  auto perr = [&](double x) { return -(drop * std::clamp(x * (1 / p.i_linear), -1.0, 1.0)) - p.r_on * x; };
  const double ea = perr(ipa), eb = perr(ipb), ec = perr(ipc);
  const V2 du{(2.0 / 3.0) * (ea - 0.5 * eb - 0.5 * ec), (1 / 1.7320508075688772) * (eb - ec)};
  const V2 up = (1 / (1 + p.dc_gain_error)) * ua + du;

  // Plant with the voltage held (speed imposed: no mechanical equation).
  // x = (i, psi): x' = A x + b, A x = (a1 i + (a2 - j a3 w) psi, a6 i + (a5 + j w) psi), b = (a4 u, 0).
  const double h = Ts, hh = 0.5 * Ts;
  const Coeffs& c = p.plant;
  const double w = s.omega;
  auto times_a = [&](V2 i, V2 psi, V2& ai, V2& apsi) {
    ai = c.a1 * i + c.a2 * psi - (c.a3 * w) * jrot(psi);
    apsi = c.a5 * psi + w * jrot(psi) + c.a6 * i;
  };
  auto deriv = [&](V2 i, V2 psi, V2& di, V2& dpsi) {
    times_a(i, psi, di, dpsi);
    di = di + c.a4 * up;
  };
  V2 i = s.i, psi = s.psi;
  if (plant.method == Plant::rk4) {
    const double hs = h / plant.n, hs2 = 0.5 * hs, hs6 = hs / 6;
    for (int n = 0; n < plant.n; ++n) {
      V2 di1, dp1, di2, dp2, di3, dp3, di4, dp4;
      deriv(i, psi, di1, dp1);
      deriv(i + hs2 * di1, psi + hs2 * dp1, di2, dp2);
      deriv(i + hs2 * di2, psi + hs2 * dp2, di3, dp3);
      deriv(i + hs * di3, psi + hs * dp3, di4, dp4);
      i = i + hs6 * (di1 + 2 * di2 + 2 * di3 + di4);
      psi = psi + hs6 * (dp1 + 2 * dp2 + 2 * dp3 + dp4);
    }
  } else {
    // x(h) = x + sum_{k=1..n} h^k/k! A^(k-1) (A x + b): each term is (h/k) A times the one before.
    V2 ti, tp;
    deriv(i, psi, ti, tp);
    ti = h * ti, tp = h * tp;
    V2 si = ti, sp = tp;
    for (int k = 2; k <= plant.n; ++k) {
      V2 ai, ap;
      times_a(ti, tp, ai, ap);
      ti = (h / k) * ai, tp = (h / k) * ap;
      si = si + ti, sp = sp + tp;
    }
    i = i + si, psi = psi + sp;
  }

  // Observer, RK4 with u held; the current interpolated from i[k] to
  // i[k+1] (the update runs once i[k+1] is sampled), or held at i[k].
  const V2 slope = interpolated ? (1 / h) * (measure(i) - im) : V2{0, 0};
  auto obs = [&](double tau, V2 ih, V2 ph, double w) {
    const V2 e = ih - (interpolated ? im + tau * slope : im);
    ObsDeriv d;
    d.di = mc.a1 * ih + mc.a2 * ph - (mc.a3 * w) * jrot(ph) + mc.a4 * ua - p.c_alpha * e;
    d.dpsi = mc.a5 * ph + w * jrot(ph) + mc.a6 * ih - p.c_psi1 * e - (p.c_psi * w) * jrot(e);
    d.domega = p.nafo ? 0.0 : -(p.gamma * mc.a3) * (cross(e, ph) + p.gamma1 * w + kc_term);
    return d;
  };
  const ObsDeriv k1 = obs(0, s.ih, s.psih, s.omega_hat);
  const ObsDeriv k2 = obs(hh, s.ih + hh * k1.di, s.psih + hh * k1.dpsi, s.omega_hat + hh * k1.domega);
  const ObsDeriv k3 = obs(hh, s.ih + hh * k2.di, s.psih + hh * k2.dpsi, s.omega_hat + hh * k2.domega);
  const ObsDeriv k4 = obs(h, s.ih + h * k3.di, s.psih + h * k3.dpsi, s.omega_hat + h * k3.domega);
  const double h6 = h / 6;
  const V2 ih_n = s.ih + h6 * (k1.di + 2 * k2.di + 2 * k3.di + k4.di);
  const V2 psih_n = s.psih + h6 * (k1.dpsi + 2 * k2.dpsi + 2 * k3.dpsi + k4.dpsi);
  const double wh_n = s.omega_hat + h6 * (k1.domega + 2 * k2.domega + 2 * k3.domega + k4.domega);

  const double sum = i.a + i.b + psi.a + psi.b + ih_n.a + ih_n.b + psih_n.a + psih_n.b + wh_n;
  if (!std::isfinite(sum) || !(err_sq <= 1.0)) {  // freeze at the last good state
    s.active = false;
    s.diverged_at = t;
    return;
  }
  s.i = i, s.psi = psi, s.ih = ih_n, s.psih = psih_n, s.omega_hat = wh_n;

  ++s.n;
  s.err_sq += err_sq;
  s.speed_err_sum += speed_err;
  s.speed_err_min = std::min(s.speed_err_min, speed_err);
  s.speed_err_max = std::max(s.speed_err_max, speed_err);
  s.torque_err_sum += std::fabs(te_hat - te);
  s.flux_cross_sum += flux_cross;
  s.flux_dot_sum += flux_dot;
  s.te_sum += te;
  s.te_sq_sum += te * te;
  if (sat_speed || over) ++s.limit_steps;
}

}  // namespace peer
