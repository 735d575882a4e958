#!/usr/bin/env python3
"""The key reference of studies/README.md against the study loader.

The reference is written by hand beside the code that reads the keys; this
keeps the two from drifting. An empty study, loaded by imrobust, records every
key with its default in its manifest ("study"). Every such key must have a
row in the reference, and every default the reference states as a value (a
number, a quoted string, a list, `none`) must be the loader's. Defaults
given in words ("file name without .toml", "from reading") are not compared.

usage: key_reference.py IMROBUST STUDIES_README
"""
import json
import math
import os
import re
import subprocess
import sys
import tempfile

# Recorded by the loader, not keys of a study file (the p.u. values of an SI
# machine), or set by this script to keep the run short.
NOT_KEYS = re.compile(r"^machine\.per_unit\.")
SET_HERE = {"run.duration", "grid.speed", "grid.torque", "mc.samples", "study.name"}


def resolved_defaults(imrobust):
    with tempfile.TemporaryDirectory() as d:
        study = os.path.join(d, "empty.toml")
        open(study, "w").close()
        out = os.path.join(d, "out")
        subprocess.run([imrobust, "run", study, "--out", out, "--quiet", "--no-render", "--set", "run.duration=0.01",
                        "--set", "grid.speed=[0.1]", "--set", "grid.torque=[0.1]", "--set", "mc.samples=1"],
                       check=True)
        study_json = json.load(open(os.path.join(out, "manifest.json")))["study"]
    flat = {}

    def walk(prefix, v):
        if isinstance(v, dict):
            for k, x in v.items():
                walk(prefix + [k], x)
        else:
            flat[".".join(prefix)] = v

    walk([], study_json)
    return {k: v for k, v in flat.items() if not NOT_KEYS.match(k)}


def reference_rows(readme):
    """(line, key, default text) of every row of the key tables."""
    rows = []
    section = None
    in_keys = False
    for n, line in enumerate(open(readme, encoding="utf-8"), 1):
        if line.startswith("## "):
            in_keys = line.startswith("## Keys") or line.startswith("## Linearized stability")
            section = None
            continue
        if not in_keys:
            continue
        if line.startswith("### "):
            m = re.search(r"`\[\[?([a-z_.]+)\]?\]`", line)
            section = m.group(1) if m else None
            continue
        if section is None or not line.startswith("| `"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        keys = re.findall(r"`([A-Za-z0-9_.]+)`", cells[0])
        parent = ""
        full = []
        for k in keys:
            if "." in k:
                parent = k.rsplit(".", 1)[0] + "."
            elif parent:
                k = parent + k
            top = k.split(".")[0]
            full.append(k if top in ("inverter", "sensors") and section in ("inverter", "sensors") else section + "." + k)
        defaults = [cells[1]] if len(full) == 1 else [d.strip() for d in cells[1].split(", ")]
        for i, k in enumerate(full):
            rows.append((n, k, defaults[i] if len(defaults) == len(full) else None))
    return rows


def parse_default(text):
    """The value a default cell states, or None when it is said in words."""
    if text is None:
        return None
    t = text.strip("`")
    if t == "none":
        return "none"
    if re.fullmatch(r"\"[^\"]*\"", t):
        return t[1:-1]
    if t in ("true", "false"):
        return t == "true"
    try:
        return json.loads(t) if t.startswith("[") else float(t)
    except ValueError:
        return None


def same(a, b):
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def main():
    imrobust, readme = sys.argv[1], sys.argv[2]
    defaults = resolved_defaults(imrobust)
    rows = reference_rows(readme)
    documented = {k for _, k, _ in rows}
    problems = []
    for key in sorted(defaults):
        if key not in documented:
            problems.append(f"{readme}: key '{key}' (default {json.dumps(defaults[key])}) has no row in the reference")
    for line, key, text in rows:
        if key in SET_HERE or key not in defaults:
            continue
        value = parse_default(text)
        if value is not None and not same(value, defaults[key]):
            problems.append(f"{readme}:{line}: '{key}' says default {text}, the loader's is {json.dumps(defaults[key])}")
    for p in problems:
        print(p)
    compared = sum(1 for _, k, t in rows if k in defaults and k not in SET_HERE and parse_default(t) is not None)
    print(f"key_reference: {len(defaults)} keys, {len(rows)} rows, {compared} defaults compared, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
