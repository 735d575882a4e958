#!/usr/bin/python3
"""Peer (a): the kernel's closed-loop step written the way a Python user would,
with numpy arrays along the instance axis: every instance advances one control
period per call (profiles, ideal current sensors, speed-law inputs, the
multiscalar controller with its four PIs and the voltage circle, the inverter
model, the plant by RK4 sub-steps or by the exact hold, as the dump's `plant`
says (`rk4x<n>`, `hold<n>`), the observer by RK4 with the measured current
interpolated from i[k] to i[k+1] (or held at i[k], as the dump's `current`
says), divergence freezing and the streaming metrics), with the kernel's
operation order so the results agree to rounding. The exact hold (complex
arrays), the literature's gain designs and Kubota's PI speed law
(design_gain, `gain=`/`pi_law=` in the dump) are written from their
formulas instead: the second implementation of kernels/README.md's "Gain
designs".

  numpy_peer.py --check DUMP.txt      run the dumped instances (bench/peer_check
                                      --dump) and compare with the kernel's result
  numpy_peer.py --bench DUMP.txt N..  instance-steps/s at N instances (the dumped
                                      population tiled), median of --reps runs,
                                      at the dump's plant or --plant's
"""
import argparse
import re
import sys
import time

import numpy as np

R3 = 1.7320508075688772  # kSqrt3
MAGIC = 6755399441055744.0  # round_nearest for double


def load(path):
    with open(path) as f:
        meta = dict(kv.split("=") for kv in f.readline()[1:].split())
        names = f.readline().split()
        data = np.loadtxt(f, ndmin=2)
    return meta, {n: data[:, i].copy() for i, n in enumerate(names)}


def parse_plant(name):
    """'rk4x4' -> ('rk4', 4): RK4 sub-steps; 'hold5' -> ('hold', 5): series terms of the exact hold."""
    m = re.fullmatch(r"(rk4x|hold)([0-9]+)", name)
    if not m or int(m.group(2)) < 1:
        raise ValueError(f"unknown plant {name!r} (rk4x<sub-steps> or hold<terms>)")
    return ("rk4" if m.group(1) == "rk4x" else "hold"), int(m.group(2))


def dump_plant(meta):
    return meta.get("plant", "rk4x4")  # a dump without plant= is from a peer_check that ran RK4 x 4 only


def lmin(a, b):  # lane_min: b < a ? b : a
    return np.where(b < a, b, a)


def lmax(a, b):  # lane_max: a < b ? b : a
    return np.where(a < b, b, a)


