#!/usr/bin/python3
"""The default study from Python (engine/python/README.md), and what pandas
does with its results. It draws nothing: the maps are imrobust's own PNGs
(render=True writes them), and any plotting library takes these frames.

    PYTHONPATH=build/engine/python studies/python_example.py [OUT]

OUT (default out/python_example) holds the run as `imrobust run` writes it;
a second call with the same OUT and resume=True continues an interrupted one.
"""
import sys

import pandas as pd

import imrobust

out = sys.argv[1] if len(sys.argv) > 1 else "out/python_example"

# The built-in default study (None), a path, or a dict of its tables; the
# overrides are the CLI's --set. A bad key raises imrobust.StudyError.
study = imrobust.load(None, ["mc.samples=16"])
print(study, "with", study.resolved["mc"]["samples"], "samples")

r = imrobust.run(study, out=out, force=True)
cells = pd.DataFrame(r["map"])            # one row per (observer, cell)
machines = pd.DataFrame(r["samples"])     # one row per sample: its model errors
observers = pd.DataFrame(r["observers"])  # one row per observer, with intervals

# Each observer's map as a speed x torque table of p_unstable.
for label, one in cells.groupby("observer"):
    table = one.pivot(index="torque", columns="speed", values="p_unstable").sort_index(ascending=False)
    print(f"\n{label}: p_unstable (rows: torque, columns: speed)")
    print(table.round(2).to_string())

# The regenerating low-speed quadrants, ranked by how often each observer fails there.
low = cells[(cells.speed.abs() <= 0.1) & (cells.speed * cells.torque < 0)]
print("\nmean p_unstable where |omega| <= 0.1 p.u. and regenerating:")
print(low.groupby("observer").p_unstable.mean().sort_values().to_string())

# The whole map's verdict with its intervals (Wilson, and bootstrapped by machine).
print()
print(observers[["observer", "unstable_fraction", "wilson_lo", "wilson_hi", "machine_bootstrap_lo",
                 "machine_bootstrap_hi"]].to_string(index=False))

# Which model errors the run drew, as the engine recorded them.
print("\nthe samples' model errors (ratios to the plant's):")
print(machines.filter(like="_ratio").describe().loc[["min", "mean", "max"]].round(3).to_string())
print("\nmanifest:", r["manifest"]["run"]["instance_steps_per_s"], "instance-steps/s; files in", r["dir"])
