#!/usr/bin/env python3
"""What adaptive sampling saves, and what it changes (issue 18's targets).

Runs each study twice with the same imrobust, dense (as the study has it)
and with `adaptive.sequential = true` (plus any --set given), and reports:

- instance-steps of each run and their ratio: planned (manifest
  counts.instance_steps: every instance over the whole horizon), executed
  (run.instance_steps_executed: an instance stops when it diverges) and the
  kernel's lane-steps (run.lane_steps: what the cores ran, padding and
  frozen lanes included), and the wall time of each;
- per decision level L (adaptive.levels, default [0.5]): the fraction of
  (cell, observer) rows whose verdict `p_unstable > L` differs from the
  dense run's, among the rows where the dense run's own exact interval does
  not straddle L (the target: at most 1 %), and how many rows straddle;
- the samples used per row (mean, and the share that stopped at the first
  round).

    bench/adaptive.py build/engine/imrobust                 # default, full_plane, bench/paper_map.toml
    bench/adaptive.py IMROBUST [STUDY...] [--set KEY=VALUE]... [--keep DIR] [--threads N]

Exit status 0 whatever it finds (this measures; it does not gate), 2 on a
failed run.
"""
import argparse
import os
import tempfile

from study_runs import run_study

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_STUDIES = [os.path.join(HERE, "..", "studies", "default.toml"),
                   os.path.join(HERE, "..", "studies", "full_plane.toml"),
                   os.path.join(HERE, "paper_map.toml")]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("imrobust")
    ap.add_argument("studies", nargs="*")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE for the adaptive run (repeatable)")
    ap.add_argument("--keep", help="keep the runs under this directory")
    ap.add_argument("--threads", type=int)
    a = ap.parse_args()
    studies = a.studies or DEFAULT_STUDIES
    base = a.keep or tempfile.mkdtemp(prefix="imrobust_adaptive_")
    for study in studies:
        name = os.path.splitext(os.path.basename(study))[0]
        md, dense = run_study(a.imrobust, study, os.path.join(base, name + "_dense"), [], a.threads, "adaptive.py")
        ma, adap = run_study(a.imrobust, study, os.path.join(base, name + "_adaptive"),
                             ["adaptive.sequential=true"] + a.set, a.threads, "adaptive.py")
        levels = ma.get("adaptive", {}).get("levels", [0.5])
        sd, sa = md["counts"]["instance_steps"], ma["counts"]["instance_steps"]
        wd, wa = md["run"]["wall_time_s"], ma["run"]["wall_time_s"]
        print(f"{name}: {md['counts']['cells']} cells x {md['counts']['observers']} observers x "
              f"{md['counts']['samples']} samples")
        ed, ea = md["run"]["instance_steps_executed"], ma["run"]["instance_steps_executed"]
        ld, la = md["run"]["lane_steps"], ma["run"]["lane_steps"]
        print(f"  instance-steps planned (every instance to the horizon): dense {sd:.4g}, adaptive {sa:.4g}: "
              f"{sd / sa:.2f}x fewer")
        print(f"  instance-steps executed (to the horizon or divergence): dense {ed:.4g}, adaptive {ea:.4g}: "
              f"{ed / ea:.2f}x fewer")
        print(f"  kernel lane-steps (what the cores ran, padding and frozen lanes included): dense {ld:.4g}, "
              f"adaptive {la:.4g}: {ld / la:.2f}x fewer; live-lane fraction {md['run']['live_lane_fraction']:.3f} "
              f"and {ma['run']['live_lane_fraction']:.3f}")
        print(f"  wall {wd:.2f} s -> {wa:.2f} s ({wd / wa:.2f}x)")
        computed = [r for r in adap.values() if r.get("computed", "1") == "1"]
        used = [int(r["samples"]) for r in computed]
        first = ma.get("adaptive", {}).get("round", 0)
        if "cells_filled" in ma["counts"]:
            print(f"  cells: {ma['counts']['cells_computed']} computed, {ma['counts']['cells_filled']} filled "
                  f"(adaptive.coarse = {ma['study']['adaptive']['coarse']})")
        print(f"  samples used per computed row: mean {sum(used) / len(used):.1f} of {md['counts']['samples']}, "
              f"{sum(u == first for u in used)} of {len(used)} rows stopped at the first round ({first})")
        for level in levels:
            decided = differ = 0
            where = []
            for key, d in dense.items():
                s = adap[key]
                if float(d["p_unstable_exact_lo"]) <= level <= float(d["p_unstable_exact_hi"]):
                    continue
                decided += 1
                if (float(d["p_unstable"]) > level) != (float(s["p_unstable"]) > level):
                    differ += 1
                    where.append(f"{key[0]} ({key[1]}, {key[2]}): dense {d['p_unstable']}, adaptive {s['p_unstable']}")
            print(f"  level {level}: {differ} of {decided} rows decided by the dense run differ "
                  f"({100 * differ / max(1, decided):.2f} %; target <= 1 %); "
                  f"{len(dense) - decided} rows straddle it in the dense run")
            for w in where[:10]:
                print("    " + w)
    if not a.keep:
        print(f"(runs in {base})")


if __name__ == "__main__":
    main()
