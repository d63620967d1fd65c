#!/usr/bin/env bash
# Create the project venv (.venv) and install requirements.txt into it, once per change of the file.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.requirements.sha256
want=$(sha256sum requirements.txt | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -r requirements.txt
  echo "$want" > "$stamp"
fi
# Compile the numba kernels into numba's cache now (about 20-60 s once; ~1 s when cached), so the
# first node or tool started after the set-up does not compile them (README: cold start).
.venv/bin/python -m spacemanip_ros.tools.precompile \
  || echo "warning: precompile failed: the numba kernels will be compiled on first use" >&2
scripts/build_interfaces.sh  # tf2_msgs (for /tf) from the wheels, unless importable