class Drive:
    """All instances of one configuration; arrays of shape (N,)."""

    STATE = ["plant.i.a", "plant.i.b", "plant.psi.a", "plant.psi.b", "plant.omega",
             "obs.i.a", "obs.i.b", "obs.psi.a", "obs.psi.b", "obs.omega", "obs.s_filt",
             "obs.omega_filt", "obs.k_f", "ctrl.i_speed", "ctrl.i_x12", "ctrl.i_flux",
             "ctrl.i_x22", "ctrl.u_prev.a", "ctrl.u_prev.b"]

    def __init__(self, cols, nafo, Ts, plant, n=None, interpolated=True, gain="paper", pi_law=False):
        rows = len(cols["plant.a1"])
        n = rows if n is None else n
        idx = np.arange(n) % rows
        self.p = {k: v[idx].copy() for k, v in cols.items() if not k.startswith(("x0.", "x1.", "m.", "active"))}
        self.x = {k: cols["x0." + k][idx].copy() for k in self.STATE}
        z = np.zeros(n)
        self.m = {k: z.copy() for k in ["n1", "n2", "err_sq1", "err_sq2", "speed_err_sum", "torque_err_sum",
                                        "flux_cross_sum", "flux_dot_sum", "psi_sq_sum", "psi_hat_sq_sum", "te_sum",
                                        "te_sq_sum", "limit_steps"]}
        self.m["speed_err_min"] = np.full(n, np.inf)
        self.m["speed_err_max"] = np.full(n, -np.inf)
        self.m["diverged_at"] = np.full(n, np.inf)
        self.active = np.ones(n, dtype=bool)
        self.nafo, self.Ts, self.interpolated = nafo, Ts, interpolated
        self.plant_method, self.plant_n = parse_plant(plant)
        self.nafo_sign = -1.0
        self.gain, self.pi_law = gain, pi_law

    def profile(self, name, t):
        p = self.p
        v = p[f"prof.{name}.v0"]
        for k in range(1, 6):
            t0, t1 = p[f"prof.{name}.t{k - 1}"], p[f"prof.{name}.t{k}"]
            ramp = (t - t0) * p[f"prof.{name}.inv_dt{k}"]
            frac = np.where(t >= t1, 1.0, np.where(t > t0, ramp, 0.0))
            v = v + (p[f"prof.{name}.v{k}"] - p[f"prof.{name}.v{k - 1}"]) * frac
        return v

    def measure(self, pia, pib):
        p = self.p
        ph_a = pia
        ph_b = -0.5 * pia + (0.5 * R3) * pib
        ia = (1.0 + p["sensors.gain_a"]) * ph_a + p["sensors.offset_a"]
        ib = (1.0 + p["sensors.gain_b"]) * ph_b + p["sensors.offset_b"]
        quantized = p["sensors.quantum"] > 0.0
        q = np.where(quantized, p["sensors.quantum"], 1.0)
        ia = np.where(quantized, q * (((ia / q) + MAGIC) - MAGIC), ia)
        ib = np.where(quantized, q * (((ib / q) + MAGIC) - MAGIC), ib)
        return ia, (ia + 2.0 * ib) * (1.0 / R3)

    def pi_step(self, g, integ_name, err):
        p, x = self.p, self.x
        kp, ki, lim = p[f"control.{g}.kp"], p[f"control.{g}.ki"], p[f"control.{g}.limit"]
        integ = x[integ_name]
        y = kp * err + integ
        hi, lo = y > lim, y < -lim
        push = (hi & (err > 0.0)) | (lo & (err < 0.0))
        nxt = np.where(push, integ, integ + ki * err)
        x[integ_name] = lmax(-lim, lmin(lim, nxt))
        return lmax(-lim, lmin(lim, y)), hi | lo

    def step(self, k):
        p, x, m = self.p, self.x, self.m
        h = self.Ts
        t = float(k) * h
        before = {key: v for key, v in x.items()}  # arrays are replaced, never mutated

        speed_prof = self.profile("speed", t)
        torque_prof = self.profile("torque", t)
        x["plant.omega"] = speed_prof  # dynamometer: the speed is imposed

        # Measurement i[k]: two phase sensors, gain, offset, quantizer.
        pia, pib = x["plant.i.a"], x["plant.i.b"]
        ima, imb = self.measure(pia, pib)

        # Speed-law inputs held over the sample.
        oia, oib, opa, opb = x["obs.i.a"], x["obs.i.b"], x["obs.psi.a"], x["obs.psi.b"]
        e0a, e0b = oia - ima, oib - imb
        ex0 = e0a * opb - e0b * opa
        s0 = e0a * opa + e0b * opb
        kc_term = p["gains.k_c"] * p["gains.k_f_const"] * s0
        if self.nafo:
            x["obs.omega"] = self.nafo_sign * p["gains.gamma"] * (ex0 + kc_term) / (opa * opa + opb * opb)
        omega_hat = x["obs.omega"]
        gamma_p_a3 = p["gains.gamma_p"] * p["model.a3"]
        if self.pi_law:  # Kubota's PI law: omega^ = integrator + proportional part on the same bracket
            omega_hat = x["obs.omega"] - gamma_p_a3 * (ex0 + kc_term)

        # Metrics inputs at the sample instant.
        ppa, ppb, pom = x["plant.psi.a"], x["plant.psi.b"], x["plant.omega"]
        te = p["plant.lm_lr"] * (ppa * pib - ppb * pia)
        te_hat = p["model.lm_lr"] * (opa * oib - opb * oia)
        speed_err = omega_hat - pom
        iea, ieb, pea, peb = oia - pia, oib - pib, opa - ppa, opb - ppb
        err_sq = (iea * iea + ieb * ieb) + (pea * pea + peb * peb) + speed_err * speed_err

        # Multiscalar control from the estimates (or the plant when sensored).
        sensored = p["sensored"] > 0.5
        fb_om = np.where(sensored, pom, omega_hat)
        fpa, fpb = np.where(sensored, ppa, opa), np.where(sensored, ppb, opb)
        fia, fib = np.where(sensored, ima, ima), np.where(sensored, imb, imb)
        a1, a2, a3, a4, a5, a6 = (p[f"model.a{j}"] for j in range(1, 7))
        x11 = fb_om
        x12 = fpa * fib - fpb * fia
        x21 = fpa * fpa + fpb * fpb
        x22 = fpa * fia + fpb * fib
        lim = p["control.speed.limit"]
        x12_ref = lmax(-lim, lmin(lim, torque_prof / p["model.lm_lr"]))
        sat_speed = np.abs(torque_prof / p["model.lm_lr"]) > lim
        m1, _ = self.pi_step("x12", "ctrl.i_x12", x12_ref - x12)
        x22_ref, _ = self.pi_step("flux", "ctrl.i_flux", p["control.x21_ref"] - x21)
        m2, _ = self.pi_step("x22", "ctrl.i_x22", x22_ref - x22)
        inv_tv = -(a1 + a5)
        inv_a4 = 1.0 / a4
        i_sq = (x12 * x12 + x22 * x22) / x21
        u1 = (x11 * (x22 + a3 * x21) + m1 * inv_tv) * inv_a4
        u2 = (-(x11 * x12) - a2 * x21 - a6 * i_sq + m2 * inv_tv) * inv_a4
        s = 1.0 / x21
        ua = s * (u2 * fpa + u1 * (-fpb))
        ub = s * (u2 * fpb + u1 * fpa)
        mag2 = ua * ua + ub * ub
        umax = p["control.u_max"]
        over = mag2 > umax * umax
        scale = np.where(over, umax / np.sqrt(np.where(over, mag2, 1.0)), 1.0)
        ua, ub = scale * ua, scale * ub
        at_limit = sat_speed | over
        delayed = p["control.delay"] > 0.5
        uaa = np.where(delayed, x["ctrl.u_prev.a"], ua)
        uab = np.where(delayed, x["ctrl.u_prev.b"], ub)
        x["ctrl.u_prev.a"], x["ctrl.u_prev.b"] = ua, ub

        # Inverter.
        ipa = pia
        ipb = -0.5 * pia + (0.5 * R3) * pib
        ipc = -0.5 * pia - (0.5 * R3) * pib
        inv_lin = 1.0 / p["inverter.i_linear"]
        drop = p["inverter.dead_voltage"] * (1.0 - p["inverter.compensation"]) + p["inverter.threshold"]
        r_on = p["inverter.r_on"]

        def phase_error(v):
            sg = lmax(-1.0, lmin(1.0, v * inv_lin))
            return -(drop * sg) - r_on * v

        ea, eb, ec = phase_error(ipa), phase_error(ipb), phase_error(ipc)
        dua = (2.0 / 3.0) * (ea - 0.5 * eb - 0.5 * ec)
        dub = (1.0 / R3) * (eb - ec)
        g = 1.0 / (1.0 + p["inverter.dc_gain_error"])
        upa, upb = g * uaa + dua, g * uab + dub

        # Plant with the voltage held: RK4 sub-steps, or the exact hold.
        c1, c2, c3, c4, c5, c6 = (p[f"plant.a{j}"] for j in range(1, 7))
        lm_lr, inv_J = p["plant.lm_lr"], p["plant.inv_J"]
        mech = 0.0

        def plant_rhs(tau, yia, yib, ypa, ypb, yom):
            w3 = c3 * yom
            dia = c1 * yia + c2 * ypa - w3 * (-ypb) + c4 * upa
            dib = c1 * yib + c2 * ypb - w3 * ypa + c4 * upb
            dpa = c5 * ypa + yom * (-ypb) + c6 * yia
            dpb = c5 * ypb + yom * ypa + c6 * yib
            dom = mech * (lm_lr * (ypa * yib - ypb * yia) - torque_prof) * inv_J
            return dia, dib, dpa, dpb, dom

        if self.plant_method == "rk4":
            hs = h / float(self.plant_n)
            pn = (pia, pib, ppa, ppb, pom)
            for _ in range(self.plant_n):
                pn = rk4(pn, hs, plant_rhs)
        else:
            # The speed is imposed, so the electrical state x = (i, psi) obeys
            # x' = A x + b with A and b constant over the sample.
            A = ((c1, c2 - 1j * c3 * pom), (c6, c5 + 1j * pom))
            b = (c4 * (upa + 1j * upb), 0.0)
            ci, cp = exact_hold(A, b, (pia + 1j * pib, ppa + 1j * ppb), h, self.plant_n)
            pn = (ci.real, ci.imag, cp.real, cp.imag, pom)

        # Observer: one RK4 step with u held and the current interpolated
        # from i[k] to i[k+1] (sampled before the update), or held at i[k].
        if self.interpolated:
            ina, inb = self.measure(pn[0], pn[1])
            sla, slb = (1.0 / h) * (ina - ima), (1.0 / h) * (inb - imb)
        else:
            sla = slb = 0.0
        interpolated = self.interpolated
        c_alpha, c_psi, c_psi1 = p["gains.c_alpha"], p["gains.c_psi"], p["gains.c_psi1"]
        gamma_a3 = -(p["gains.gamma"] * a3)
        gamma1 = p["gains.gamma1"]
        nafo, gain, pi_law = self.nafo, self.gain, self.pi_law

        def obs_rhs(tau, yia, yib, ypa, ypb, yom):
            if interpolated:
                ea_, eb_ = yia - (ima + tau * sla), yib - (imb + tau * slb)
            else:
                ea_, eb_ = yia - ima, yib - imb
            bracket = ea_ * ypb - eb_ * ypa
            w = yom - gamma_p_a3 * (bracket + kc_term) if pi_law else yom
            w3 = a3 * w
            dia = a1 * yia + a2 * ypa - w3 * (-ypb) + a4 * uaa
            dib = a1 * yib + a2 * ypb - w3 * ypa + a4 * uab
            dpa = a5 * ypa + w * (-ypb) + a6 * yia
            dpb = a5 * ypb + w * ypa + a6 * yib
            if gain == "paper":
                wc = c_psi * w
                dia, dib = dia - c_alpha * ea_, dib - c_alpha * eb_
                dpa, dpb = dpa - c_psi1 * ea_ - wc * (-eb_), dpb - c_psi1 * eb_ - wc * ea_
            else:
                k_i, k_psi = design_gain(gain, p, w)
                ci, cp = k_i * (ea_ + 1j * eb_), k_psi * (ea_ + 1j * eb_)
                dia, dib = dia - ci.real, dib - ci.imag
                dpa, dpb = dpa - cp.real, dpb - cp.imag
            if nafo:
                dom = 0.0
            else:
                dom = gamma_a3 * (bracket + gamma1 * w + kc_term)
            return dia, dib, dpa, dpb, dom

        y0 = (oia, oib, opa, opb, omega_hat if nafo else x["obs.omega"])
        on = rk4(y0, h, obs_rhs)
        if nafo:
            on = on[:4] + (omega_hat,)

        # Divergence: freeze a lane at its last good state.
        tot = (pn[0] + pn[1] + pn[2] + pn[3] + pn[4] + on[0] + on[1] + on[2] + on[3] + on[4]
               + x["obs.s_filt"] + x["obs.omega_filt"])
        finite = (tot - tot) == 0.0
        bad = ~finite | ~(err_sq <= 1.0)
        keep = self.active & ~bad
        new = {"plant.i.a": pn[0], "plant.i.b": pn[1], "plant.psi.a": pn[2], "plant.psi.b": pn[3],
               "plant.omega": pn[4], "obs.i.a": on[0], "obs.i.b": on[1], "obs.psi.a": on[2],
               "obs.psi.b": on[3], "obs.omega": on[4]}
        x.update(new)
        for key in x:
            x[key] = np.where(keep, x[key], before[key])
        m["diverged_at"] = np.where(self.active & bad, t, m["diverged_at"])
        live = keep
        self.active = keep

        # Metrics (the whole run is the window, all in its second half).
        w = np.where(live, 1.0, 0.0)
        m["n2"] = m["n2"] + w
        m["err_sq2"] = m["err_sq2"] + w * err_sq
        m["speed_err_sum"] = m["speed_err_sum"] + w * speed_err
        m["speed_err_min"] = np.where(live, lmin(m["speed_err_min"], speed_err), m["speed_err_min"])
        m["speed_err_max"] = np.where(live, lmax(m["speed_err_max"], speed_err), m["speed_err_max"])
        m["torque_err_sum"] = m["torque_err_sum"] + w * np.abs(te_hat - te)
        qa, qb, ra, rb = opa, opb, ppa, ppb  # at the sample instant, like the other metrics
        m["flux_cross_sum"] = m["flux_cross_sum"] + w * (qa * rb - qb * ra)
        m["flux_dot_sum"] = m["flux_dot_sum"] + w * (qa * ra + qb * rb)
        m["psi_sq_sum"] = m["psi_sq_sum"] + w * (ra * ra + rb * rb)
        m["psi_hat_sq_sum"] = m["psi_hat_sq_sum"] + w * (qa * qa + qb * qb)
        m["te_sum"] = m["te_sum"] + w * te
        m["te_sq_sum"] = m["te_sq_sum"] + w * te * te
        m["limit_steps"] = m["limit_steps"] + np.where(live & at_limit, 1.0, 0.0)


