#!/usr/bin/env python3
"""Every shipped study's outputs, byte for byte, from two imrobust executables.

A refactor of the engine must not change what any study writes. This script
runs every study of studies/ (or --studies DIR) at a reduced size with two
executables, BEFORE and AFTER, with identical arguments, and compares what
they wrote:

    # before a refactor: keep the current executable
    cp build/engine/imrobust /tmp/imrobust_before
    # ... refactor, rebuild ...
    tests/engine/same_outputs.py /tmp/imrobust_before build/engine/imrobust

    # or let the script build the old revision itself (a temporary git
    # worktree of this repository, configured with -DIMROBUST_TESTS=OFF
    # -DIMROBUST_BENCH=OFF -DIMROBUST_PLOTS=OFF, Release, through ccache when
    # it is installed; only the imrobust target is built; the worktree is
    # removed afterwards)
    tests/engine/same_outputs.py --rev main build/engine/imrobust

usage: same_outputs.py BEFORE AFTER [--studies DIR] [--keep DIR] [-j N]
                       [--only NAME]... [--ignore KEY]... [--list]
       same_outputs.py --rev GITREV AFTER [the same options]
       same_outputs.py --self-test IMROBUST [--studies DIR] [-j N]

What runs, for every studies/*.toml (the overrides: --list prints them):
- `imrobust run STUDY --out D --quiet --no-render --set ...`, shrunk with
  `--set`: at most 2 speeds (the two middle values of the study's grid,
  near zero speed where the observers differ) x 2 torques (the first and the
  last of its grid: deepest regenerating and motoring), at most 4 samples,
  and run.duration at most 1 s, except in the time-domain studies (a
  [profile], a standstill start, speed mode or uncertainty.step_at), which
  keep their duration and profiles (and, being one cell but fig13b's two,
  their trace.csv and table.md).
  Observers, gains, filters, uncertainty, inverter and sensor errors,
  thresholds, profiles and sampling stay as the study has them.
- `imrobust linearize STUDY --out D2 --quiet --no-render --set ...` (every
  shipped study is accepted by linearize): the same grid, the headline scan
  at about 15 speeds instead of 281 (linear.headline.speed_step), every
  [[linear.sweep]] and [[linear.mismatch]] at 3 values (from, middle, to),
  every [[linear.tf]] at 5 frequencies, and at most 4 samples with
  linear.monte_carlo. A study without a [linear] table that linearize
  refuses (exit 2) on both sides with the same message counts as the same.
- for studies/default.toml also `imrobust simulate STUDY --speed 0.05
  --torque -0.75 --sample 1 --out D3 --quiet --no-render` (the study as it
  is: one sample of one cell).
With -j N > 1 (default 2) N commands run at once, each with --threads 1
(when the executable's `run`/`linearize` accept --threads; every file is
byte-identical for any --threads, engine/README.md).

What is compared, for every command's output directory:
- the same files on both sides (PNGs are not drawn: --no-render);
- every CSV and other text file byte for byte (the first differing line is
  printed, with its line number and, for CSVs, the first differing column);
- manifest.json as JSON, without the keys that differ between two runs of
  one executable or between any two executables, and nothing else:
    run.wall_time_s, run.instance_steps_per_s (run), run.cells_per_s
    (linearize), linear.monte_carlo.wall_time_s and
    linear.monte_carlo.sample_cells_per_s (linearize with monte_carlo):
    timings, which vary from run to run of the same executable;
    build.executable_fnv1a: a hash of the executable file itself.
  The rest of "build" (version, compiler, flags, precision, lanes) and of
  "run" (threads, cells and instance-steps computed and executed) is
  compared: it is the same for two builds of the same sources with the same
  options. --ignore KEY (a dotted path, fnmatch wildcards per key, e.g.
  --ignore build.flags) removes more where a change is intended;
- cells.jsonl and linear.jsonl (run's and linearize's records) line by
  line as JSON, the records in cell or task order (threads finish them in
  any order), without each line's seal (crc32) and the study id (study_id,
  and each record's "study"), which hash the build facts including
  executable_fnv1a, and without the header's identity.build keys ignored
  in the manifest. A linear.jsonl only in AFTER, and a run.tasks_computed
  only in AFTER's manifest, are not a difference: an executable from
  before linearize's records writes neither.

Output: one line per study and command, `STUDY COMMAND: same`, or
`STUDY COMMAND: differs: FILE ...` followed by indented lines with the first
difference (both lines, `<` BEFORE and `>` AFTER), or `STUDY COMMAND: FAILED`
with the command and its stderr. Exit status: 0 all same, 1 something
differs, 2 bad usage, a build that failed or a command that failed.

--keep DIR keeps the outputs (DIR/before/STUDY/COMMAND, DIR/after/...; DIR
must not exist or be empty); without it they go to a temporary directory.

--self-test IMROBUST is the checker's own test (ctest
engine.SameOutputs.DetectsAChangedNumber): it writes a wrapper executable
that forwards to IMROBUST with one extra `--set init.speed_error=0.021` (a
number every Monte-Carlo cell depends on) and runs this script with
IMROBUST as BEFORE and the wrapper as AFTER on studies/default.toml; it
passes (exit 0) when that comparison exits 1 and names map.csv, with a line
number, as the run's first differing file.

Python 3.11 or later (tomllib reads the studies); standard library only.
"""
import argparse
import concurrent.futures
import fnmatch
import json
import math
import os
import shlex
import shutil
import stat
import subprocess
import sys
import tempfile

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

