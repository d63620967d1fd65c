"""
Run a scenario end to end, each node its own process over DDS, and record it.

``run_scenario trapezoid [--output DIR] [--mode lockstep|realtime] [--duration S] [--no-record]``
(or ``python -m spacemanip_ros.tools.run_scenario trapezoid``).

Order: the recorder (``python -m spacemanip_ros.bag.recorder --output DIR/bag``) until it prints
``recorder ready``; then controller, trajectory and simulator with
``--ros-args --params-file DIR/params.yaml`` (written from ``config/params/<scenario>.yaml`` and
the options). The simulator waits until controller, trajectory and recorder are matched
(``wait_for_subscribers``), steps to the scenario's end and exits; the others are then stopped
(SIGINT to their process groups; the recorder finishes its bag). Ctrl-C/SIGTERM stop every
child. Prints and returns the run's output directory.

A recording is the point of a recorded run: when the recorder exits with an error (disk full,
file-size limit: it logs one ERROR naming the file and the bytes written), the run is stopped
and ``run_scenario`` fails saying the bag is incomplete, also when the recorder fails while
finishing the bag after the simulator ended. Never exit 0 on a lost recording.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence

import yaml

from spacemanip_ros.core.robot import config_path
from spacemanip_ros.core.scenario import load_scenario

NODES = ("controller", "trajectory", "simulator")
#: Process name -> (command prefix, environment additions).
Placement = Callable[[str], tuple[list[str], dict[str, str]]]
READY_LINE = "recorder ready"


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Return the command-line options."""
    ap = argparse.ArgumentParser(prog="run_scenario", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario name (config/scenarios/<name>.yaml) or path")
    ap.add_argument("--output", "-o", help="run directory (default: runs/<name>-<time>)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default=None)
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds")
    ap.add_argument("--no-record", action="store_true", help="run without the recorder")
    ap.add_argument("--max-bag-size", type=int, default=0,
                    help="split the bag at this many bytes per file (0: never)")
    ap.add_argument("--max-bag-duration", type=float, default=0.0,
                    help="split the bag at this many seconds per file (0: never)")
    ap.add_argument("--param", "-p", action="append", default=[], metavar="NODE:NAME=VALUE",
                    help="set a node parameter (YAML value), e.g. simulator:command_timeout=0.3")
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="wall seconds to wait for the recorder and the nodes to start")
    return ap.parse_args(argv)


def write_params(args: argparse.Namespace, scenario_arg: str, out: str) -> str:
    """Write the run's ``params.yaml`` (ros__parameters format) and return its path."""
    name = os.path.splitext(os.path.basename(scenario_arg))[0]
    template = config_path("params", f"{name}.yaml")
    doc: dict = {}
    if os.path.isfile(template):
        with open(template, encoding="utf-8") as f:
            doc = yaml.safe_load(f) or {}
    # The shipped files key each node as "/**/<node>" (any namespace); keep their keys.
    key = {n: next((k for k in doc if k.rsplit("/", 1)[-1] == n), n) for n in NODES}
    for node in NODES:
        doc.setdefault(key[node], {}).setdefault("ros__parameters", {})["scenario"] = scenario_arg
    for node in NODES:  # a recorded run publishes nothing before the recorder is matched
        doc[key[node]]["ros__parameters"]["wait_for_recorder"] = (
            "" if args.no_record else "recorder")
    sim = doc[key["simulator"]]["ros__parameters"]
    sim["wait_for_subscribers"] = 2 if args.no_record else 3
    sim.setdefault("progress_period", 0.5)
    sim["exit_at_end"] = True
    if args.mode:
        sim["mode"] = args.mode
    if args.duration:
        sim["duration"] = float(args.duration)
    if sim.get("mode", "lockstep") == "realtime":
        doc[key["controller"]]["ros__parameters"]["sync"] = "latest"
    for item in args.param:
        node, sep, rest = item.partition(":")
        name, eq, value = rest.partition("=")
        if node not in NODES or not sep or not eq or not name:
            raise RuntimeError(f"--param {item!r}: expected NODE:NAME=VALUE, NODE one of "
                               f"{', '.join(NODES)}")
        doc[key[node]]["ros__parameters"][name] = yaml.safe_load(value)
    path = os.path.join(out, "params.yaml")
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(doc, f, sort_keys=False)
    return path


class Children:
    """Child processes, each in its own process group, stopped together."""

    def __init__(self, env: dict, log_dir: str) -> None:
        self.env, self.log_dir = env, log_dir
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, args: list[str], pipe: bool = False,
              placement: Placement | None = None) -> subprocess.Popen:
        """
        Start ``args``; stderr (and stdout unless ``pipe``) go to ``<log_dir>/<name>.log``.

        :param placement: Gives the command prefix and environment additions of process
            ``name`` (e.g. ``ip netns exec HOST`` and that host's DDS settings).
        """
        prefix, extra = placement(name) if placement is not None else ([], {})
        log = open(os.path.join(self.log_dir, f"{name}.log"), "w", encoding="utf-8")  # noqa: SIM115 - the child's log, open while it runs
        proc = subprocess.Popen([*prefix, *args], env={**self.env, **extra},
                                stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE if pipe else log, stderr=log, text=True,
                                start_new_session=True)
        self.procs[name] = proc
        return proc

    def stop(self, names: Sequence[str] | None = None, timeout: float = 15.0) -> None:
        """SIGINT the process groups, wait, then SIGKILL what is left."""
        names = list(names) if names is not None else list(self.procs)
        for name in names:
            if self.procs[name].poll() is None:
                os.killpg(self.procs[name].pid, signal.SIGINT)
        end = time.monotonic() + timeout
        for name in names:
            try:
                self.procs[name].wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(self.procs[name].pid, signal.SIGKILL)
                self.procs[name].wait()