def design_gain(gain, p, w):
    """The literature's observer gains (complex, on e = i^ - i: di^ -= k_i e,
    dpsi^ -= k_psi e), written from the designs' statements in the machine's
    own terms, not from the kernel's expressions (kernels/README.md, "Gain
    designs", for the sources). w: the speed the model terms use."""
    a1, a2, a3, a4, a5, a6 = (p[f"model.a{j}"] for j in range(1, 7))
    lr_lm = 1.0 / p["model.lm_lr"]
    sg = np.where(w < 0.0, -1.0, 1.0)  # sgn(w), sgn(0) = +1
    zero = np.zeros_like(w) + 0j
    if gain == "zero":
        return zero, zero
    if gain == "kubota":
        # Observer poles k times the machine's: trace(A - K C) = k trace(A),
        # det(A - K C) = k^2 det(A), A = [[a1, a2 - j a3 w], [a6, a5 + j w]].
        k = p["gains.pole_factor"]
        r11, r12, r21, r22 = a1 + 0j, a2 - 1j * a3 * w, a6 + 0j, a5 + 1j * w
        k_i = (1.0 - k) * (r11 + r22)
        det_a = r11 * r22 - r12 * r21
        k_psi = r21 - ((r11 - k_i) * r22 - k * k * det_a) / r12
        return k_i, k_psi
    # The inverse-Gamma model's gains lambda_s, lambda_R on (i - i^) in the
    # stator- and rotor-flux equations: i^ = (psi_s - psi_R)/L'sigma with
    # L'sigma = sigma Ls = 1/a4, psi_R = (Lm/Lr) psi_r.
    if gain == "inverse_gamma":
        lam_s = p["gains.lambda_s.a"] + 1j * p["gains.lambda_s.b"] * sg
        lam_r = p["gains.lambda_r.a"] + 1j * p["gains.lambda_r.b"] * sg
    elif gain == "hinkkanen_luomi":
        lam = p["gains.lambda0"] * p["gains.omega_lambda"] / np.maximum(np.abs(w), p["gains.omega_lambda"])
        lam_s, lam_r = lam * (1.0 + 1j * sg), lam * (-1.0 + 1j * sg)
    elif gain == "sangwongwanich":
        rs = -(a1 + a3 * a6) / a4  # from (4): a1 = -(Rs Lr^2 + Rr Lm^2)/(Lr w_sigma)
        alpha = -a5                # Rr / Lr
        lam_s, lam_r = -rs + p["gains.kappa"] * (alpha + 1j * w), zero
    else:
        raise ValueError(f"unknown gain design {gain!r}")
    return a4 * (lam_s - lam_r), lr_lm * lam_r


