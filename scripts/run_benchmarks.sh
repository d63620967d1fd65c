#!/usr/bin/env bash
# Every benchmark (prints figures): dynamics terms, controller step, closed loops, DDS lockstep.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
source scripts/ros_env.sh
exec .venv/bin/python benchmarks/run_all.py "$@"
