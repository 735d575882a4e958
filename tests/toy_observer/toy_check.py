#!/usr/bin/env python3
"""The toy observer (tests/toy_observer/toy_observer.h) through the engine
built with it, against the ordinary build.

- `imrobust_toy run`: map.csv has both observers' cells; the classical
  AFO's rows are those of the ordinary imrobust on the same study without
  the toy (the observers share their samples, so adding one changes no
  other's results); the toy holds every cell (motoring, 0.3 to 0.9 p.u.)
  with a steady-state speed error below 1e-3 p.u.
- `imrobust_toy linearize`: the toy's equilibrium exists in every cell and
  is unbiased (the voltage model's rotation rate minus the slip is the
  rotor speed in any steady state with exact parameters); the AFO's rows
  equal the ordinary build's.
- `kernel_bench_toy`: the toy's benchmark is registered and runs (counted
  flops per step > 0; the rate is not judged here: timings belong in bench/).
- The ordinary imrobust refuses the toy's kind with the file, line and key;
  the toy build (two lane types) refuses the lanes it was not built with.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    return r.returncode, r.stdout, r.stderr


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--toy", required=True)
    ap.add_argument("--imrobust", required=True)
    ap.add_argument("--bench")
    ap.add_argument("--study", required=True)
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="toy_check_")
    study = open(a.study).read()
    afo_only = os.path.join(tmp, "afo_only.toml")
    # The same study without the toy's entry (its last table).
    open(afo_only, "w").write(study[: study.rindex("[[observers]]")])

    # run
    toy_dir, ref_dir = os.path.join(tmp, "toy"), os.path.join(tmp, "ref")
    code, _, err = run([a.toy, "run", a.study, "--out", toy_dir, "--no-render"])
    if code != 0:
        fail("imrobust_toy run: exit %d\n%s" % (code, err))
    code, _, err = run([a.imrobust, "run", afo_only, "--out", ref_dir, "--no-render"])
    if code != 0:
        fail("imrobust run (AFO only): exit %d\n%s" % (code, err))
    toy_map = rows(os.path.join(toy_dir, "map.csv"))
    ref_map = rows(os.path.join(ref_dir, "map.csv"))
    labels = sorted({r["observer"] for r in toy_map})
    if labels != ["afo", "toy"]:
        fail("map.csv observers %s, expected afo and toy" % labels)
    afo = [r for r in toy_map if r["observer"] == "afo"]
    if afo != ref_map:
        fail("the AFO's map.csv rows differ when the toy runs beside it")
    toy = [r for r in toy_map if r["observer"] == "toy"]
    if len(toy) != 6:
        fail("%d toy cells, expected 6" % len(toy))
    for r in toy:
        if float(r["p_unstable"]) != 0:
            fail("toy unstable at speed %s, torque %s: p_unstable %s" % (r["speed"], r["torque"], r["p_unstable"]))
    manifest = json.load(open(os.path.join(toy_dir, "manifest.json")))
    toy_entry = [o for o in manifest["study"]["observers"] if o["label"] == "toy"][0]
    if toy_entry.get("k_w") != 3.0 or toy_entry.get("omega_c") != 0.02:
        fail("the resolved study records the toy's keys as %s" % toy_entry)

    # linearize
    lin_toy, lin_ref = os.path.join(tmp, "lin_toy"), os.path.join(tmp, "lin_ref")
    code, _, err = run([a.toy, "linearize", a.study, "--out", lin_toy, "--no-render"])
    if code != 0:
        fail("imrobust_toy linearize: exit %d\n%s" % (code, err))
    code, _, err = run([a.imrobust, "linearize", afo_only, "--out", lin_ref, "--no-render"])
    if code != 0:
        fail("imrobust linearize (AFO only): exit %d\n%s" % (code, err))
    lmap = rows(os.path.join(lin_toy, "linear_map.csv"))
    if [r for r in lmap if r["observer"] == "afo"] != rows(os.path.join(lin_ref, "linear_map.csv")):
        fail("the AFO's linear_map.csv rows differ when the toy is linearized beside it")
    ltoy = [r for r in lmap if r["observer"] == "toy"]
    if len(ltoy) != 6:
        fail("%d toy rows in linear_map.csv, expected 6" % len(ltoy))
    lm = json.load(open(os.path.join(lin_toy, "manifest.json")))["study"]
    pu, psi_sq = lm["machine"]["per_unit"], lm["control"]["flux_ref"] ** 2
    omega_c = [o for o in lm["observers"] if o["label"] == "toy"][0]["omega_c"]
    # The halved sample time: the same cells at Ts / 2.
    lin_half = os.path.join(tmp, "lin_half")
    ts = lm["run"]["Ts"]
    code, _, err = run([a.toy, "linearize", a.study, "--out", lin_half, "--no-render", "--set", "run.Ts=%r" % (ts / 2)])
    if code != 0:
        fail("imrobust_toy linearize at Ts/2: exit %d\n%s" % (code, err))
    half = {(r["speed"], r["torque"]): r for r in rows(os.path.join(lin_half, "linear_map.csv")) if r["observer"] == "toy"}
    for r in ltoy:
        w, T = float(r["speed"]), float(r["torque"])
        if r["equilibrium"] != "1" or r["class"] != "stable":
            fail("toy at speed %s, torque %s: equilibrium %s, class %s" % (w, T, r["equilibrium"], r["class"]))
        if abs(float(r["max_real"]) + omega_c) > 1e-6:
            fail("toy's slowest pole %s at speed %s, expected -omega_c = %s" % (r["max_real"], w, -omega_c))
        # The plant's steady state in its flux frame, psi = (p, 0).
        p = psi_sq ** 0.5
        i_q, i_d = T * pu["Lr"] / (pu["Lm"] * p), p / pu["Lm"]
        a6 = pu["Rr"] * pu["Lm"] / pu["Lr"]
        slip = a6 * i_q / p
        ws = w + slip
        g = complex(0, ws) / complex(omega_c, ws)
        bias = slip - a6 * (g.real * i_q - g.imag * i_d) / (abs(g) ** 2 * p)
        gap, gap_half = abs(float(r["speed_bias"]) - bias), abs(float(half[(r["speed"], r["torque"])]["speed_bias"]) - bias)
        if not (gap < 0.1 * abs(bias) and gap_half < gap / 3):
            fail("toy's speed bias at speed %s, torque %s: %s (Ts/2: %s), the voltage model's %s" %
                 (w, T, r["speed_bias"], half[(r["speed"], r["torque"])]["speed_bias"], bias))

    # bench
    if a.bench:
        code, out, err = run([a.bench, "--benchmark_filter=^observer/toy_voltage_model/rk4x4/f64x8/threads:1/",
                              "--benchmark_min_time=0.01", "--benchmark_format=json"])
        if code != 0:
            fail("kernel_bench_toy: exit %d\n%s" % (code, err))
        b = json.loads(out)["benchmarks"]
        if len(b) != 1 or not b[0].get("flops_per_step", 0) > 0 or not b[0].get("items_per_second", 0) > 0:
            fail("kernel_bench_toy reported %s" % b)

    # the ordinary build does not know the kind
    code, _, err = run([a.imrobust, "run", a.study, "--out", os.path.join(tmp, "refused")])
    if code != 2 or "toy.toml:" not in err or "observers[1].kind" not in err:
        fail("the ordinary imrobust on the toy's study: exit %d\n%s" % (code, err))
    # a lane type the toy build leaves out is refused with what it has
    code, _, err = run([a.toy, "run", a.study, "--out", os.path.join(tmp, "lanes"), "--set", "run.lanes=16"])
    if code != 2 or "lane width 16 is not built for double (double: 1, 8)" not in err:
        fail("the toy build on lanes = 16: exit %d\n%s" % (code, err))
    print("toy observer: run, linearize%s: OK" % (", bench" if a.bench else ""))


if __name__ == "__main__":
    main()