def _wait_line(proc: subprocess.Popen, line: str, timeout: float, copy_to: str) -> bool:
    """Wait for ``line`` on the process's stdout; every stdout line is copied to ``copy_to``."""
    found = threading.Event()

    def read() -> None:
        with open(copy_to, "w", encoding="utf-8") as out:
            for text in proc.stdout:
                out.write(text)
                out.flush()
                if line in text:
                    found.set()

    threading.Thread(target=read, daemon=True).start()
    end = time.monotonic() + timeout
    while not found.is_set() and proc.poll() is None and time.monotonic() < end:
        found.wait(0.1)
    return found.is_set()


def _follow(path: str, stop: threading.Event) -> None:
    """Print the simulator's progress lines from its log while it runs."""
    with open(path, encoding="utf-8") as f:
        while not stop.is_set():
            line = f.readline()
            if not line:
                time.sleep(0.1)
                continue
            if "[simulator]" in line:
                print("  " + line.split("]: ", 1)[-1].rstrip(), flush=True)


def _print_inputs_line(path: str) -> None:
    """Print the controller's ``inputs:`` line (steps, aligned, skipped) from its log."""
    with contextlib.suppress(OSError), open(path, encoding="utf-8") as f:
        for line in f:
            if "[controller]: inputs: " in line:
                print("  controller " + line.split("]: ", 1)[-1].rstrip(), flush=True)


def _wait_simulator(kids: Children) -> int | None:
    """Wait for the simulator's exit code; None if the recorder failed first."""
    sim, rec = kids.procs["simulator"], kids.procs.get("recorder")
    while sim.poll() is None:
        if rec is not None and rec.poll() not in (None, 0):
            return None
        time.sleep(0.1)
    return sim.returncode


def _check_recording(rc: int | None, out: str) -> None:
    """
    Check that the recorder's exit code says the bag is complete.

    :raises RuntimeError: If the recorder's exit code says the bag is incomplete.
    """
    if rc != 0:
        raise RuntimeError(
            f"recorder exited with {rc}: the bag {out}/bag is INCOMPLETE (see {out}/recorder.log;"
            f" free space, then bag_recover {out}/bag salvages its finished chunks)")


def run(argv: Sequence[str] | None = None, placement: Placement | None = None,
        during: Callable[[str], None] | None = None) -> str:
    """
    Run a scenario; return its output directory.

    :param placement: Where each process runs (see :meth:`Children.start`); here by default.
    :param during: Called with the output directory in a thread once every node is started
        (fault injection, e.g. a network partition).

    :raises RuntimeError: If a process fails to start or the simulator fails.
    """
    args = parse_args(argv)
    scen = load_scenario(args.scenario)  # validates before anything starts
    out = os.path.abspath(args.output or os.path.join(
        "runs", f"{scen.name}-{time.strftime('%Y%m%d-%H%M%S')}"))
    os.makedirs(out, exist_ok=True)
    params = write_params(args, args.scenario, out)
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    kids = Children(env, out)

    def on_signal(signum: int, _frame: object) -> None:
        kids.stop()
        raise SystemExit(128 + signum)

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if not args.no_record:
            rec = kids.start("recorder", [
                sys.executable, "-m", "spacemanip_ros.bag.recorder", "--output",
                os.path.join(out, "bag"), "--max-bag-size", str(args.max_bag_size),
                "--max-bag-duration", str(args.max_bag_duration)], pipe=True,
                placement=placement)
            if not _wait_line(rec, READY_LINE, args.timeout, os.path.join(out, "recorder.out")):
                raise RuntimeError(f"recorder not ready within {args.timeout} s "
                                   f"(see {out}/recorder.log)")
        for name in NODES:
            kids.start(name, [sys.executable, "-m", f"spacemanip_ros.nodes.{name}",
                              "--ros-args", "--params-file", params], placement=placement)
        if during is not None:
            threading.Thread(target=during, args=(out,), daemon=True).start()
        print(f"run_scenario: {scen.name} ({scen.duration if not args.duration else args.duration}"
              f" s simulated) -> {out}", flush=True)
        stop = threading.Event()
        threading.Thread(target=_follow, args=(os.path.join(out, "simulator.log"), stop),
                         daemon=True).start()
        rc = _wait_simulator(kids)
        stop.set()
        kids.stop([n for n in kids.procs if n != "recorder"])
        _print_inputs_line(os.path.join(out, "controller.log"))
        if "recorder" in kids.procs:
            kids.stop(["recorder"])
            _check_recording(kids.procs["recorder"].returncode, out)
        if rc != 0:
            raise RuntimeError(f"simulator exited with {rc} (see {out}/simulator.log)")
    finally:
        kids.stop()
        for s, handler in old.items():
            signal.signal(s, handler)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Console script: run, print the output directory; exit code 0 on success."""
    try:
        out = run(argv)
    except RuntimeError as exc:
        print(f"run_scenario: {exc}", file=sys.stderr)
        return 1
    print(out, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
