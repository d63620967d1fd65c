#!/usr/bin/env bash
# Keep DDS on this machine; give each invocation its own domain unless the caller chose one:
# one of 1-100, never 0 (another ROS 2 stack's default) nor the tests' 101-199
# (test/support/support_domains.py), so a main job or a node started from a shell beside a
# running test suite never shares a domain with a test's nodes.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
export PYTHONPATH="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)${PYTHONPATH:+:$PYTHONPATH}"
# Interface packages built by scripts/build_interfaces.sh (tf2_msgs), when present.
for _sp in "$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"/.venv/ros_interfaces/lib/python3*/site-packages; do
  if [ -d "$_sp" ]; then
    export PYTHONPATH="$PYTHONPATH:$_sp"
    export LD_LIBRARY_PATH="${_sp%/python3*}${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  fi
done
unset _sp
