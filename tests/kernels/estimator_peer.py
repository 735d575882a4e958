#!/usr/bin/python3
"""A second look at the estimator analysis of every gain design: the
observer (6)-(9) with each design's gain and the speed law (21) (Kubota's
PI law beside it), linearized in continuous time with numpy at the machine's
steady state, against `imrobust linearize` (analysis "estimator": the sampled
kernel, dual-number Jacobian). Nothing here comes from kernels/: the machine
is Table I's, the coefficients are (4)-(5), the gains are written from their
designs' statements (kernels/README.md, "Gain designs"), the Jacobian is a
central difference.

It also checks Remark 4's verdict (studies/README.md, "remark4.toml"): the
robust AFO (k_c = 6 sgn w^) unstable at rated speed without the s_omega
filter and stable with it at the laboratory's 1/T_i = 0.01 a3, in continuous
time as in the kernel; and the k_c sweep's (studies/README.md, "Gain
sweeps"): k_c = 12 unstable at mid speed with that filter and, without it,
from a lower speed than k_c = 6.

The sampled system converges to the continuous one as Ts is halved; the test
asserts that as well: at 150 us the largest gap in max Re(s) is below
`TOL_TS`, and at 75 us it is at most half of it (second order: about a
quarter).

  estimator_peer.py IMROBUST    exit 0 when every design agrees
"""
import csv
import os
import subprocess
import sys
import tempfile

import numpy as np

# Table I (p.u.): Rs, Rr, Lm, Ls, Lr.
RS, RR, LM, LS, LR = 0.035, 0.032, 1.95, 2.04, 2.04
W_SIGMA = LS * LR - LM * LM
A1 = -(RS * LR * LR + RR * LM * LM) / (LR * W_SIGMA)
A2 = RR * LM / (LR * W_SIGMA)
A3 = LM / W_SIGMA
A4 = LR / W_SIGMA
A5 = -RR / LR
A6 = RR * LM / LR
GAMMA = 0.8      # Table II
TOL_TS = 1e-4    # 1/p.u. time: the sampled estimator's max Re(s) against the continuous one at 150 us (3.2e-5 measured)

# label, study keys, the gain as a function of the model's speed w.
def sgn(w):
    return -1.0 if w < 0 else 1.0


def inverse_gamma(lam_s, lam_r):
    # lambda_s, lambda_R on (i - i^) in the inverse-Gamma model's stator and
    # rotor flux equations: i^ = (psi_s - psi_R)/L'sigma, psi_R = (Lm/Lr) psi_r.
    l_sigma = LS - LM * LM / LR
    return (lam_s - lam_r) / l_sigma, (LR / LM) * lam_r


def kubota(w, k=1.5):
    a = np.array([[A1, A2 - 1j * A3 * w], [A6, A5 + 1j * w]])
    want = k * np.linalg.eigvals(a)
    # A - [k_i; k_psi] [1 0] has the poles `want`: trace and determinant.
    k_i = a[0, 0] + a[1, 1] - want.sum()
    k_psi = a[1, 0] - ((a[0, 0] - k_i) * a[1, 1] - want.prod()) / a[0, 1]
    return k_i, k_psi


def hinkkanen_luomi(w, lam0=1.0, w_lam=0.5):
    lam = lam0 * w_lam / max(abs(w), w_lam)
    return inverse_gamma(lam * (1 + 1j * sgn(w)), lam * (-1 + 1j * sgn(w)))


