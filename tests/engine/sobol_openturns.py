#!/usr/bin/python3
"""The Sobol indices of imrobust tolerance (engine/sensitivity.h) against
OpenTURNS, computed from imrobust run's own files and nothing of the engine's
estimators: the pick-freeze design's A and B are run's samples 0..N-1 and
N..2N-1 (samples.csv of a run with 2N samples, their outcomes in
instances.csv), and each A_B(i) is a run whose uncertain quantities are the
lists of that design's columns. OpenTURNS's Mauntz-Kucherenko first-order
(the Saltelli 2010 form) and Jansen total indices of the failure indicator
must lie within imrobust's bootstrap intervals, widened by half their width
(one 95 % interval in twenty may miss).

    sobol_openturns.py IMROBUST
Exit 77 (skipped) where OpenTURNS is not installed (./setup.sh --all installs it).
"""
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

try:
    import openturns as ot
except ImportError:
    print("openturns is not installed (./setup.sh --all): skipped")
    sys.exit(77)

N = 128
INPUTS = [("Rs", "Rs_ratio"), ("Rr", "Rr_ratio"), ("Lm", "Lm_ratio")]
STUDY = """[study]
name = "sobol_ot"
[grid]
speed = [0.0]
torque = [-0.55]
[mc]
samples = {samples}
seed = 21
[run]
duration = 2.0
[uncertainty]
{uncertainty}
[tolerance]
sobol_samples = {n}
bootstrap = 300
curve_steps = 0
[[observers]]
label = "afo_robust"
kind = "afo"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
"""
UNIFORM = 'Rs = { uniform = 0.1 }\nRr = { uniform = 0.1 }\nLm = { uniform = 0.05 }'


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run(exe, d, name, samples, uncertainty, command="run"):
    study = d / (name + ".toml")
    study.write_text(STUDY.format(samples=samples, uncertainty=uncertainty, n=N))
    out = d / name
    args = [exe, command, str(study), "--out", str(out), "--quiet", "--no-render"]
    if command == "run":
        args += ["--set", "output.instances=true"]
    subprocess.run(args, check=True)
    return out


def failures(out):
    f = {}
    for r in rows(out / "instances.csv"):
        if r["observer"] == "afo_robust":
            f[int(r["sample"])] = 1.0 if r["outcome"] in ("diverged", "oscillating", "limit") else 0.0
    return [f[s] for s in sorted(f)]


def main(exe):
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        ab = run(exe, d, "ab", 2 * N, UNIFORM)
        draws = rows(ab / "samples.csv")
        a = [[float(r[c]) for _, c in INPUTS] for r in draws[:N]]
        b = [[float(r[c]) for _, c in INPUTS] for r in draws[N:]]
        f = failures(ab)
        design = a + b
        for i in range(len(INPUTS)):
            e = [list(x) for x in a]
            for k in range(N):
                e[k][i] = b[k][i]
            lists = "\n".join(f"{q} = {{ list = [{', '.join(repr(x[j]) for x in e)}] }}" for j, (q, _) in enumerate(INPUTS))
            f += failures(run(exe, d, f"e{i}", N, lists))
            design += e
        ours = [r for r in rows(run(exe, d, "tol", 4, UNIFORM, "tolerance") / "sensitivity.csv") if r["output"] == "failure"]
        x, y = ot.Sample(design), ot.Sample([[v] for v in f])
        first = ot.MauntzKucherenkoSensitivityAlgorithm(x, y, N).getFirstOrderIndices()
        total = ot.JansenSensitivityAlgorithm(x, y, N).getTotalOrderIndices()
        print(f"p_unstable of A and B: {sum(f[:2 * N]) / (2 * N):.3f}")
        bad = 0
        for i, (q, _) in enumerate(INPUTS):
            r = next(r for r in ours if r["error"] == q)
            for what, theirs in (("first", first[i]), ("total", total[i])):
                lo, hi, mine = float(r[what + "_lo"]), float(r[what + "_hi"]), float(r[what])
                w = (hi - lo) / 2
                ok = lo - w <= theirs <= hi + w
                bad += not ok
                print(f"{q} {what}: imrobust {mine:.4f} [{lo:.4f}, {hi:.4f}], OpenTURNS {theirs:.4f} {'ok' if ok else 'OUTSIDE'}")
        # Rs carries the failures here (the robust AFO at zero speed regenerating).
        rs = next(r for r in ours if r["error"] == "Rs")
        if not (rs["significant"] == "1" and float(total[0]) > 0.5):
            print("Rs does not carry the failures")
            bad += 1
        return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1]))
