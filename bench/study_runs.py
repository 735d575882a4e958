"""One `imrobust run` of a study for the measuring scripts of bench/
(precision.py, adaptive.py): the command, its failure, and what it wrote."""
import csv
import json
import os
import subprocess
import sys


def run_study(imrobust, study, out, sets, threads, tool):
    """`imrobust run STUDY --out OUT --force` with `--set` for each of SETS;
    on failure prints the command and its stderr as TOOL and exits 2.
    Returns (manifest, map rows by (observer, speed, torque))."""
    cmd = [imrobust, "run", study, "--out", out, "--quiet", "--no-render", "--force"]
    if threads:
        cmd += ["--threads", str(threads)]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(f"{tool}: {' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
        sys.exit(2)
    with open(os.path.join(out, "manifest.json")) as f:
        manifest = json.load(f)
    with open(os.path.join(out, "map.csv")) as f:
        rows = {(r["observer"], r["speed"], r["torque"]): r for r in csv.DictReader(f)}
    return manifest, rows