DESIGNS = [
    ("paper", 'gain = "paper"', lambda w: (1.0, 0.2j * w)),             # (19)-(20): c_alpha = 1, c_psi = 0.2
    ("zero", 'gain = "zero"', lambda w: (0.0, 0.0)),
    ("kubota", 'gain = "kubota"\npole_factor = 1.5', kubota),
    ("kubota_pi", 'gain = "kubota"\npole_factor = 1.5\ngamma_p = 0.5', kubota),
    ("inverse_gamma", 'gain = "inverse_gamma"\nlambda_s = -0.5\nlambda_s_im = 1.0\nlambda_r = -1.0',
     lambda w: inverse_gamma(-0.5 + 1j * sgn(w), -1.0)),
    ("hinkkanen_luomi", 'gain = "hinkkanen_luomi"\nlambda0 = 1.0\nomega_lambda = 0.5', hinkkanen_luomi),
    ("sangwongwanich", 'gain = "sangwongwanich"\nkappa = 6.0',
     lambda w: (A4 * (-RS + 6.0 * (RR / LR + 1j * w)), 0.0)),
]
GAMMA_P = {"kubota_pi": 0.5}

# Remark 4's verdict, a second time: the robust AFO (28), k_c = 6, k_f =
# sgn(w^), unfiltered and with s_omega low-pass filtered at the laboratory's
# 1/T_i = 0.01 a3 (studies/README.md, "remark4.toml"): unstable at rated
# speed without the filter, stable with it. label, study keys, filter bandwidth.
ROBUST = [
    ("robust_none", 'k_c = 6.0\nk_f = "sign_hat"', None),
    ("robust_lab", 'k_c = 6.0\nk_f = "sign_hat"\nfilter = "s_omega"\nfilter_bandwidth = "laboratory"', 0.01 * A3),
]
ROBUST_POINTS = [(0.9, 0.5), (1.0, -0.75), (-0.9, 0.5), (0.3, 0.5)]

# The k_c sweep's verdict (studies/README.md, "Gain sweeps"): with the filter
# at the laboratory's bandwidth k_c = 12 is unstable at mid speed (0.3, 0.5
# p.u.), where k_c = 6 holds; without the filter k_c = 12 holds at 0.3 p.u.
# but not at 0.5 (Remark 4's high-speed loss, which k_c = 6 meets only near
# rated speed). label, study keys, filter bandwidth, k_c, {point: unstable}.
KC_SWEEP = [
    ("kc12_lab", 'k_c = 12.0\nk_f = "sign_hat"\nfilter = "s_omega"\nfilter_bandwidth = "laboratory"', 0.01 * A3, 12.0,
     {(0.3, 0.0): True, (0.5, 0.0): True, (0.3, 0.5): True}),
    ("kc12_none", 'k_c = 12.0\nk_f = "sign_hat"', None, 12.0, {(0.3, 0.0): False, (0.5, 0.0): True, (0.3, 0.5): False}),
    ("kc6_lab", 'k_c = 6.0\nk_f = "sign_hat"\nfilter = "s_omega"\nfilter_bandwidth = "laboratory"', 0.01 * A3, 6.0,
     {(0.3, 0.0): False, (0.5, 0.0): False, (0.3, 0.5): False}),
]
KC_POINTS = [(0.3, 0.0), (0.5, 0.0), (0.3, 0.5)]

# Motoring and regenerating, low and high speed.
POINTS = [(0.3, 0.5), (0.8, 0.3), (0.3, -0.5), (0.1, -0.74), (0.6, -0.6)]


def steady_state(omega, torque):
    """The machine at |psi| = 1 in the flux frame: psi = 1, i, slip omega_s."""
    i_d = -A5 / A6                        # rotor equation, real part: 1/Lm
    i_q = torque / (LM / LR)              # Te = Lm/Lr psi x i
    omega_s = A6 * i_q                    # rotor equation, imaginary part
    return complex(i_d, i_q), 1.0 + 0j, omega + omega_s