# Manifest keys left out of the comparison (dotted paths, fnmatch per key).
IGNORED = [
    "run.wall_time_s",
    "run.instance_steps_per_s",
    "run.cells_per_s",
    "linear.monte_carlo.wall_time_s",
    "linear.monte_carlo.sample_cells_per_s",
    "build.executable_fnv1a",
]

# Reduced sizes.
MAX_SPEEDS = 2
MAX_TORQUES = 2
MAX_SAMPLES = 4
MAX_DURATION = 1.0       # s, map studies only
HEADLINE_POINTS = 15     # speeds of the linear.headline scan
SWEEP_POINTS = 3
TF_STEPS = 5

# The loader's defaults (studies/README.md, "Keys") where a study leaves a
# key out and the default is large.
DEFAULT_GRID = {"speed": [-0.3, -0.2, -0.1, -0.05, 0.0, 0.05, 0.1, 0.2, 0.3],
                "torque": [-0.85, -0.5, 0.0, 0.5, 0.85]}
DEFAULT_SAMPLES = 16
DEFAULT_DURATION = 2.0
DEFAULT_HEADLINE = {"speed_from": 0.6, "speed_to": -0.1, "speed_step": 0.0025}
DEFAULT_TF_STEPS = 121
DEFAULT_MISMATCH_VALUES = {"from": 0.8, "to": 1.2, "steps": 41}

SIMULATE = {"default": ["--speed", "0.05", "--torque", "-0.75", "--sample", "1"]}
PERTURBATION = "init.speed_error=0.021"


class Usage(Exception):
    pass


# ---------------------------------------------------------------- overrides

