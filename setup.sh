#!/usr/bin/env bash
# Installs the Debian 12 packages imrobust needs, skipping those already present.
#   ./setup.sh        what the imrobust command needs: compiler, CMake, the
#                     libraries it links, the renderer's GL, fonts and PNG
#   ./setup.sh --all  also the tests, benchmarks and CI: GoogleTest, Google
#                     Benchmark, Open MPI, numpy (the peers), OpenTURNS (the
#                     Sobol indices' cross-check), LLVM (llvm-mca), clang and
#                     libFuzzer (tests/fuzz), pybind11 and Python's headers
#                     (the Python module, engine/python) and pandas (its example)
# Idempotent; needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git ccache
  libeigen3-dev libtbb-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  libosmesa6-dev libegl-dev libgl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  libfreetype-dev libpng-dev zlib1g-dev fonts-dejavu-core libnlopt-cxx-dev
)
case "${1:-}" in
  "") ;;
  --all)
    packages+=(
      libgtest-dev libgmock-dev libbenchmark-dev
      libopenmpi-dev openmpi-bin
      python3 python3-dev python3-numpy python3-pandas python3-openturns pybind11-dev
      llvm
      clang-14 libclang-rt-14-dev
    )
    ;;
  *)
    echo "usage: ./setup.sh [--all]" >&2
    exit 2
    ;;
esac

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'ok installed' || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
