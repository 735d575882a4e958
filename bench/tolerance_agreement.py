#!/usr/bin/env python3
"""Linear against simulated tolerance, from one `imrobust tolerance` run
with `tolerance.monte_carlo = true` (its tolerance.csv and tolerance_mc.csv):
how the two limits' kinds pair up over every (cell, observer, error, side),
and where both find a limit, how far apart they are in half-widths.

    imrobust tolerance studies/default.toml --out DIR --set tolerance.monte_carlo=true \\
        --set tolerance.box=false --set tolerance.curve_steps=0 --set run.duration=10
    bench/tolerance_agreement.py DIR

studies/README.md ("Tolerance", "By simulation") quotes its output.
"""
import csv
import json
import statistics
import sys
from collections import Counter, defaultdict
from pathlib import Path


def rows(path):
    with open(path, newline="") as f:
        return {(r["speed"], r["torque"], r["observer"], r["error"]): r for r in csv.DictReader(f)}


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    d = Path(argv[1])
    lin, mc = rows(d / "tolerance.csv"), rows(d / "tolerance_mc.csv")
    accuracy = json.loads((d / "manifest.json").read_text())["tolerance"]["accuracy"]
    kinds = Counter()
    apart = defaultdict(list)
    for key, l in lin.items():
        m = mc[key]
        hw = float(l["half_width"])
        for side in ("lower", "upper"):
            lk, mk = l[side + "_limit"], m[side + "_limit"]
            kinds[(lk, mk)] += 1
            if lk in ("unstable", "no_equilibrium") and mk == "unstable":
                apart[(key[2], lk)].append(((float(m[side]) - float(l[side])) / hw, key, side, l[side], m[side]))
    print("sides by (linear limit, simulated limit):")
    for (lk, mk), n in sorted(kinds.items()):
        print(f"  {lk:>16} {mk:>10} {n:6d}")
    print(f"\nboth found a limit: (simulated - linear) / half-width; one bisection step = {accuracy} half-widths")
    print(f"  {'observer':>14} {'linear':>15} {'sides':>6} {'median':>8} {'<=1 step':>9} {'<=0.05':>7}")
    for (obs, lk), v in sorted(apart.items()):
        a = [x[0] for x in v]
        step = sum(abs(x) <= accuracy * (1 + 1e-9) for x in a)
        near = sum(abs(x) <= 0.05 for x in a)
        print(f"  {obs:>14} {lk:>15} {len(a):6d} {statistics.median(a):8.3f} {step:9d} {near:7d}")
    print("\nthe farthest apart, each way:")
    every = sorted(x for v in apart.values() for x in v)
    for x in every[:3] + every[-3:]:
        (speed, torque, obs, err), side = x[1], x[2]
        print(f"  {obs} {err} {side} at ({speed}, {torque}): linear {float(x[3]):.4f}, simulated {float(x[4]):.4f}")


if __name__ == "__main__":
    main(sys.argv)
