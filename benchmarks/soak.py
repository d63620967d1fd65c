"""
Soak (not CI): a recorded realtime run at 100 Hz for a long time, watched from outside.

``python benchmarks/soak.py [--minutes 10] [--out DIR]`` (run it inside an isolated DDS domain;
it sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).

The four processes of ``run_scenario`` (simulator, controller, trajectory, recorder) hold the
10.2.1 set-up's initial output pose at rest in realtime mode. Every 10 s the RSS of each process
and the bag's size are sampled (from /proc). At the end it prints, per process, the RSS after a
30 s warm-up and its growth since; the simulator's loop rate, command latency p50/p99 and deadline
misses (its own ``timing`` / ``finished`` lines); the bag size; the command latency p50/p99
recomputed from the bag (command receive time minus the receive time of the state it answers)
per minute; and writes ``soak.png`` (RSS and latency over time).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import threading
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # before rclpy is imported

from spacemanip_ros.bag.reader import read_bag  # noqa: E402
from spacemanip_ros.core.robot import config_path  # noqa: E402
from spacemanip_ros.nodes.convert import parse_command  # noqa: E402
from spacemanip_ros.tools import run_scenario as launcher  # noqa: E402

NAMES = ("simulator", "controller", "trajectory", "recorder")
PERIOD = 10.0
#: Seconds after the start before RSS growth is counted (processes still loading before).
WARM_UP = 30.0


def hold_scenario(folder: str, duration: float) -> str:
    """Write the 10.2.1 set-up at rest, holding its initial output pose for ``duration`` s."""
    with open(config_path("scenarios", "trapezoid.yaml"), encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    doc.update(name="soak", duration=duration, trajectory={"type": "hold"})
    doc["initial_state"]["base_rotation_rate"] = [0.0, 0.0, 0.0]
    path = os.path.join(folder, "soak.yaml")
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(doc, f)
    return path


def find_pids(out: str) -> dict[str, int]:
    """Find the run's processes: their command lines name the run directory."""
    pids = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().decode(errors="replace").split("\0")
        except OSError:
            continue
        if not any(out in c for c in cmd):
            continue
        for name in NAMES:
            if any(c.endswith(f".{name}") for c in cmd) or (
                    name == "recorder" and "spacemanip_ros.bag.recorder" in cmd):
                pids[name] = int(pid)
    return pids


def rss_mb(pid: int) -> float:
    """Resident set size of a process in MB (nan once it is gone)."""
    try:
        with open(f"/proc/{pid}/status", encoding="utf-8") as f:
            kb = next(int(ln.split()[1]) for ln in f if ln.startswith("VmRSS:"))
        return kb / 1024.0
    except (OSError, StopIteration):
        return float("nan")


def bag_bytes(out: str) -> int:
    root = os.path.join(out, "bag")
    return sum(os.path.getsize(os.path.join(root, f)) for f in os.listdir(root)) \
        if os.path.isdir(root) else 0


def sampler(samples: list, done: threading.Event):
    """Return a ``during`` hook: sample RSS and bag size every PERIOD s until ``done``."""

    def during(out: str) -> None:
        pids: dict[str, int] = {}
        start = time.monotonic()
        while not done.is_set():
            if len(pids) < len(NAMES):
                pids.update(find_pids(out))
            samples.append((time.monotonic() - start, {n: rss_mb(p) for n, p in pids.items()},
                            bag_bytes(out)))
            done.wait(PERIOD)

    return during


def latencies_from_bag(bag: str) -> tuple[np.ndarray, np.ndarray]:
    """(time of each command s, latency s): command receive - receive of its state."""
    data = read_bag(bag, ["/joint_states", "/effort_controller/commands"])
    js, cmd = data["/joint_states"], data["/effort_controller/commands"]
    state_rx = {int(round(s * 1e9)): t for s, t in zip(js.stamp, js.t, strict=True)}
    t0 = js.t[0] if len(js) else 0
    when, lat = [], []
    for msg, t in zip(cmd.messages, cmd.t, strict=True):
        stamp = parse_command(msg, len(msg.data), "cmd")[1]
        if stamp in state_rx:
            when.append((t - t0) * 1e-9)
            lat.append((t - state_rx[stamp]) * 1e-9)
    return np.asarray(when), np.asarray(lat)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--out", default=os.path.join("runs", time.strftime("soak-%Y%m%d-%H%M%S")))
    args = ap.parse_args(argv)
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    duration = args.minutes * 60.0
    scen = hold_scenario(out, duration)
    samples: list = []
    done = threading.Event()
    try:
        launcher.run([scen, "--mode", "realtime", "--output", out, "--timeout", "120"],
                     during=sampler(samples, done))
    finally:
        done.set()
    with open(os.path.join(out, "simulator.log"), encoding="utf-8") as f:
        log = f.read()
    timing = re.search(r"timing: (.*)", log)
    finished = re.search(r"finished: (\d+) steps.*missed deadlines (\d+)", log)
    print(f"\nsoak: {args.minutes:g} min realtime at 100 Hz, recorded -> {out}")
    print(f"simulator: {finished.group(1)} steps, missed deadlines {finished.group(2)}; "
          f"{timing.group(1) if timing else 'no timing line'}")
    print(f"bag: {bag_bytes(out) / 1e6:.1f} MB")
    warm = next((k for k, s in enumerate(samples) if s[0] >= WARM_UP), min(1, len(samples) - 1))
    print(f"RSS [MB] after the {samples[warm][0]:.0f} s warm-up (start-up, imports, JIT) -> "
          f"last sample at {samples[-1][0]:.0f} s (growth):")
    for name in NAMES:
        series = [s[1].get(name, np.nan) for s in samples[warm:]]
        series = [v for v in series if np.isfinite(v)]
        if series:
            print(f"  {name:10s} {series[0]:7.1f} -> {series[-1]:7.1f}  "
                  f"({series[-1] - series[0]:+.1f})")
    when, lat = latencies_from_bag(os.path.join(out, "bag"))
    if lat.size:
        print(f"command latency from the bag: p50 {np.median(lat) * 1e3:.2f} ms, "
              f"p99 {np.percentile(lat, 99) * 1e3:.2f} ms, max {lat.max() * 1e3:.1f} ms "
              f"over {lat.size} commands")
    import matplotlib  # noqa: PLC0415 - optional extra "plots", needed only for the final figure
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - after the Agg backend is chosen

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for name in NAMES:
        ax1.plot([s[0] for s in samples], [s[1].get(name, np.nan) for s in samples], label=name)
    ax1.set_ylabel("RSS [MB]")
    ax1.legend()
    if lat.size:
        ax2.plot(when, lat * 1e3, ",", alpha=0.5)
    ax2.set_ylabel("command latency [ms]")
    ax2.set_xlabel("time [s]")
    fig.tight_layout()
    png = os.path.join(out, "soak.png")
    fig.savefig(png, dpi=100)
    print(f"figure: {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
