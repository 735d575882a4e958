#!/usr/bin/env bash
# The benchmark's peers must compute what the kernel computes, or their
# speed ratios mean nothing: peer_check runs the hand-written scalar C++
# peer against the kernel on 64 instances, at the kernel's default plant and
# at rk4x4, and dumps them; the numpy peer reruns the dumps (and the five
# dumps of the literature's gain designs and Kubota's PI law, which only the
# numpy peer implements). Usage: peers_match_kernel.sh PEER_CHECK NUMPY_PEER_PY
set -euo pipefail
peer_check=$1 numpy_peer=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$peer_check" --dump "$dir/dump_"
for dump in "$dir"/dump_*.txt; do
  /usr/bin/python3 -W ignore::RuntimeWarning "$numpy_peer" --check "$dump"
done
# 2 plants x 3 variants x 2 observer current inputs, and the 5 designs.
[ "$(ls "$dir"/dump_*.txt | wc -l)" -eq 17 ]
