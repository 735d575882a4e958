#!/usr/bin/python3
"""studies/my_motor.toml against the classical equivalent circuit, in numpy,
sharing no code with kernels/ or engine/:

- the nameplate agrees with its circuit: at rated voltage, frequency and
  slip the circuit draws the rated current and makes the rated torque
  (air gap, within 3 %);
- imrobust's per-unit values are the circuit's divided by the nameplate's
  base (U_b = U_n, I_b = sqrt(3) I_n);
- imrobust's flux reference, the flux at which the rated point needs the
  rated voltage, is the circuit's rotor flux at rated voltage, speed and
  torque (found here by the stator frequency that gives that torque);
- imrobust's PI gains are the rule of studies/README.md ("Your own
  machine"), computed here from its formulas.

    my_motor_check.py IMROBUST STUDIES_DIR
"""
import cmath
import json
import math
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path


def main(imrobust, studies):
    study = tomllib.loads((Path(studies) / "my_motor.toml").read_text())
    m, n = study["machine"], study["machine"]["nameplate"]
    p = 2  # 1430 rpm at 50 Hz
    v_ph = n["voltage"] / math.sqrt(3)
    w = 2 * math.pi * n["frequency"]
    lls, llr = m["Ls"] - m["Lm"], m["Lr"] - m["Lm"]

    def circuit(omega_s, omega_r):
        """Stator and rotor currents (phasors, per phase) at stator angular
        frequency omega_s (rad/s) and electrical rotor speed omega_r, rated voltage."""
        slip_w = omega_s - omega_r
        zs = m["Rs"] + 1j * omega_s * lls
        zm = 1j * omega_s * m["Lm"]
        zr = m["Rr"] * omega_s / slip_w + 1j * omega_s * llr
        i_s = v_ph / (zs + zm * zr / (zm + zr))
        i_r = -i_s * zm / (zm + zr)
        torque = 3 * p * abs(i_r) ** 2 * m["Rr"] / slip_w  # air gap power / (slip omega / p)
        return i_s, i_r, torque

    omega_r = w * n["speed"] / (60 * n["frequency"] / p)
    i_s, _, torque = circuit(w, omega_r)
    rated_torque = n["power"] / (n["speed"] * 2 * math.pi / 60)
    failures = []
    def check(what, got, want, rel):
        ok = abs(got / want - 1) <= rel
        print(f"{'ok  ' if ok else 'FAIL'} {what}: {got:.6g} vs {want:.6g} (within {rel:g})")
        if not ok:
            failures.append(what)

    check("rated current (A)", abs(i_s), n["current"], 0.03)
    check("rated torque (N m)", torque, rated_torque, 0.03)

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        subprocess.run([imrobust, "run", str(Path(studies) / "my_motor.toml"), "--out", str(out), "--quiet",
                        "--no-render", "--set", "mc.samples=1", "--set", "run.duration=0.01",
                        "--set", "grid.speed=[0]", "--set", "grid.torque=[0]"], check=True)
        s = json.loads((out / "manifest.json").read_text())["study"]
    pu, control = s["machine"]["per_unit"], s["control"]
    i_b = math.sqrt(3) * n["current"]
    z_b = n["voltage"] / i_b
    p_b = n["voltage"] * i_b
    for key, si, scale in [("Rs", m["Rs"], 1 / z_b), ("Rr", m["Rr"], 1 / z_b), ("Lm", m["Lm"], w / z_b),
                           ("Ls", m["Ls"], w / z_b), ("Lr", m["Lr"], w / z_b)]:
        check(f"{key} (p.u.)", pu[key], si * scale, 1e-12)
    j_pu = w * m["J"] * (w / p) ** 2 / p_b
    check("J (p.u.)", pu["J"], j_pu, 1e-12)

    # The rated point at rated voltage: the stator frequency whose torque is
    # the rated one at the rated speed, then the rotor flux there.
    lo, hi = omega_r + 1e-6, omega_r + 0.2 * w
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if circuit(mid, omega_r)[2] < rated_torque else (lo, mid)
    omega_s = (lo + hi) / 2
    i_s, i_r, _ = circuit(omega_s, omega_r)
    psi_r = abs(m["Lm"] * i_s + m["Lr"] * i_r) * math.sqrt(3)  # power-invariant vector, V s
    psi_b = n["voltage"] / w
    check("flux_ref (|psi_r|^2, p.u.)", control["flux_ref"], (psi_r / psi_b) ** 2, 1e-6)

    # The rule, from its statement (per-unit machine, Ts in p.u. time).
    Rs, Rr, Lm, Ls, Lr, J = (pu[k] for k in ("Rs", "Rr", "Lm", "Ls", "Lr", "J"))
    ts = 150e-6 * w
    # The decoupled x12 = psi x i moves with both the stator transient time
    # constant and the rotor's: 1/T_v = 1/T_s' + 1/T_r.
    t_s = (Ls - Lm * Lm / Lr) / (Rs + Rr * Lm * Lm / (Lr * Lr))
    t_v = 1 / (1 / t_s + Rr / Lr)
    t_f = Lr / (2 * Rr)
    w_i = 0.1 / ts
    w_f, w_n = w_i / 5, w_i / 25
    kp_i = w_i * t_v - 1
    kp_f = (w_f * t_f - 1) / Lm
    kp_n = w_n * J * Lr / Lm
    want = {"x12_kp": kp_i, "x12_ki": kp_i * ts * w_i / 16, "x22_kp": kp_i, "x22_ki": kp_i * ts * w_i / 16,
            "flux_kp": kp_f, "flux_ki": kp_f * ts * w_f / 12, "speed_kp": kp_n, "speed_ki": kp_n * ts * w_n / 2.5}
    for key, value in want.items():
        check(key, control[key], value, 1e-9)
    torque_base = p_b * p / w
    check("torque_limit (p.u.)", control["torque_limit"], 1.2 * rated_torque / torque_base, 1e-12)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