def exact_hold(A, b, x, h, terms):
    """x(h) of x' = A x + b (complex 2x2 A, 2-vectors b and x, all held over h):
    x + sum_{k=1..terms} h^k/k! A^(k-1) (A x + b), the Taylor series of the
    matrix exponential's solution truncated after `terms` terms."""
    def times_a(v):
        return (A[0][0] * v[0] + A[0][1] * v[1], A[1][0] * v[0] + A[1][1] * v[1])

    ax = times_a(x)
    t = (h * (ax[0] + b[0]), h * (ax[1] + b[1]))  # the k = 1 term
    s = t
    for k in range(2, terms + 1):
        at = times_a(t)
        t = ((h / k) * at[0], (h / k) * at[1])
        s = (s[0] + t[0], s[1] + t[1])
    return x[0] + s[0], x[1] + s[1]


def rk4(x, h, f):
    half = 0.5 * h
    k1 = f(0.0, *x)
    k2 = f(half, *(xi + half * ki for xi, ki in zip(x, k1)))
    k3 = f(half, *(xi + half * ki for xi, ki in zip(x, k2)))
    k4 = f(h, *(xi + h * ki for xi, ki in zip(x, k3)))
    sixth = h / 6.0
    return tuple(xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4))


def check(path):
    meta, cols = load(path)
    steps, Ts = int(meta["steps"]), float(meta["Ts"])
    current = meta.get("current", "interpolated")
    gain, pi_law = meta.get("gain", "paper"), meta.get("pi_law", "0") == "1"
    plant = dump_plant(meta)
    d = Drive(cols, meta["variant"] == "nafo", Ts, plant=plant, interpolated=current == "interpolated", gain=gain,
              pi_law=pi_law)
    for k in range(steps):
        d.step(k)
    worst, exact, total = 0.0, 0, 0
    for key in Drive.STATE:
        ref = cols["x1." + key]
        diff = np.abs(d.x[key] - ref) / np.maximum(1.0, np.abs(ref))
        worst = max(worst, float(diff.max()))
        exact += int(np.sum(d.x[key] == ref))
        total += ref.size
    for key, v in d.m.items():
        ref = cols["m." + key]
        same = (v == ref) | (np.isinf(v) & np.isinf(ref))
        diff = np.where(same, 0.0, np.abs(v - ref) / np.maximum(1.0, np.abs(ref)))
        worst = max(worst, float(diff.max()))
        exact += int(np.sum(same))
        total += ref.size
    inactive = int(np.sum(~d.active)) + int(np.sum(cols["active"] == 0))
    # The gain designs are written from their formulas, not in the kernel's
    # operation order: rounding differs per step, not the result.
    ok = worst <= (1e-12 if gain == "paper" else 1e-10) and inactive == 0
    print(f"peer_check numpy {meta['variant']} plant={plant} gain={gain} pi_law={int(pi_law)} current={current} "
          f"instances={len(cols['plant.a1'])} steps={steps} "
          f"max_rel={worst:.2e} bit_identical={exact}/{total} inactive={inactive} {'OK' if ok else 'FAIL'}")
    return ok


