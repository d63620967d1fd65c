"""
Lockstep loop rate over DDS (simulator, trajectory and controller: three processes) and the
latency from state publication to command receipt (median, p99), as measured by the simulator.

``python benchmarks/bench_lockstep.py [scenario] [--duration S]`` prints the figures and the
machine; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import tempfile

from spacemanip_ros.tools.run_scenario import run


def main() -> None:
    """Run the scenario in lockstep without the recorder and print the simulator's timing."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="trapezoid")
    ap.add_argument("--duration", type=float, default=None)
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", "149")
    argv = [args.scenario, "--no-record", "--mode", "lockstep",
            "--output", tempfile.mkdtemp(prefix="bench_lockstep_")]
    if args.duration:
        argv += ["--duration", str(args.duration)]
    out = run(argv)
    with open(os.path.join(out, "simulator.log"), encoding="utf-8") as f:
        log = f.read()
    timing = re.search(r"timing: (.*)", log)
    rmw = os.environ.get("RMW_IMPLEMENTATION", "default rmw")
    print(f"machine: {platform.node()} {platform.machine()} {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, {rmw}")
    print(f"scenario {args.scenario}: " + (timing.group(1) if timing else "no timing line"))


if __name__ == "__main__":
    main()