def estimator_rhs(x, omega, torque, gain, gamma_p):
    """The observer in the frame of the plant's flux (rotating at omega_1),
    fed the plant's steady current; x = (i^_d, i^_q, psi^_d, psi^_q, w_I)."""
    i, psi, w1 = steady_state(omega, torque)
    u = (1j * w1 * i - A1 * i - (A2 - 1j * A3 * omega) * psi) / A4  # the plant's voltage
    ih, ph, w_int = complex(x[0], x[1]), complex(x[2], x[3]), x[4]
    e = ih - i
    bracket = (e.conjugate() * ph).imag  # e x psi^ = e_a psi_b - e_b psi_a
    w = w_int - gamma_p * A3 * bracket   # the speed the model uses (PI law), = w_I for (21)
    k_i, k_psi = gain(w)
    di = A1 * ih + (A2 - 1j * A3 * w) * ph + A4 * u - k_i * e - 1j * w1 * ih
    dp = A6 * ih + (A5 + 1j * w) * ph - k_psi * e - 1j * w1 * ph
    dw = -GAMMA * A3 * bracket
    return np.array([di.real, di.imag, dp.real, dp.imag, dw])


def robust_rhs(x, omega, torque, bw, kc=6.0):
    """(28) with the paper's gains (19)-(20): dw^/dt = -gamma a3 (e x psi^ +
    k_c sgn(w^) s), s = e . psi^ (29) or its low-pass s_f (Remark 4); x =
    (i^, psi^, w^[, s_f]) in the plant's flux frame."""
    i, psi, w1 = steady_state(omega, torque)
    u = (1j * w1 * i - A1 * i - (A2 - 1j * A3 * omega) * psi) / A4
    ih, ph, w = complex(x[0], x[1]), complex(x[2], x[3]), x[4]
    e = ih - i
    cross_e, s_omega = (e.conjugate() * ph).imag, (e.conjugate() * ph).real
    s_used = s_omega if bw is None else x[5]
    di = A1 * ih + (A2 - 1j * A3 * w) * ph + A4 * u - 1.0 * e - 1j * w1 * ih
    dp = A6 * ih + (A5 + 1j * w) * ph - 0.2j * w * e - 1j * w1 * ph
    dw = -GAMMA * A3 * (cross_e + kc * sgn(w) * s_used)
    out = [di.real, di.imag, dp.real, dp.imag, dw]
    if bw is not None:
        out.append(bw * (s_omega - x[5]))
    return np.array(out)


def jacobian_max_real(f, x0):
    assert np.abs(f(x0)).max() < 1e-12
    h = 1e-6
    jac = np.column_stack([(f(x0 + h * d) - f(x0 - h * d)) / (2 * h) for d in np.eye(len(x0))])
    return float(np.linalg.eigvals(jac).real.max())


def continuous_max_real(omega, torque, gain, gamma_p):
    i, psi, _ = steady_state(omega, torque)
    x0 = np.array([i.real, i.imag, psi.real, psi.imag, omega])
    return jacobian_max_real(lambda x: estimator_rhs(x, omega, torque, gain, gamma_p), x0)


def robust_max_real(omega, torque, bw, kc=6.0):
    i, psi, _ = steady_state(omega, torque)
    x0 = [i.real, i.imag, psi.real, psi.imag, omega] + ([] if bw is None else [0.0])
    return jacobian_max_real(lambda x: robust_rhs(x, omega, torque, bw, kc), np.array(x0))


def kernel_max_real(imrobust, workdir, ts, observers=None, points=None, tag="designs"):
    observers = observers or [(label, "k_c = 0.0\n" + keys) for label, keys, _ in DESIGNS]
    points = points or POINTS
    study = os.path.join(workdir, f"estimator_{tag}_{ts:g}.toml")
    speeds = sorted({p[0] for p in points})
    torques = sorted({p[1] for p in points})
    with open(study, "w") as f:
        f.write(f'[study]\nname = "estimator_peer"\n[grid]\nspeed = {speeds}\ntorque = {torques}\n'
                f'[run]\nTs = {ts!r}\n[linear]\nanalysis = "estimator"\n')
        for label, keys in observers:
            f.write(f'[[observers]]\nlabel = "{label}"\n{keys}\n')
    out = os.path.join(workdir, f"out_{tag}_{ts:g}")
    subprocess.run([imrobust, "linearize", study, "--out", out, "--quiet", "--no-render"], check=True)
    got = {}
    with open(os.path.join(out, "linear_map.csv")) as f:
        for row in csv.DictReader(f):
            got[(row["observer"], float(row["speed"]), float(row["torque"]))] = float(row["max_real"])
    return got


