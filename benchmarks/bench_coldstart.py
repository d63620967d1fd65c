"""
Cold start of the nodes: seconds from starting a node process to its first published state.

Measured after a fresh ``colcon build`` (cold: the first run; warm: the next), beside the 3 s
target.

``python benchmarks/bench_coldstart.py [--runs N] [--no-precompile]`` builds the package in a
temporary colcon workspace (``--no-precompile``: without compiling the numba kernels at build
time, as before the build compiled them), then starts the three installed executables together,
each with ``-p scenario:=trapezoid``, and a probe that notes the first ``/joint_states``
(simulator), ``/ee/reference`` (trajectory) and ``/effort_controller/commands`` (controller).
The lockstep simulator re-sends its first state every 0.25 s, so a state published before the
probe matched costs at most that much. Prints the figures; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import platform
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: The probe process: its own module, which imports rclpy and the installed package at top level.
PROBE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "coldstart_probe.py")
COPY = ("setup.py", "setup.cfg", "package.xml", "resource", "spacemanip_ros", "config", "launch")
#: The first published state of each node.
FIRST = {"simulator": "/joint_states", "trajectory": "/ee/reference",
         "controller": "/effort_controller/commands"}
#: The log line each node writes once it is ready to publish (wall-clock ROS log stamp).
READY = {"simulator": "configured:", "trajectory": "ready:", "controller": "configured:"}
TARGET_S = 3.0


def build(ws: str, precompile: bool) -> float:
    """Copy the package into ``ws/src``, ``colcon build`` it; return the wall seconds."""
    src = os.path.join(ws, "src", "spacemanip_ros")
    os.makedirs(src)
    for name in COPY:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, os.path.join(src, name),
                            ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(path, src)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ["PATH"])
    env.pop("SPACEMANIP_NO_PRECOMPILE", None)
    if not precompile:
        env["SPACEMANIP_NO_PRECOMPILE"] = "1"
    t0 = time.monotonic()
    subprocess.run([os.path.join(os.path.dirname(sys.executable), "colcon"), "build",
                    "--event-handlers", "console_direct-"], cwd=ws, env=env, check=True,
                   stdout=subprocess.DEVNULL)
    return time.monotonic() - t0


def install_env(ws: str) -> dict:
    """Environment using only the install (as sourcing its setup.bash would), local DDS."""
    install = os.path.join(ws, "install", "spacemanip_ros")
    lib = os.path.join(install, "lib")
    site = next(os.path.join(lib, d, "site-packages") for d in os.listdir(lib)
                if d.startswith("python3"))
    env = dict(os.environ, PYTHONPATH=site, PYTHONUNBUFFERED="1",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "148"),
               AMENT_PREFIX_PATH=os.pathsep.join(
                   filter(None, [install, os.environ.get("AMENT_PREFIX_PATH")])))
    env.pop("NUMBA_CACHE_DIR", None)
    return env


def ready_after(log_path: str, text: str, started_wall: float) -> float | None:
    """Return the seconds from ``started_wall`` to the ROS log line containing ``text``."""
    with open(log_path, encoding="utf-8") as f:
        for line in f:
            if text in line:
                return float(line.split("] [")[1].rstrip("]")) - started_wall
    return None


def run_once(ws: str) -> tuple[dict[str, float | None], dict[str, float | None]]:
    """
    Start the probe, then the three nodes; return each node's seconds to its first state.

    Two figures per node: to its first state as the probe saw it, and to its ready log line
    (which excludes the probe's DDS discovery).
    """
    env = install_env(ws)
    probe = subprocess.Popen([sys.executable, PROBE], env=env, stdout=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in probe.stdout], daemon=True).start()
    assert lines.get(timeout=120).strip() == "ready", "probe did not start"
    exe = os.path.join(ws, "install", "spacemanip_ros", "lib", "spacemanip_ros")
    procs, started, walls, logs = {}, {}, {}, {}
    for name in FIRST:
        logs[name] = os.path.join(ws, f"{name}-{time.monotonic_ns()}.log")
        with open(logs[name], "w", encoding="utf-8") as log:
            started[name], walls[name] = time.monotonic(), time.time()
            procs[name] = subprocess.Popen(
                [os.path.join(exe, name), "--ros-args", "-p", "scenario:=trapezoid"], env=env,
                stdout=subprocess.DEVNULL, stderr=log)
    first: dict[str, float] = {}
    end = time.monotonic() + 180.0
    while len(first) < len(FIRST) and time.monotonic() < end:
        try:
            topic, stamp = lines.get(timeout=1.0).split()
        except queue.Empty:
            continue
        first[topic] = float(stamp)
    for proc in (*procs.values(), probe):
        proc.send_signal(signal.SIGTERM)  # SIGINT may be ignored (a background job)
    for proc in (*procs.values(), probe):
        proc.wait(30)
    seen = {name: (first[FIRST[name]] - started[name]) if FIRST[name] in first else None
            for name in FIRST}
    return seen, {name: ready_after(logs[name], READY[name], walls[name]) for name in FIRST}


def report(label: str, times: dict[str, float | None]) -> None:
    """Print one line of figures against the target."""
    parts = [f"{name} {t:.2f} s" if t is not None else f"{name} none in 180 s"
             for name, t in times.items()]
    worst = max((t for t in times.values() if t is not None), default=float("inf"))
    verdict = "within" if worst <= TARGET_S else "OVER"
    print(f"{label}: " + ", ".join(parts) + f"  (target {TARGET_S:.0f} s: {verdict})",
          flush=True)


def main() -> None:
    """Build, then time the cold and the warm runs."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=2, help="runs after the build (first = cold)")
    ap.add_argument("--no-precompile", action="store_true",
                    help="build without compiling the kernels at build time")
    args = ap.parse_args()
    print(f"machine: {platform.node()} {platform.machine()} {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, load average "
          + " ".join(f"{x:.1f}" for x in os.getloadavg()), flush=True)
    ws = tempfile.mkdtemp(prefix="bench_coldstart_")
    try:
        mode = "without" if args.no_precompile else "with"
        print(f"fresh colcon build ({mode} precompile): {build(ws, not args.no_precompile):.1f} s",
              flush=True)
        for k in range(args.runs):
            label = "cold (first run after the build)" if k == 0 else f"warm (run {k + 1})"
            seen, ready = run_once(ws)
            report(f"{label}, first state at a probe", seen)
            report(f"{label}, node ready (log line)", ready)
    finally:
        shutil.rmtree(ws, ignore_errors=True)


if __name__ == "__main__":
    main()
