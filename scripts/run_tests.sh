#!/usr/bin/env bash
# README command (b): set up .venv and run the whole test suite: every tier (test/unit,
# test/integration, test/system; CONTRIBUTING.md "Tests", docs/testing.md). CI runs it unchanged.
#   --unit          the unit tier without its `slow` tests (the quick check, < 30 s idle)
#   --integration   the integration tier (ROS 2 processes over DDS)
#   --system        the system tier (the product end to end)
# Other arguments go to pytest, after the tier's selection (e.g. `test/unit`, `-m "not slow"`).
set -euo pipefail
cd "$(dirname "$0")/.."
selection=()
case "${1:-}" in
  --unit) selection=(test/unit -m "not slow"); shift ;;
  --integration) selection=(test/integration); shift ;;
  --system) selection=(test/system); shift ;;
esac
bash scripts/setup_venv.sh
source scripts/ros_env.sh
exec .venv/bin/python -m pytest ${selection[@]+"${selection[@]}"} "$@"
