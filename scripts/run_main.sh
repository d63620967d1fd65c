#!/usr/bin/env bash
# README command (a): set up .venv and run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
source scripts/ros_env.sh
exec .venv/bin/python -m spacemanip_ros.tools.main "$@"
