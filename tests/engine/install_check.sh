#!/usr/bin/env bash
# `cmake --install` of the build tree into a temporary prefix, then the
# installed imrobust from a directory outside the source tree: --version,
# and a small run of the installed default study drawing its map (the
# compiled-in default study and the system font, no source tree).
# With the Python module built, also `import imrobust` from the installed
# lib/python3/dist-packages, whose run gives the executable's map.csv.
# usage: install_check.sh BUILD_DIR [images] [python]   (images: the build has
# the renderer, map.png must be drawn; python: the module is built)
set -euo pipefail
build=$1
images=${2:-}
python=${3:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
exe="$tmp/prefix/bin/imrobust"
[ -x "$exe" ] || { echo "install_check: no executable at $exe"; exit 1; }
studies="$tmp/prefix/share/imrobust/studies"
[ -f "$studies/default.toml" ] || { echo "install_check: no $studies/default.toml"; exit 1; }
[ -f "$studies/README.md" ] || { echo "install_check: no $studies/README.md"; exit 1; }
"$exe" --version | grep -q '^imrobust [0-9]' || { echo "install_check: --version does not name the version"; exit 1; }
mkdir "$tmp/work" && cd "$tmp/work"
small=(--set 'grid.speed=[0.0,0.1]' --set 'grid.torque=[-0.5,0.5]' --set mc.samples=2 --set run.duration=0.5 --quiet)
"$exe" run "${small[@]}"
for f in out/default/map.csv out/default/manifest.json; do
  [ -s "$f" ] || { echo "install_check: the built-in study wrote no $f"; exit 1; }
done
"$exe" run "$studies/default.toml" --out from_file "${small[@]}"
cmp out/default/map.csv from_file/map.csv || { echo "install_check: the installed default.toml and the built-in study differ"; exit 1; }
if [ "$python" = python ]; then
  site="$tmp/prefix/lib/python3/dist-packages"
  ls "$site"/imrobust*.so >/dev/null 2>&1 || { echo "install_check: no Python module in $site"; exit 1; }
  PYTHONPATH="$site" /usr/bin/python3 -c "
import imrobust
imrobust.run(None, ['grid.speed=[0.0,0.1]', 'grid.torque=[-0.5,0.5]', 'mc.samples=2', 'run.duration=0.5'], out='from_python')
" || { echo "install_check: the installed Python module did not run"; exit 1; }
  cmp out/default/map.csv from_python/map.csv || { echo "install_check: the installed module's map.csv differs from the executable's"; exit 1; }
  echo "install_check: the installed Python module ran the built-in study alike"
fi
if [ "$images" = images ]; then
  [ -s out/default/map.png ] || { echo "install_check: the installed imrobust drew no map.png"; exit 1; }
  echo "install_check: installed, ran and drew $(ls out/default/*.png | wc -l) images"
else
  echo "install_check: installed and ran (no renderer in this build)"
fi
