#!/usr/bin/env bash
# The unstable fraction of deadtime_offset.toml's observers with one error
# source at a time (the others off), the table of studies/README.md:
#   studies/deadtime_sources.sh [IMROBUST] [OUTDIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
imr=${1:-$here/../build/engine/imrobust}
out=${2:-out/deadtime_sources}
# Every source off: an ideal inverter and ideal sensors, no drawn errors.
off=(--set inverter.dead_voltage=0 --set inverter.threshold=0 --set sensors.noise=0 --set sensors.quantum=0
     --set 'uncertainty.inverter.compensation={uniform=0.0}' --set 'uncertainty.inverter.dc_gain_error={uniform=0.0}'
     --set 'uncertainty.sensors.offset_a={uniform=0.0}' --set 'uncertainty.sensors.offset_b={uniform=0.0}'
     --set 'uncertainty.sensors.gain_a={uniform=0.0}' --set 'uncertainty.sensors.gain_b={uniform=0.0}')
row() {  # name, then the --set pairs that switch its source on (after the others are off)
  local name=$1
  shift
  "$imr" run "$here/deadtime_offset.toml" --out "$out/$name" --force --quiet --no-render "${off[@]}" "$@"
  /usr/bin/python3 "$here/band.py" "$out/$name/map.csv" | awk -F, -v n="$name" 'NR > 1 { printf "%s%s %s", (NR == 2 ? n ":" : ""), "", $1 "=" $2 } END { print "" }'
}
row none
row noise --set sensors.noise=0.002
for n in 0.0015 0.001 0.0005; do row noise_$n --set sensors.noise=$n; done
row quantization --set sensors.quantum=0.001
row offsets --set 'uncertainty.sensors.offset_a={uniform=0.005}' --set 'uncertainty.sensors.offset_b={uniform=0.005}'
for o in 0.01 0.02; do
  row offsets_$o --set "uncertainty.sensors.offset_a={uniform=$o}" --set "uncertainty.sensors.offset_b={uniform=$o}"
done
row sensor_gains --set 'uncertainty.sensors.gain_a={uniform=0.01}' --set 'uncertainty.sensors.gain_b={uniform=0.01}'
row dc_link --set 'uncertainty.inverter.dc_gain_error={uniform=0.01}'
row dead_time_compensated --set inverter.dead_voltage=0.0092 --set 'uncertainty.inverter.compensation={uniform=0.1}'
row dead_time_uncompensated --set inverter.dead_voltage=0.0092 --set inverter.compensation=0
row threshold --set inverter.threshold=0.0025
for t in 0.0005 0.001 0.005; do row threshold_$t --set inverter.threshold=$t; done
row all_but_noise --set inverter.dead_voltage=0.0092 --set 'uncertainty.inverter.compensation={uniform=0.1}' \
    --set inverter.threshold=0.0025 --set sensors.quantum=0.001 \
    --set 'uncertainty.inverter.dc_gain_error={uniform=0.01}' \
    --set 'uncertainty.sensors.offset_a={uniform=0.005}' --set 'uncertainty.sensors.offset_b={uniform=0.005}' \
    --set 'uncertainty.sensors.gain_a={uniform=0.01}' --set 'uncertainty.sensors.gain_b={uniform=0.01}'
"$imr" run "$here/deadtime_offset.toml" --out "$out/all" --force --quiet --no-render
/usr/bin/python3 "$here/band.py" "$out/all/map.csv" | awk -F, 'NR > 1 { printf "%s %s", (NR == 2 ? "all:" : ""), $1 "=" $2 } END { print "" }'