def main():
    imrobust = sys.argv[1]
    robust_obs = [(label, keys) for label, keys, _ in ROBUST]
    with tempfile.TemporaryDirectory() as d:
        k1, k2 = kernel_max_real(imrobust, d, 150e-6), kernel_max_real(imrobust, d, 75e-6)
        r1 = kernel_max_real(imrobust, d, 150e-6, robust_obs, ROBUST_POINTS, "robust")
        r2 = kernel_max_real(imrobust, d, 75e-6, robust_obs, ROBUST_POINTS, "robust")
        s1 = kernel_max_real(imrobust, d, 150e-6, [(l, k) for l, k, _, _, _ in KC_SWEEP], KC_POINTS, "kc")
    worst1 = worst2 = 0.0
    ok = True
    for label, _, gain in DESIGNS:
        for (w, t) in POINTS:
            c = continuous_max_real(w, t, gain, GAMMA_P.get(label, 0.0))
            g1, g2 = k1[(label, w, t)] - c, k2[(label, w, t)] - c
            worst1, worst2 = max(worst1, abs(g1)), max(worst2, abs(g2))
            print(f"{label:16s} ({w:+.2f}, {t:+.2f}): continuous {c:+.6f}  Ts {c + g1:+.6f} ({g1:+.1e})  "
                  f"Ts/2 {c + g2:+.6f} ({g2:+.1e})")
    # The robust AFO: the speed law's inputs are held over the sample
    # (observer.inputs = "held", a DSP's order), so its gap is first order
    # in Ts; the verdicts are the continuous system's.
    rworst1 = rworst2 = 0.0
    verdicts = True
    for label, _, bw in ROBUST:
        for (w, t) in ROBUST_POINTS:
            c = robust_max_real(w, t, bw)
            g1, g2 = r1[(label, w, t)] - c, r2[(label, w, t)] - c
            rworst1, rworst2 = max(rworst1, abs(g1)), max(rworst2, abs(g2))
            rated = abs(w) >= 0.8
            want_unstable = rated and bw is None
            verdicts &= (c > 0) == want_unstable and (c + g1 > 0) == want_unstable
            print(f"{label:16s} ({w:+.2f}, {t:+.2f}): continuous {c:+.6f}  Ts {c + g1:+.6f} ({g1:+.1e})  "
                  f"Ts/2 {c + g2:+.6f} ({g2:+.1e})")
    print(f"estimator_peer: robust AFO worst gap {rworst1:.2e} at Ts, {rworst2:.2e} at Ts/2; "
          f"unfiltered unstable and filtered stable at rated speed: {verdicts}")
    sweep_ok = True
    for label, _, bw, kc, expected in KC_SWEEP:
        for (w, t) in KC_POINTS:
            c = robust_max_real(w, t, bw, kc)
            k = s1[(label, w, t)]
            sweep_ok &= (c > 0) == expected[(w, t)] and (k > 0) == expected[(w, t)]
            print(f"{label:16s} ({w:+.2f}, {t:+.2f}): continuous {c:+.6f}  Ts {k:+.6f}")
    print(f"estimator_peer: k_c = 12 unstable at mid speed with the filter (k_c = 6 stable), without it stable "
          f"at 0.3 p.u. and unstable at 0.5: {sweep_ok}")
    verdicts &= sweep_ok
    ok = worst1 <= TOL_TS and worst2 <= 0.5 * worst1 and verdicts and rworst2 <= 0.6 * rworst1
    print(f"estimator_peer: worst gap {worst1:.2e} at Ts, {worst2:.2e} at Ts/2 (ratio {worst1 / max(worst2, 1e-300):.2f}) "
          f"{'OK' if ok else 'FAIL'}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
