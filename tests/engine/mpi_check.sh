#!/usr/bin/env bash
# CI check of the MPI build: a small study on 2 ranks must give the files of
# one process (same executable), and a resumed 2-rank run after losing cells
# too. Usage: tests/engine/mpi_check.sh BUILD-MPI/engine/imrobust
set -euo pipefail
exe=$(realpath "$1")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# Open MPI refuses root unless told; CI runs as root on 2 cores.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
# The built-in default study (three observers), made small.
small=(--set 'grid.speed=[-0.3, -0.05, 0.05, 0.3, 0.5]' --set 'grid.torque=[-0.75, 0.0, 0.75]'
       --set mc.samples=5 --set mc.seed=11 --set run.duration=0.4)
same() {  # the CSVs byte for byte, the manifest without its "run" section
  for f in map.csv samples.csv instances.csv; do cmp "$1/$f" "$2/$f"; done
  /usr/bin/python3 - "$1/manifest.json" "$2/manifest.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for j in (a, b):
    j.pop("run")
assert a == b, "manifests differ"
PY
}
run() { timeout 300 "$@" --quiet --no-render; }
run "$exe" run "${small[@]}" --out "$tmp/one"
run mpirun -np 2 "$exe" run "${small[@]}" --out "$tmp/two"
same "$tmp/one" "$tmp/two"
ranks=$(/usr/bin/python3 -c "import json; print(json.load(open('$tmp/two/manifest.json'))['run']['mpi_ranks'])")
[ "$ranks" = 2 ]
# Lose all but the first 4 cells (and the files), then resume on 2 ranks.
head -n 5 "$tmp/two/cells.jsonl" > "$tmp/cut" && mv "$tmp/cut" "$tmp/two/cells.jsonl"
rm "$tmp/two/map.csv" "$tmp/two/manifest.json"
run mpirun -np 2 "$exe" run "${small[@]}" --out "$tmp/two" --resume
same "$tmp/one" "$tmp/two"
computed=$(/usr/bin/python3 -c "import json; print(json.load(open('$tmp/two/manifest.json'))['run']['cells_computed'])")
[ "$computed" = 11 ]
echo "mpi_check: 2 ranks = 1 process, byte for byte (15 cells; resumed run computed $computed)"

# Adaptive: sequential sampling and a refined grid (level by level, rank 0
# dealing each level's cells) on 2 ranks give the files of one process.
adaptive=(--set 'grid.speed={ from = -0.3, to = 0.3, steps = 9 }' --set 'grid.torque={ from = -0.8, to = 0.8, steps = 5 }'
          --set mc.samples=12 --set mc.seed=11 --set run.duration=0.4 --set adaptive.sequential=true
          --set adaptive.coarse=2)
run "$exe" run "${adaptive[@]}" --out "$tmp/adaptive1"
run mpirun -np 2 "$exe" run "${adaptive[@]}" --out "$tmp/adaptive2"
same "$tmp/adaptive1" "$tmp/adaptive2"
filled=$(/usr/bin/python3 -c "import json; print(json.load(open('$tmp/adaptive2/manifest.json'))['counts']['cells_filled'])")
[ "$filled" -gt 0 ]
echo "mpi_check: adaptive (sequential, coarse = 2) on 2 ranks = 1 process ($filled of 45 cells filled)"

# Interrupts, as each way of sending one reaches the ranks. A study long
# enough to be stopped midway: 60 cells of 25 samples, about 8 s on two
# AVX-512 cores, 40 s on AVX2 ones. Ctrl-C on mpirun takes 2 s to reach the
# ranks (below); with 5 samples (1.6 s there) the study finished first.
long=(--set 'grid.speed=[-0.5, -0.4, -0.3, -0.2, -0.1, -0.05, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5]'
      --set 'grid.torque=[-0.75, -0.4, 0.0, 0.4, 0.75]' --set mc.samples=25 --set mc.seed=11 --set run.duration=8)
run "$exe" run "${long[@]}" --out "$tmp/long1"
# interrupt NAME HOW: starts mpirun in a session of its own (its process
# group is what a terminal's Ctrl-C reaches; the ranks are in groups of
# their own), waits for the first 3 records, signals (HOW: group = SIGINT
# to mpirun's process group, as Ctrl-C; ranks = SIGINT to the ranks only,
# as a batch scheduler signals a job's tasks) and sets $status, $stop_ms
# and $kept.
interrupt() {
  local dir="$tmp/$1" pid
  # No timeout(1) in between: it would pass the group's SIGINT on to mpirun
  # a second time (.ci/run bounds the whole script).
  setsid mpirun -np 2 "$exe" run "${long[@]}" --out "$dir" --quiet --no-render 2> "$tmp/$1.err" &
  pid=$!
  for _ in $(seq 3000); do
    [ "$(cat "$dir/cells.jsonl" 2>/dev/null | wc -l)" -ge 4 ] && break
    sleep 0.01
  done
  local t0; t0=$(date +%s%N)
  if [ "$2" = group ]; then kill -INT -- "-$pid"; else pkill -INT -P "$pid"; fi
  status=0; wait "$pid" || status=$?
  stop_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
  kept=$(( $(wc -l < "$dir/cells.jsonl") - 1 ))
  grep -q "^imrobust: interrupted: $kept of 60 cells are kept in $dir/cells.jsonl" "$tmp/$1.err"
  grep -q "^  mpirun -np 2 .* --resume$" "$tmp/$1.err"
  [ "$kept" -ge 3 ]
  [ "$kept" -lt 60 ]
  # The printed command finishes the study: the files of one process.
  eval "timeout 300 $(grep '^  mpirun -np 2 ' "$tmp/$1.err")"
  same "$tmp/long1" "$dir"
}
# Signalled ranks stop, keep their cells and exit 130, and so does mpirun.
interrupt ranks ranks
[ "$status" = 130 ]
echo "mpi_check: SIGINT to the ranks: mpirun exits 130 after ${stop_ms} ms, $kept cells kept; resumed = 1 process"
# Ctrl-C reaches only mpirun, which sets its own exit status 1 (Open MPI's
# abort path, before any rank hears of it), then SIGTERMs the ranks 1 s
# later and SIGKILLs them 1 s after that: the ranks stop on the SIGTERM.
interrupt ctrl_c group
[ "$status" = 1 ] || [ "$status" = 130 ]
echo "mpi_check: Ctrl-C on mpirun: exit $status after ${stop_ms} ms, $kept cells kept; resumed = 1 process"
