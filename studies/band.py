#!/usr/bin/python3
"""Where an observer's unstable cells lie against the omega_s = 0 line, per
observer of a run's map.csv (the numbers studies/README.md quotes):

  studies/band.py DIR/map.csv [--strip 0.03]

Each cell's omega_s is the nominal machine's at the cell's steady state,
omega + Rr T / psi_ref^2 (Rr and the flux reference from DIR/manifest.json):
map.csv's own omega_s is the samples' mean and is empty where all diverged.

unstable_fraction  mean p_unstable over the feasible cells
cells_p_gt_half    cells with p_unstable > 0.5
widest_half        the largest |omega_s| of a cell with p_unstable > 0.5
beyond_strip       unstable cells (p > 0) with |omega_s| > strip, their max p
motoring_beyond    of those, the motoring ones (omega * T > 0)
lost, oscillating  mean p_lost and p_oscillating (the unstable samples by kind)
worst_err_stable   the largest err_ss_max of a cell with no unstable sample

  studies/band.py DIR/map.csv --speed-bands 0.15,0.8

instead: mean p_unstable over all feasible cells and over |omega| >= 0.8,
0.15 <= |omega| < 0.8 and |omega| < 0.15 (the remark4.toml table).
"""
import argparse
import csv
import json
import os
from collections import defaultdict


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("map_csv")
    ap.add_argument("--strip", type=float, default=0.03, help="half-width of the strip, rad per p.u. time")
    ap.add_argument("--speed-bands", help="LO,HI: mean p_unstable by |omega| band instead")
    a = ap.parse_args()
    with open(os.path.join(os.path.dirname(os.path.abspath(a.map_csv)), "manifest.json")) as f:
        study = json.load(f)["study"]
    rr = study["machine"]["per_unit"]["Rr"]
    psi_sq = study["control"]["flux_ref"]
    rows = defaultdict(list)
    with open(a.map_csv) as f:
        for r in csv.DictReader(f):
            if r["feasible"] == "1":
                rows[r["observer"]].append(r)
    if a.speed_bands:
        lo, hi = (float(x) for x in a.speed_bands.split(","))
        print(f"observer,all,abs_omega_ge_{hi:g},{lo:g}_to_{hi:g},below_{lo:g}")
        for obs, rs in rows.items():
            def mean(sel):
                v = [float(r["p_unstable"]) for r in rs if sel(abs(float(r["omega"])))]
                return sum(v) / len(v) if v else float("nan")
            print(f"{obs},{mean(lambda w: True):.3f},{mean(lambda w: w >= hi - 1e-9):.3f},"
                  f"{mean(lambda w: lo - 1e-9 <= w < hi - 1e-9):.3f},{mean(lambda w: w < lo - 1e-9):.3f}")
        return
    print("observer,unstable_fraction,cells_p_gt_half,widest_half,beyond_strip,beyond_strip_max_p,motoring_beyond,"
          "lost,oscillating,worst_err_stable")
    for obs, rs in rows.items():
        p = [float(r["p_unstable"]) for r in rs]
        ws = [abs(float(r["speed"]) + rr * float(r["torque"]) / psi_sq) for r in rs]
        half = [w for w, q in zip(ws, p) if q > 0.5]
        beyond = [(r, q) for r, w, q in zip(rs, ws, p) if q > 0 and w > a.strip]
        motoring = [r for r, _ in beyond if float(r["speed"]) * float(r["torque"]) > 0]
        lost = [float(r.get("p_lost", "nan")) for r in rs]
        osc = [float(r.get("p_oscillating", "nan")) for r in rs]
        worst = max((float(r["err_ss_max"]) for r, q in zip(rs, p) if q == 0), default=float("nan"))
        print(f"{obs},{sum(p) / len(p):.3f},{len(half)},{max(half) if half else 0:.3f},{len(beyond)},"
              f"{max((q for _, q in beyond), default=0):.2f},{len(motoring)},{sum(lost) / len(lost):.3f},"
              f"{sum(osc) / len(osc):.3f},{worst:.4f}")


if __name__ == "__main__":
    main()