def toml_value(v):
    """v as a TOML value (the --set syntax), exact for floats."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"not a finite number: {v}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ",".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ",".join(f"{toml_key(k)}={toml_value(x)}" for k, x in v.items()) + "}"
    raise ValueError(f"no TOML form for {v!r}")


def toml_key(k):
    return k if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k) else json.dumps(k)


def nice(x):
    return float(f"{x:.12g}")


def grid_values(v):
    if isinstance(v, list):
        return v
    n = int(v["steps"])
    a, b = v["from"], v["to"]
    return [a] if n == 1 else [nice(a + (b - a) * i / (n - 1)) for i in range(n)]


def middle(values, n):
    """n consecutive values from the middle (index (len-1)//2 on)."""
    if len(values) <= n:
        return values
    i = min((len(values) - 1) // 2, len(values) - n)
    return values[i:i + n]


def ends(values):
    return values if len(values) <= 2 else [values[0], values[-1]]


def fewer(values, n):
    """A sweep's or mismatch's values at n points: from, middle, to."""
    if isinstance(values, dict):
        return dict(values, steps=min(int(values["steps"]), n))
    if len(values) <= n:
        return values
    return [values[0], values[len(values) // 2], values[-1]]


def is_time_domain(st):
    return ("profile" in st or st.get("init", {}).get("start") == "standstill"
            or st.get("control", {}).get("mode") == "speed" or "step_at" in st.get("uncertainty", {}))


def grid_sets(st):
    g = st.get("grid", {})
    sets = []
    for key, pick in (("speed", lambda v: middle(v, MAX_SPEEDS)), ("torque", lambda v: ends(v)[:MAX_TORQUES])):
        given = g.get(key, DEFAULT_GRID[key])
        values = pick(grid_values(given))
        if values != given:  # a study's own short list stays as it is
            sets.append(f"grid.{key}={toml_value(values)}")
    return sets


def samples_set(st):
    n = st.get("mc", {}).get("samples", DEFAULT_SAMPLES)
    return [f"mc.samples={min(n, MAX_SAMPLES)}"] if n > MAX_SAMPLES else []


def run_sets(st):
    sets = grid_sets(st) + samples_set(st)
    d = st.get("run", {}).get("duration", DEFAULT_DURATION)
    if not is_time_domain(st) and d > MAX_DURATION:
        sets.append(f"run.duration={toml_value(MAX_DURATION)}")
    return sets


def entries(v):
    return v if isinstance(v, list) else [v]


def linearize_sets(st):
    lin = st.get("linear", {})
    sets = grid_sets(st)
    if lin.get("monte_carlo", False):
        sets += samples_set(st)
    hl = dict(DEFAULT_HEADLINE, **lin.get("headline", {}))
    step = float(f"{abs(hl['speed_from'] - hl['speed_to']) / (HEADLINE_POINTS - 1):.2g}")
    if step > hl["speed_step"]:
        sets.append(f"linear.headline.speed_step={toml_value(step)}")
    if "sweep" in lin:
        new = [dict(e, values=fewer(e["values"], SWEEP_POINTS)) if "values" in e else e
               for e in entries(lin["sweep"])]
        if isinstance(lin["sweep"], dict):
            if "values" in new[0]:  # (required: the study is refused without)
                sets.append(f"linear.sweep.values={toml_value(new[0]['values'])}")
        else:
            sets.append(f"linear.sweep={toml_value(new)}")
    if "tf" in lin:
        new = [dict(e, steps=min(int(e.get("steps", DEFAULT_TF_STEPS)), TF_STEPS)) for e in entries(lin["tf"])]
        if isinstance(lin["tf"], dict):
            sets.append(f"linear.tf.steps={new[0]['steps']}")
        else:
            sets.append(f"linear.tf={toml_value(new)}")
    if "mismatch" in lin:
        new = [dict(e, values=fewer(e.get("values", DEFAULT_MISMATCH_VALUES), SWEEP_POINTS))
               for e in entries(lin["mismatch"])]
        if isinstance(lin["mismatch"], dict):
            sets.append(f"linear.mismatch.values={toml_value(new[0]['values'])}")
        else:
            sets.append(f"linear.mismatch={toml_value(new)}")
    return sets


class Job:
    """One command on one study: the same arguments for both executables."""

    def __init__(self, study, path, command, args, required=True):
        self.study, self.path, self.command, self.args, self.required = study, path, command, args, required

    @property
    def name(self):
        return f"{self.study} {self.command}"

    def argv(self, exe, out, threads):
        a = [exe, self.command, self.path, "--out", out, "--quiet", "--no-render"]
        if threads is not None:
            a += ["--threads", str(threads)]
        for s in self.args:
            a += s if isinstance(s, list) else ["--set", s]
        return a


def plan(studies_dir, only):
    if tomllib is None:
        raise Usage("needs Python 3.11 or later (tomllib)")
    if not os.path.isdir(studies_dir):
        raise Usage(f"--studies {studies_dir}: not a directory")
    names = sorted(f[:-5] for f in os.listdir(studies_dir) if f.endswith(".toml"))
    if not names:
        raise Usage(f"--studies {studies_dir}: no *.toml")
    for n in only:
        if n not in names:
            raise Usage(f"--only {n}: no {n}.toml in {studies_dir}")
    jobs = []
    for n in names:
        if only and n not in only:
            continue
        path = os.path.abspath(os.path.join(studies_dir, n + ".toml"))
        try:
            with open(path, "rb") as f:
                st = tomllib.load(f)
        except (OSError, tomllib.TOMLDecodeError) as e:
            raise Usage(f"{path}: {e}")
        jobs.append(Job(n, path, "run", run_sets(st)))
        jobs.append(Job(n, path, "linearize", linearize_sets(st), required="linear" in st))
        if n in SIMULATE:
            jobs.append(Job(n, path, "simulate", [SIMULATE[n]]))
    return jobs


# ---------------------------------------------------------------- comparison

def strip(obj, patterns, prefix=""):
    """obj without the dotted paths matching any pattern (fnmatch per key)."""
    if not isinstance(obj, dict):
        return obj
    out = {}
    for k, v in obj.items():
        path = prefix + k
        if any(matches(path, p) for p in patterns):
            continue
        out[k] = strip(v, patterns, path + ".")
    return out


def matches(path, pattern):
    a, b = path.split("."), pattern.split(".")
    return len(a) == len(b) and all(fnmatch.fnmatchcase(x, y) for x, y in zip(a, b))


def first_json_difference(a, b, path=""):
    """(path, a's value, b's value) of the first difference, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            p = f"{path}.{k}" if path else k
            if k not in a:
                return p, "(missing)", b[k]
            if k not in b:
                return p, a[k], "(missing)"
            d = first_json_difference(a[k], b[k], p)
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_json_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        if len(a) != len(b):
            i = min(len(a), len(b))
            return (f"{path}[{i}] (BEFORE has {len(a)} items, AFTER {len(b)})",
                    a[i] if i < len(a) else "(missing)", b[i] if i < len(b) else "(missing)")
        return None
    if type(a) is not type(b) or (a != b and not (isinstance(a, float) and math.isnan(a) and math.isnan(b))):
        return path, a, b
    return None


def show(v):
    s = v.rstrip("\n") if isinstance(v, str) else json.dumps(v)
    return s if len(s) <= 400 else s[:400] + f"... ({len(s)} characters)"


def json_report(name, d):
    path, x, y = d
    return [f"{name}: {path}", f"< {show(x)}", f"> {show(y)}"]


def compare_text(name, a, b):
    if a == b:
        return None
    la, lb = a.splitlines(keepends=True), b.splitlines(keepends=True)
    for i in range(max(len(la), len(lb))):
        x = la[i] if i < len(la) else None
        y = lb[i] if i < len(lb) else None
        if x == y:
            continue
        where = f"{name} line {i + 1}"
        if x is None or y is None:
            where += f" (BEFORE has {len(la)} lines, AFTER {len(lb)})"
        elif x.rstrip(b"\r\n") == y.rstrip(b"\r\n"):
            where += " (line ending)"
        elif name.endswith(".csv") and la:
            header = la[0].rstrip(b"\r\n").split(b",")
            fx, fy = x.rstrip(b"\r\n").split(b","), y.rstrip(b"\r\n").split(b",")
            for c, (p, q) in enumerate(zip(fx, fy)):
                if p != q:
                    col = header[c].decode("utf-8", "replace") if c < len(header) and i > 0 else str(c + 1)
                    where += f", column {col}"
                    break
            else:
                where += f" ({len(fx)} fields against {len(fy)})"

        def txt(line):
            return "(end of file)" if line is None else line.decode("utf-8", "replace").rstrip("\r\n")
        return [where, f"< {txt(x)}", f"> {txt(y)}"]
    return [f"{name}: differs in bytes"]


def compare_manifest(name, a, b, patterns):
    try:
        ja, jb = json.loads(a), json.loads(b)
    except ValueError as e:
        return compare_text(name, a, b) or [f"{name}: not JSON: {e}"]
    new = [k for k in NEW_KEYS if not has_path(ja, k)]
    d = first_json_difference(strip(ja, patterns), strip(jb, patterns + new))
    return json_report(name, d) if d else None


def has_path(obj, dotted):
    for k in dotted.split("."):
        if not isinstance(obj, dict) or k not in obj:
            return False
        obj = obj[k]
    return True


RECORD_SEAL = ["crc32", "study_id", "study"]


def records(text, patterns):
    """cells.jsonl or linear.jsonl as (header, {cell or task: record}, problems) without seals and ids."""
    lines = text.decode("utf-8", "replace").splitlines()
    header, cells, problems = None, {}, []
    for n, line in enumerate(lines, 1):
        try:
            j = json.loads(line)
        except ValueError:
            problems.append(f"line {n} is not JSON")
            continue
        j = {k: v for k, v in j.items() if k not in RECORD_SEAL}
        if n == 1:
            header = strip(j, ["identity." + p for p in patterns])
        elif "cell" in j or "task" in j:
            key = j["cell"] if "cell" in j else j["task"]
            if key in cells:
                problems.append(f"cell or task {key} recorded twice")
            cells[key] = j
        else:
            problems.append(f"line {n} has no cell or task")
    return header, cells, problems


def compare_records(name, a, b, patterns):
    ha, ca, pa = records(a, patterns)
    hb, cb, pb = records(b, patterns)
    if pa or pb:
        return [f"{name}: BEFORE: {'; '.join(pa) or 'ok'}; AFTER: {'; '.join(pb) or 'ok'}"]
    d = first_json_difference(ha, hb)
    if d:
        return json_report(f"{name} header", d)
    keys = sorted(set(ca) | set(cb), key=lambda c: (not isinstance(c, int), c if isinstance(c, int) else str(c)))
    for c in keys:
        if c not in ca or c not in cb:
            return [f"{name}: cell or task {c} recorded only in {'AFTER' if c not in ca else 'BEFORE'}"]
        d = first_json_difference(ca[c], cb[c])
        if d:
            return json_report(f"{name} cell {c}", d)
    return None


MAPS = ("map.csv", "linear_map.csv", "trace.csv")
RECORDS = ("cells.jsonl", "linear.jsonl")
# Records and manifest keys an executable before them does not write: only
# in AFTER they are not a difference (both sides' are compared).
NEW_FILES = ("linear.jsonl",)
NEW_KEYS = ("run.tasks_computed",)


def rank(rel):
    """The order of the comparison: the maps, other CSVs, other files, the records, the manifest."""
    base = os.path.basename(rel)
    if base == "manifest.json":
        return 4
    if base in RECORDS:
        return 3
    if base in MAPS:
        return 0
    return 1 if base.endswith(".csv") else 2


def listing(d):
    out = []
    for root, _, files in os.walk(d):
        for f in files:
            out.append(os.path.relpath(os.path.join(root, f), d))
    return set(out)


def compare_dirs(a, b, patterns):
    """None if the two output directories hold the same results, else report lines:
    the first difference, then the other files that differ."""
    fa, fb = listing(a), listing(b)
    fb -= {r for r in fb - fa if os.path.basename(r) in NEW_FILES}
    only = sorted(fa ^ fb, key=lambda r: (rank(r), r))
    if only:
        return [f"{only[0]}: only in {'BEFORE' if only[0] in fa else 'AFTER'}",
                f"BEFORE: {' '.join(sorted(fa, key=lambda r: (rank(r), r)))}",
                f"AFTER:  {' '.join(sorted(fb, key=lambda r: (rank(r), r)))}"]
    first, others = None, []
    for rel in sorted(fa, key=lambda r: (rank(r), r)):
        with open(os.path.join(a, rel), "rb") as f:
            x = f.read()
        with open(os.path.join(b, rel), "rb") as f:
            y = f.read()
        if rank(rel) == 4:
            r = compare_manifest(rel, x, y, patterns)
        elif rank(rel) == 3:
            r = compare_records(rel, x, y, patterns)
        else:
            r = compare_text(rel, x, y)
        if r and first is None:
            first = r
        elif r:
            others.append(rel)
    if first and others:
        first = first + [f"(also differ: {' '.join(others)})"]
    return first


# ---------------------------------------------------------------- running

def accepts_threads(exe, command, cache={}):
    key = (exe, command)
    if key not in cache:
        try:
            p = subprocess.run([exe, command, "--help"], capture_output=True, text=True, timeout=60)
            cache[key] = "--threads" in p.stdout + p.stderr
        except (OSError, subprocess.TimeoutExpired):
            cache[key] = False
    return cache[key]


def run_side(job, exe, out, parallel):
    threads = 1 if parallel and accepts_threads(exe, job.command) else None
    argv = job.argv(exe, out, threads)
    try:
        p = subprocess.run(argv, capture_output=True, text=True, timeout=1800)
        rc, err = p.returncode, p.stderr + p.stdout
    except (OSError, subprocess.TimeoutExpired) as e:
        rc, err = -1, str(e)
    with open(out + ".log", "w") as f:
        f.write(shlex.join(argv) + f"\nexit {rc}\n" + err)
    return argv, rc, err


def do_job(job, before, after, work, parallel, patterns):
    """(status, lines): status 'same', 'differs' or 'failed'."""
    sides = []
    for label, exe in (("before", before), ("after", after)):
        out = os.path.join(work, label, job.study, job.command)
        os.makedirs(os.path.dirname(out), exist_ok=True)
        sides.append(run_side(job, exe, out, parallel))
    (argv_a, rc_a, err_a), (argv_b, rc_b, err_b) = sides

    def message(err, exe, label):  # without what differs by construction: the paths
        return err.replace(os.path.join(work, label), "OUT").replace(exe, "IMROBUST")
    if (not job.required and rc_a == 2 and rc_b == 2
            and message(err_a, before, "before") == message(err_b, after, "after")):
        first = (err_a.strip().splitlines() or [""])[-1]
        return "same", [f"{job.name}: same (refused by both, exit 2: {first})"]
    if rc_a != 0 or rc_b != 0:
        lines = [f"{job.name}: FAILED"]
        for label, argv, rc, err in (("BEFORE", argv_a, rc_a, err_a), ("AFTER", argv_b, rc_b, err_b)):
            if rc != 0:
                lines.append(f"  {label} exit {rc}: {shlex.join(argv)}")
                lines += ["    " + x for x in err.rstrip().splitlines()]
        return "failed", lines
    r = compare_dirs(os.path.join(work, "before", job.study, job.command),
                     os.path.join(work, "after", job.study, job.command), patterns)
    if r is None:
        return "same", [f"{job.name}: same"]
    return "differs", [f"{job.name}: differs: {r[0]}"] + ["    " + x for x in r[1:]]


def git(*args, cwd=REPO):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True)


def build_rev(rev, work, keep):
    """imrobust built from revision rev of this repository (a temporary worktree)."""
    top = git("rev-parse", "--show-toplevel")
    if top.returncode != 0:
        raise Usage(f"--rev: {REPO} is not a git repository: {top.stderr.strip()}")
    commit = git("rev-parse", "--verify", "--quiet", rev + "^{commit}")
    if commit.returncode != 0:
        raise Usage(f"--rev {rev}: not a revision of {top.stdout.strip()}")
    commit = commit.stdout.strip()
    tree = tempfile.mkdtemp(prefix="same_outputs_rev_")
    log = os.path.join(keep or work, f"build_{commit[:12]}.log")
    exe = os.path.join(work, f"imrobust_{commit[:12]}")
    print(f"building imrobust at {rev} ({commit[:12]}) in {tree} (log {log})", file=sys.stderr, flush=True)
    added = git("worktree", "add", "--detach", tree, commit)
    try:
        if added.returncode != 0:
            raise Usage(f"--rev: git worktree add failed: {added.stderr.strip()}")
        build = os.path.join(tree, "build")
        configure = ["cmake", "-S", tree, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DIMROBUST_TESTS=OFF",
                     "-DIMROBUST_BENCH=OFF", "-DIMROBUST_PLOTS=OFF"]
        env = dict(os.environ)
        if shutil.which("ccache"):
            configure.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
            env.setdefault("CCACHE_BASEDIR", tree)
        compile_ = ["cmake", "--build", build, "--target", "imrobust", "-j", str(os.cpu_count() or 2)]
        with open(log, "w") as f:
            for cmd in (configure, compile_):
                f.write("$ " + " ".join(cmd) + "\n")
                f.flush()
                if subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env=env).returncode != 0:
                    f.close()
                    tail = open(log, errors="replace").read().splitlines()[-40:]
                    print("\n".join(tail), file=sys.stderr)
                    if not keep:  # work is removed on the way out
                        kept = os.path.join(tempfile.gettempdir(), os.path.basename(log))
                        shutil.copy(log, kept)
                        log = kept
                    raise Usage(f"--rev {rev}: the build failed (log {log})")
        shutil.copy2(os.path.join(build, "engine", "imrobust"), exe)
    finally:
        git("worktree", "remove", "--force", tree)
        shutil.rmtree(tree, ignore_errors=True)
        git("worktree", "prune")
    return exe


def executable(path, what):
    p = shutil.which(path) if os.sep not in path else path
    if not p or not os.path.isfile(p) or not os.access(p, os.X_OK):
        raise Usage(f"{what} {path}: not an executable file")
    return os.path.abspath(p)


def compare(before, after, args, work):
    jobs = plan(args.studies, args.only)
    parallel = args.jobs > 1
    patterns = IGNORED + args.ignore
    results = [None] * len(jobs)
    worst = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(do_job, j, before, after, work, parallel, patterns): i for i, j in enumerate(jobs)}
        shown = 0
        for fut in concurrent.futures.as_completed(futures):
            results[futures[fut]] = fut.result()
            while shown < len(jobs) and results[shown] is not None:  # in the plan's order
                status, lines = results[shown]
                print("\n".join(lines), flush=True)
                worst = max(worst, {"same": 0, "differs": 1, "failed": 2}[status])
                shown += 1
    n = {s: sum(1 for r in results if r[0] == s) for s in ("same", "differs", "failed")}
    print(f"{len(jobs)} commands: {n['same']} same, {n['differs']} differ, {n['failed']} failed", flush=True)
    return worst


def self_test(imrobust, args):
    """The checker must fail on an AFTER that changes one number (see the docstring)."""
    with tempfile.TemporaryDirectory(prefix="same_outputs_self_") as d:
        wrapper = os.path.join(d, "imrobust_perturbed")
        with open(wrapper, "w") as f:
            f.write(f"#!{sys.executable}\n"
                    "# imrobust with one extra --set: the self-test of same_outputs.py\n"
                    "import os, sys\n"
                    f"exe = {imrobust!r}\n"
                    "a = sys.argv[1:]\n"
                    f"extra = ['--set', {PERTURBATION!r}] if a and a[0] in ('run', 'linearize', 'simulate') "
                    "and '--help' not in a else []\n"
                    "os.execv(exe, [exe] + a + extra)\n")
        os.chmod(wrapper, os.stat(wrapper).st_mode | stat.S_IXUSR)
        cmd = [sys.executable, os.path.abspath(__file__), imrobust, wrapper, "--studies", args.studies,
               "--only", "default", "-j", str(args.jobs)]
        print("$ " + " ".join(cmd), flush=True)
        p = subprocess.run(cmd, capture_output=True, text=True)
        print(p.stdout + p.stderr, end="", flush=True)
    want = "default run: differs: map.csv line "
    ok = p.returncode == 1 and any(line.startswith(want) for line in p.stdout.splitlines())
    print(f"self-test: {'ok' if ok else 'FAILED'}: AFTER with --set {PERTURBATION} must exit 1 (exit {p.returncode}) "
          f"and print '{want}N'")
    return 0 if ok else 1


def main(argv):
    intro, rest = __doc__.split("\nusage: ", 1)
    ap = argparse.ArgumentParser(prog="same_outputs.py", description=intro,
                                 usage="%(prog)s BEFORE AFTER [options]\n"
                                       "       %(prog)s --rev GITREV AFTER [options]\n"
                                       "       %(prog)s --self-test IMROBUST [--studies DIR] [-j N]",
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=rest.split("\n\n", 1)[1])
    ap.add_argument("executables", nargs="*", metavar="BEFORE AFTER")
    ap.add_argument("--rev", metavar="GITREV", help="build BEFORE from this revision of the repository")
    ap.add_argument("--studies", default=os.path.join(REPO, "studies"), metavar="DIR",
                    help="the studies (default: studies/ of this repository)")
    ap.add_argument("--keep", metavar="DIR", help="keep the outputs in DIR/before and DIR/after")
    ap.add_argument("-j", dest="jobs", type=int, default=2, metavar="N", help="commands at once (default 2)")
    ap.add_argument("--only", action="append", default=[], metavar="NAME",
                    help="only this study (file name without .toml); repeatable")
    ap.add_argument("--ignore", action="append", default=[], metavar="KEY",
                    help="also leave this manifest key out (dotted path); repeatable")
    ap.add_argument("--list", action="store_true", help="print the commands' arguments and exit")
    ap.add_argument("--self-test", metavar="IMROBUST", help="the checker's own test (see the docstring)")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return 0 if e.code == 0 else 2
    try:
        if args.jobs < 1:
            raise Usage("-j must be at least 1")
        if args.list:
            for j in plan(args.studies, args.only):
                print(shlex.join(j.argv("imrobust", "DIR", None)))
            return 0
        if args.self_test:
            if args.executables or args.rev:
                raise Usage("--self-test takes no BEFORE, AFTER or --rev")
            return self_test(executable(args.self_test, "--self-test"), args)
        want = 1 if args.rev else 2
        if len(args.executables) != want:
            raise Usage("give BEFORE and AFTER, or --rev GITREV and AFTER")
        if args.keep:
            if os.path.exists(args.keep) and (not os.path.isdir(args.keep) or os.listdir(args.keep)):
                raise Usage(f"--keep {args.keep}: exists and is not an empty directory")
            os.makedirs(args.keep, exist_ok=True)
        after = executable(args.executables[-1], "AFTER")
        before = None if args.rev else executable(args.executables[0], "BEFORE")
        tmp = tempfile.mkdtemp(prefix="same_outputs_")
        try:
            if args.rev:
                before = build_rev(args.rev, tmp, args.keep and os.path.abspath(args.keep))
            work = os.path.abspath(args.keep) if args.keep else tmp
            return compare(before, after, args, work)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    except Usage as e:
        print(f"same_outputs.py: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("same_outputs.py: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