def bench(path, sizes, reps, budget, plant=None):
    meta, cols = load(path)
    Ts = float(meta["Ts"])
    plant = plant or dump_plant(meta)
    for n in sizes:
        # Enough steps for about `budget` seconds per repetition (first one calibrates).
        d = Drive(cols, meta["variant"] == "nafo", Ts, plant=plant, n=n)
        t0 = time.perf_counter()
        d.step(0)
        per_step = time.perf_counter() - t0
        steps = max(3, int(budget / max(per_step, 1e-6)))
        rates, cpu_rates = [], []
        k = 1
        for _ in range(reps):
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(steps):
                d.step(k)
                k += 1
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            rates.append(n * steps / dt)
            cpu_rates.append(n * steps / dc)
        rates.sort()
        cpu_rates.sort()
        active = float(np.mean(d.active))
        print(f"numpy_peer {meta['variant']} plant={plant} instances={n} steps={steps} reps={reps} "
              f"inst_steps_per_s_median={rates[len(rates) // 2]:.6g} min={rates[0]:.6g} max={rates[-1]:.6g} "
              f"per_cpu_s_median={cpu_rates[len(cpu_rates) // 2]:.6g} active={active:.3f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", metavar="DUMP")
    ap.add_argument("--bench", metavar="DUMP")
    ap.add_argument("sizes", nargs="*", type=int, default=[1000, 10000, 100000])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=1.0, help="time per repetition")
    ap.add_argument("--plant", help="--bench at this plant (rk4x<n>, hold<n>) instead of the dump's")
    a = ap.parse_args()
    if a.plant:
        try:
            parse_plant(a.plant)
        except ValueError as e:
            ap.error(str(e))
    ok = True
    if a.check:
        ok = check(a.check)
    if a.bench:
        bench(a.bench, a.sizes, a.reps, a.seconds, a.plant)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
