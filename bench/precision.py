#!/usr/bin/env python3
"""Do float and double lanes classify a study's cells alike?

Runs each study twice with the same imrobust, `run.precision = "double"` and
`"float"` (every other key as the study has it), and compares the two maps
cell by cell and observer by observer:

- the fraction of cells whose verdict `p_unstable > 0.5` differs, and whose
  `p_unstable > 0` differs (the two verdicts a map is read for), over the
  feasible cells;
- the fraction of instances whose outcome class differs (instances.csv), and
  where they sit: the cells that differ, with both p_unstable values;
- both runs' instance-steps/s (manifest.json), so the rate float buys is
  measured in the same run.

    bench/precision.py build/engine/imrobust                 # default, baselines, full_plane
    bench/precision.py build/engine/imrobust studies/x.toml  # others
    bench/precision.py IMROBUST [STUDY...] [--set KEY=VALUE]... [--keep DIR] [--threads N]

Exit status 0 whatever the verdict (this measures; it does not gate), 2 on
a failed run.
"""
import argparse
import csv
import os
import tempfile

from study_runs import run_study

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_STUDIES = [os.path.join(HERE, "..", "studies", s) for s in ("default.toml", "baselines.toml", "full_plane.toml")]
LIMIT = 0.005  # the largest fraction of differing verdicts at which float is offered


def run(imrobust, study, out, precision, extra, threads):
    manifest, cells = run_study(imrobust, study, out, [f'run.precision="{precision}"'] + extra, threads, "precision.py")
    with open(os.path.join(out, "instances.csv")) as f:
        inst = {(r["observer"], r["cell"], r["sample"]): r["outcome"] for r in csv.DictReader(f)}
    return manifest, cells, inst


def p_of(row):
    return float(row["p_unstable"]) if row.get("feasible", "1") == "1" and row["p_unstable"] != "" else None


def compare(name, a, b):
    (ma, ca, ia), (mb, cb, ib) = a, b
    assert ca.keys() == cb.keys() and ia.keys() == ib.keys(), "the two runs have different cells or instances"
    n = half = any_ = 0
    differing = []
    for key in sorted(ca):
        pa, pb = p_of(ca[key]), p_of(cb[key])
        if pa is None or pb is None:
            continue
        n += 1
        d_half, d_any = (pa > 0.5) != (pb > 0.5), (pa > 0) != (pb > 0)
        half += d_half
        any_ += d_any
        if pa != pb:
            differing.append((key, pa, pb))
    inst_diff = sum(ia[k] != ib[k] for k in ia)
    ra, rb = ma["run"]["instance_steps_per_s"], mb["run"]["instance_steps_per_s"]
    ok = n > 0 and half / n < LIMIT and any_ / n < LIMIT
    print(f"## {name}: {n} feasible cells (observer x speed x torque), {len(ia)} instances")
    print(f"  p_unstable > 0.5 differs: {half} cells ({100.0 * half / max(n, 1):.2f} %);  "
          f"p_unstable > 0 differs: {any_} cells ({100.0 * any_ / max(n, 1):.2f} %);  "
          f"p_unstable differs at all: {len(differing)} cells")
    print(f"  instance outcomes differ: {inst_diff} of {len(ia)} ({100.0 * inst_diff / max(len(ia), 1):.2f} %)")
    print(f"  instance-steps/s: double {ra:.3g} ({ma['build']['lane_type']}), float {rb:.3g} ({mb['build']['lane_type']}): "
          f"float/double {rb / ra:.2f}x")
    for (obs, speed, torque), pa, pb in differing[:12]:
        print(f"    {obs} speed {speed} torque {torque}: double {pa:.4g}, float {pb:.4g}")
    if len(differing) > 12:
        print(f"    ... {len(differing) - 12} more")
    print(f"  verdict: {'alike' if ok else 'NOT alike'} (limit {100 * LIMIT:.1f} % of cells for both verdicts)")
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("imrobust")
    ap.add_argument("studies", nargs="*")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE for both runs")
    ap.add_argument("--keep", help="write the runs under DIR instead of a temporary directory")
    ap.add_argument("--threads", type=int, default=0)
    a = ap.parse_args()
    studies = a.studies or DEFAULT_STUDIES
    root = a.keep or tempfile.mkdtemp(prefix="imr_precision_")
    alike = []
    for study in studies:
        name = os.path.splitext(os.path.basename(study))[0]
        runs = [run(a.imrobust, study, os.path.join(root, name, p), p, a.set, a.threads) for p in ("double", "float")]
        alike.append(compare(name, *runs))
    print(f"all alike: {'yes' if all(alike) else 'no'}" + ("" if a.keep else f" (runs in {root})"))


if __name__ == "__main__":
    main()
