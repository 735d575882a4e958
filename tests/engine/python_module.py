#!/usr/bin/python3
"""`import imrobust` (engine/python) against the CLI it wraps: the same small
study run from Python and by the imrobust executable gives the same CSVs
byte for byte once Python's columns are formatted as the engine formats
numbers; errors are Python exceptions naming file, line and key; the GIL is
free while the engine runs; Ctrl-C stops a run as SIGINT stops the CLI, and
resume=True continues it.

    python_module.py IMROBUST      (with the module's directory on PYTHONPATH)
"""
import csv
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import imrobust

STUDY = {
    "study": {"name": "py_small"},
    "grid": {"speed": [-0.05, 0.0, 0.1], "torque": [-0.5, 0.5]},
    "mc": {"samples": 4, "seed": 3},
    "uncertainty": {"Rs": {"uniform": 0.1}},
    "run": {"duration": 0.3},
    "observers": [{"label": "afo", "kind": "afo", "k_c": 0.0},
                  {"label": "robust", "kind": "afo", "k_c": 6.0, "k_f": "sign_hat"}],
}
STUDY_TOML = """[study]
name = "py_small"
[grid]
speed = [-0.05, 0.0, 0.1]
torque = [-0.5, 0.5]
[mc]
samples = 4
seed = 3
[uncertainty]
Rs = { uniform = 0.1 }
[run]
duration = 0.3
[[observers]]
label = "afo"
kind = "afo"
k_c = 0.0
[[observers]]
label = "robust"
kind = "afo"
k_c = 6.0
k_f = "sign_hat"
"""

failures = []


def check(what, ok, detail=""):
    print(("ok   " if ok else "FAIL ") + what + ("" if ok else ": " + detail))
    if not ok:
        failures.append(what)


