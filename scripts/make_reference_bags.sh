#!/usr/bin/env bash
# Regenerate the reference bags bags/trapezoid (10.2.1), bags/singularity (10.2.2) and
# bags/singularity_return (out of reach and back), all with the default safe law: each
# scenario run in lockstep through the three nodes over DDS (this machine only) and recorded.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_venv.sh
source scripts/ros_env.sh
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in trapezoid singularity singularity_return; do
  .venv/bin/python -m spacemanip_ros.tools.run_scenario "$s" --output "$tmp/$s"
  rm -rf "bags/$s"
  cp -r "$tmp/$s/bag" "bags/$s"
  cp "$tmp/$s/params.yaml" "bags/$s/params.yaml"
done
du -sh bags/*/
