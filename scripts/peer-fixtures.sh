#!/usr/bin/env bash
# Regenerates the peers' exact starting weights and inputs (.npy) into
# target/peer-fixtures with the peers' own script, ../shared/peers/export_npy.py.
# The shared fixtures lack nerf-coarse/xyz.npy, which the W1 fixture test needs.
# Needs python3; installs numpy (the version the peers pinned) into a private
# virtualenv under ${SVRF_PY_HOME:-$HOME/.cache/svrf-py} if it is missing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
peers="$root/../shared/peers"
out="$root/target/peer-fixtures"
if [ -f "$out/nerf-coarse/xyz.npy" ] && [ -f "$out/disc/x.npy" ]; then
  exit 0
fi
[ -f "$peers/export_npy.py" ] || { echo "peer-fixtures: $peers/export_npy.py not found" >&2; exit 1; }
py_home=${SVRF_PY_HOME:-$HOME/.cache/svrf-py}
if ! "$py_home/bin/python" -c 'import numpy' 2>/dev/null; then
  echo "peer-fixtures: installing numpy into $py_home" >&2
  python3 -m venv "$py_home"
  "$py_home/bin/pip" install -q "numpy==2.4.6"
fi
mkdir -p "$out"
# export_npy.py writes losses.txt from the peers' results file, read in place.
(cd "$peers" && "$py_home/bin/python" export_npy.py "$out") >&2