def same_table(name, columns, cli_csv):
    """Python's columns, formatted as the engine writes numbers, against the CLI's file."""
    with open(cli_csv, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    if list(columns) != header:
        check(name + ": columns", False, f"{list(columns)} vs {header}")
        return
    lengths = {len(v) for v in columns.values()}
    check(name + ": every column as long as the file", lengths == {len(body)}, str(lengths))
    bad = []
    for j, col in enumerate(header):
        values = columns[col]
        for k, row in enumerate(body):
            v, field = values[k], row[j]
            if isinstance(v, str):
                same = v == field
            elif math.isnan(v):
                same = field in ("", "nan")
            else:
                same = imrobust.format_number(float(v)) == field
            if not same:
                bad.append(f"{col} row {k + 2}: {v!r} vs {field!r}")
    check(f"{name}: every field as the CLI wrote it ({len(body)} rows)", not bad, "; ".join(bad[:5]))


def main(exe):
    tmp = Path(tempfile.mkdtemp(prefix="imrobust_py_"))
    (tmp / "small.toml").write_text(STUDY_TOML)

    # load: a dict and a file resolve to the same study; errors are exceptions.
    st = imrobust.load(STUDY)
    check("load(dict) resolves the study", st.name == "py_small" and st.resolved["mc"]["samples"] == 4)
    check("load(file) resolves it alike",
          imrobust.load(tmp / "small.toml").resolved == st.resolved)
    check("load(None) is the built-in default", imrobust.load().name == "default")
    try:
        imrobust.load(tmp / "small.toml", ["observer.gamma=true"])
        check("a bad override raises", False)
    except imrobust.StudyError as e:
        i = e.issues[0]
        check("StudyError is a ValueError naming the key", isinstance(e, ValueError) and i["key"] == "observer.gamma",
              repr(e.issues))
    (tmp / "bad.toml").write_text("[grid]\nspeed = [0.0]\n[mc]\nsamples = -1\n")
    try:
        imrobust.load(tmp / "bad.toml")
        check("a bad file raises", False)
    except imrobust.StudyError as e:
        i = e.issues[0]
        check("the error names the file, line and key",
              i["source"].endswith("bad.toml") and i["line"] == 4 and i["key"] == "mc.samples"
              and str(e).startswith(str(tmp / "bad.toml") + ":4:"), str(e))
    try:
        imrobust.load({"grid": {"speed": [object()]}})
        check("a non-TOML value raises", False)
    except TypeError as e:
        check("a non-TOML value is a TypeError naming its key", "grid.speed" in str(e), str(e))

    # run: Python's arrays are the CLI's CSVs.
    py = imrobust.run(STUDY, out=tmp / "py")
    subprocess.run([exe, "run", str(tmp / "small.toml"), "--out", str(tmp / "cli"), "--quiet", "--no-render"],
                   check=True)
    for name in ("map", "observers", "samples"):
        same_table(name + ".csv", py[name], tmp / "cli" / (name + ".csv"))
    cli_manifest = json.loads((tmp / "cli" / "manifest.json").read_text())
    check("the manifest is a dict with the study as resolved", py["manifest"]["study"] == cli_manifest["study"])
    check("numeric columns are float64 arrays",
          str(py["map"]["p_unstable"].dtype) == "float64" and isinstance(py["map"]["observer"], list))

    # simulate and linearize alike.
    sim = imrobust.simulate(STUDY, 0.05, -0.5, sample=0, out=tmp / "py_sim")
    subprocess.run([exe, "simulate", str(tmp / "small.toml"), "--speed", "0.05", "--torque", "-0.5", "--sample", "0",
                    "--out", str(tmp / "cli_sim"), "--quiet", "--no-render"], check=True)
    same_table("trace.csv", sim["trace"], tmp / "cli_sim" / "trace.csv")
    lin = imrobust.linearize(STUDY, out=tmp / "py_lin")
    subprocess.run([exe, "linearize", str(tmp / "small.toml"), "--out", str(tmp / "cli_lin"), "--quiet",
                    "--no-render"], check=True)
    same_table("linear_map.csv", lin["linear_map"], tmp / "cli_lin" / "linear_map.csv")
    tol = imrobust.tolerance(STUDY, out=tmp / "py_tol")
    subprocess.run([exe, "tolerance", str(tmp / "small.toml"), "--out", str(tmp / "cli_tol"), "--quiet",
                    "--no-render"], check=True)
    same_table("tolerance.csv", tol["tolerance"], tmp / "cli_tol" / "tolerance.csv")

    # The GIL is free while the engine runs: another thread counts meanwhile.
    counted = [0]
    running = threading.Event()
    def count():
        running.set()
        while running.is_set():
            counted[0] += 1
            time.sleep(0.001)
    t = threading.Thread(target=count)
    t.start()
    running.wait()
    imrobust.run(STUDY, ["run.duration=2.0", "mc.samples=64"], out=tmp / "py_gil")
    running.clear()
    t.join()
    check("another Python thread runs while the engine does", counted[0] > 50, str(counted[0]))

    # Ctrl-C: a child process interrupts its own run once its first cell is
    # recorded (whatever the machine's speed); it raises KeyboardInterrupt soon.
    long = ["run.duration=10", "mc.samples=64", "grid.speed=[-0.3,-0.2,-0.1,-0.05,-0.02,0,0.02,0.05,0.1,0.2,0.3,0.4]"]
    records = tmp / "py_int" / "cells.jsonl"
    child = f"""
import os, signal, threading, time, imrobust
def interrupt():
    while True:
        try:
            if sum(1 for _ in open({str(records)!r})) > 1:
                break
        except OSError:
            pass
        time.sleep(0.005)
    global t0
    t0 = time.time()
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=interrupt, daemon=True).start()
try:
    imrobust.run({STUDY!r}, {long!r}, out={str(tmp / "py_int")!r})
    print("finished")
except KeyboardInterrupt:
    print("interrupted", round(time.time() - t0, 1))
"""
    r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=120)
    words = r.stdout.split()
    check("Ctrl-C raises KeyboardInterrupt", words[:1] == ["interrupted"], r.stdout + r.stderr)
    check("within 10 s of the signal", len(words) == 2 and float(words[1]) < 10, r.stdout)
    # As the CLI's SIGINT: the finished cells recorded and in map.csv, the
    # manifest saying the run is not complete (resume=True continues it).
    manifest = tmp / "py_int" / "manifest.json"
    done = json.loads(manifest.read_text()) if manifest.exists() else {}
    cells = sum(1 for _ in open(tmp / "py_int" / "cells.jsonl")) - 1 if (tmp / "py_int" / "cells.jsonl").exists() else 0
    check("the interrupted run keeps its finished cells, marked incomplete",
          done.get("complete") is False and 0 < cells < 24, f"complete={done.get('complete')}, {cells} cells")
    resumed = imrobust.run(STUDY, long, out=tmp / "py_int", resume=True)
    check("resume=True completes it", resumed["manifest"]["complete"] is True and len(resumed["map"]["speed"]) == 48)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
