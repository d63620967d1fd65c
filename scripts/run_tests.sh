#!/usr/bin/env bash
# README command (b): set up .venv and run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
source scripts/ros_env.sh
exec .venv/bin/python -m pytest "$@"
