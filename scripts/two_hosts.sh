#!/usr/bin/env bash
# Run a scenario on two emulated hosts (network namespaces joined by a veth pair; needs root):
#   sudo scripts/two_hosts.sh trapezoid --mode lockstep --partition 1:1 --duration 3
#   sudo scripts/two_hosts.sh trapezoid --relay 20:5:0.02      # 20 +- 5 ms delay, 2 % loss
# Simulator + recorder on host a, trajectory + controller on host b; see
# spacemanip_ros/tools/two_hosts.py for what is set inside the namespaces.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$here/scripts/ros_env.sh"
exec "${PYTHON:-$here/.venv/bin/python}" -m spacemanip_ros.tools.two_hosts "$@"
