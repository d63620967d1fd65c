"""
Lockstep loop rate over DDS, state-to-command latency, and the loop rate with TF on and off.

The loop is the simulator, trajectory and controller: three processes. The latency is from state
publication to command receipt (median, p99), as measured by the simulator. Then the loop rate
with TF on and off (``/tf`` from the simulator and the trajectory node), alternating runs so
that a change of machine load hits both alike.

``python benchmarks/bench_lockstep.py [scenario] [--duration S] [--tf-runs N]`` prints the
figures and the machine; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # before rclpy is imported
os.environ.setdefault("ROS_DOMAIN_ID", "149")

import numpy as np
import rclpy

import spacemanip_ros as sm
from spacemanip_ros.nodes.frames import TfTree, tf_message_type
from spacemanip_ros.nodes.qos import QOS_TF
from spacemanip_ros.tools.run_scenario import run

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _timing(log: str) -> str:
    found = re.search(r"timing: (.*)", log)
    return found.group(1) if found else "no timing line"


def loop_rate(scenario: str, tf: bool, duration: float | None) -> float:
    """Run the three nodes in lockstep (no recorder); return the simulator's loop rate [Hz]."""
    def start(name: str, *params: str) -> subprocess.Popen:
        args = [sys.executable, "-m", f"spacemanip_ros.nodes.{name}", "--ros-args",
                "-p", f"scenario:={scenario}", "-p", f"publish_tf:={str(tf).lower()}"]
        for p in params:
            args += ["-p", p]
        return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE if name == "simulator" else
                                subprocess.DEVNULL, text=True, start_new_session=True)

    others = [start("controller"), start("trajectory")]
    extra = [f"duration:={duration}"] if duration else []
    sim = start("simulator", "wait_for_subscribers:=2", "command_timeout:=120.0", *extra)
    try:
        _, err = sim.communicate(timeout=600)
    finally:
        for p in others:
            p.send_signal(2)
            p.wait(30)
    rate = re.search(r"loop_rate_hz ([0-9.]+)", err)
    return float(rate.group(1)) if rate else float("nan")


def tf_cost_us(scenario: str, n: int = 2000) -> float:
    """Return the simulator's TF work per state [us]: build the transforms and publish them.

    Measured in this process (one rclpy node, no subscriber): the CPU share TF adds to a step.
    """
    scen = sm.load_scenario(scenario)
    robot = scen.plant_robot()
    tree = TfTree(robot, "", "world")
    tf_type = tf_message_type()
    rclpy.init()
    try:
        node = rclpy.create_node("bench_tf")
        pub = node.create_publisher(tf_type, "/tf", QOS_TF)
        phi = scen.phi0
        g_s0 = sm.base_pose(robot, phi[:6])
        t0 = time.perf_counter()
        for k in range(n):
            pub.publish(tf_type(transforms=tree.dynamic(g_s0, phi[6:] + 1e-6 * k, k)))
        per = (time.perf_counter() - t0) / n * 1e6
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert np.isfinite(per)
    return per


def main() -> None:
    """Run the scenario in lockstep without the recorder and print the simulator's timing."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="trapezoid")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--tf-runs", type=int, default=3, help="runs each with TF on and off")
    args = ap.parse_args()
    argv = [args.scenario, "--no-record", "--mode", "lockstep",
            "--output", tempfile.mkdtemp(prefix="bench_lockstep_")]
    if args.duration:
        argv += ["--duration", str(args.duration)]
    out = run(argv)
    with open(os.path.join(out, "simulator.log"), encoding="utf-8") as f:
        log = f.read()
    rmw = os.environ.get("RMW_IMPLEMENTATION", "default rmw")
    print(f"machine: {platform.node()} {platform.machine()} {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, {rmw}")
    print(f"scenario {args.scenario}: " + _timing(log))
    rates: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(args.tf_runs):
        for tf in (True, False):
            rates[tf].append(loop_rate(args.scenario, tf, args.duration))
    on, off = statistics.median(rates[True]), statistics.median(rates[False])
    for tf, median in ((True, on), (False, off)):
        runs = ", ".join(f"{r:.0f}" for r in rates[tf])
        print(f"loop rate with TF {'on' if tf else 'off'}: {median:.1f} Hz (runs {runs})")
    print(f"TF costs {100.0 * (1.0 - on / off):.1f} % of the loop rate (target <= 10 %; the "
          "runs' spread on a shared machine is larger than that)")
    per = tf_cost_us(args.scenario)
    print(f"TF work per state (build + publish): {per:.0f} us = {per * off / 1e4:.1f} % of a "
          f"step at {off:.0f} Hz")


if __name__ == "__main__":
    main()
