"""
Every benchmark of the project in one command (figures, never assertions).

Run: ``.venv/bin/python benchmarks/run_all.py`` (DDS figures need the ROS env:
``source scripts/ros_env.sh`` first, as ``scripts/run_benchmarks.sh`` does).
"""

from __future__ import annotations

import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPTS = ("bench_dynamics.py", "bench_controller.py", "bench_lockstep.py", "bench_replay.py")


def main() -> int:
    """Run each benchmark script in turn; return the number that failed."""
    failed = 0
    for name in SCRIPTS:
        path = os.path.join(HERE, name)
        if not os.path.exists(path):
            print(f"\n=== {name}: not present ===")
            continue
        print(f"\n=== {name} ===", flush=True)
        failed += subprocess.call([sys.executable, path]) != 0
    return failed


if __name__ == "__main__":
    raise SystemExit(main())
