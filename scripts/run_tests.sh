#!/usr/bin/env bash
# README command (b): set up .venv and run the whole test suite: every tier (test/unit,
# test/integration, test/system; CONTRIBUTING.md "Tests", docs/testing.md). CI runs it unchanged.
#   --unit          the unit tier without its `slow` tests (the quick check, < 30 s idle)
#   --integration   the integration tier (ROS 2 processes over DDS)
#   --system        the system tier (the product end to end)
# Other arguments go to pytest, after the tier's selection (e.g. `test/unit`, `-m "not slow"`).
# Tests run in pytest-xdist workers, one test module per worker at a time (`--dist loadfile`:
# a module's shared rig stays in one process): as many workers as cores for the unit tier (pure
# CPU), one more for a selection with DDS tests, whose node processes spend part of each test
# waiting (docs/testing.md, "Measured"). SPACEMANIP_TEST_WORKERS=N sets N; 0 runs serially.
set -euo pipefail
cd "$(dirname "$0")/.."
selection=()
cores=$(nproc)
workers=$((cores + 1))
case "${1:-}" in
  --unit) selection=(test/unit -m "not slow"); workers=$cores; shift ;;
  --integration) selection=(test/integration); shift ;;
  --system) selection=(test/system); shift ;;
esac
workers=${SPACEMANIP_TEST_WORKERS:-$workers}
parallel=()
if [ "$workers" != 0 ]; then
  parallel=(-n "$workers" --dist loadfile)
fi
bash scripts/setup_venv.sh
source scripts/ros_env.sh
exec .venv/bin/python -m pytest ${parallel[@]+"${parallel[@]}"} ${selection[@]+"${selection[@]}"} "$@"
