"""
Lifecycle and exit of the node processes over real DDS.

* A failed configure (a missing URDF, an output frame the URDF lacks) with autostart ends the
  process with status 1 and exactly one log line, no traceback; without autostart the node stays
  ``unconfigured``, the configure service answers "not successful" and an ERROR diagnostic says
  why.
* SIGINT and SIGTERM end every node with status 0 and a clean stderr (no traceback, no
  "Failed to publish"): ten start/stop cycles of the three nodes, and one Ctrl-C while the
  controller is still compiling its kernels during configure.

Run as ``python test_nodes_lifecycle.py client <node>`` this file is the lifecycle client
process (it initializes rclpy; the test process never does).
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from support_nodes import PY, ROOT, Proc, dds_env, log_dir, node
from support_paths import SUPPORT

from spacemanip_ros.nodes.qos import QOS_STREAM

#: What must never appear on a node's stderr.
NOISE = ("Traceback", "Failed to publish", "[FATAL]", "RCLError", "Exception")
#: Log lines that say a node is up: (node, text).
READY = {"controller": "configured:", "trajectory": "ready:", "simulator": "configured:"}


def assert_clean(name: str, log: str) -> None:
    """Fail naming the first noise line of a node's stderr."""
    for line in log.splitlines():
        assert not any(n in line for n in NOISE), f"{name}: noise on stderr: {line}\n{log}"


def read_log(proc: Proc) -> str:
    """Return a stopped process's stderr log."""
    with open(proc.log_path, encoding="utf-8") as f:
        return f.read()


def run_to_exit(name: str, domain_id: int, *params: str) -> subprocess.CompletedProcess:
    """Run node ``name`` with ``-p`` parameters until it exits by itself."""
    args = [PY, "-m", f"spacemanip_ros.nodes.{name}", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.run(args, cwd=ROOT, env=dds_env(domain_id), capture_output=True,
                          text=True, timeout=120)


@pytest.mark.dds
@pytest.mark.parametrize("name, param, what", [
    ("controller", "urdf_path:=/nonexistent.urdf", "/nonexistent.urdf"),
    ("controller", "output_frame:=tool0", "tool0"),
    ("simulator", "urdf_path:=/nonexistent.urdf", "/nonexistent.urdf"),
    ("simulator", "output_frame:=tool0", "tool0"),
    ("trajectory", "urdf_path:=/nonexistent.urdf", "/nonexistent.urdf"),
])
def test_failed_configure_exits_1_with_one_line(name: str, param: str, what: str,
                                                domain: int) -> None:
    proc = run_to_exit(name, domain, param)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 1, proc.stderr
    assert len(lines) == 1, f"expected one line, got:\n{proc.stderr}"
    assert "[ERROR]" in lines[0] and what in lines[0], lines[0]
    assert f"[{name}]" in lines[0], lines[0]


@pytest.mark.dds
def test_failed_configure_without_autostart_stays_unconfigured(domain: int) -> None:
    logs = log_dir("lifecycle_unconfigured")
    ctrl = node("controller", domain, logs, autostart=False, urdf_path="/nonexistent.urdf")
    client = Proc([PY, os.path.abspath(__file__), "client", "controller"], domain,
                  os.path.join(logs, "client.log"))
    try:
        line = client.lines.get(timeout=60)
        assert line, "client exited:\n" + client.log()
        report = json.loads(line)
        assert report["configure_success"] is False, report
        assert report["state"] == "unconfigured", report
        assert report["diagnostic_level"] == 2, report  # DiagnosticStatus.ERROR
        assert "configure failed" in report["diagnostic_message"], report
        assert "/nonexistent.urdf" in report["diagnostic_message"], report
        assert ctrl.popen.poll() is None, "the node must keep running, unconfigured"
        assert ctrl.wait_log("configure failed", 5.0), ctrl.log()
    finally:
        client.stop()
        code = ctrl.stop()
    assert code == 0, read_log(ctrl)
    assert_clean("controller", read_log(ctrl))


def _start_three(domain_id: int, logs: str, cycle: int) -> dict[str, Proc]:
    extra = {"mode": "realtime"} if cycle % 2 else {"exit_at_end": False}
    return {
        "controller": node("controller", domain_id, logs, scenario="trapezoid"),
        "trajectory": node("trajectory", domain_id, logs, scenario="trapezoid"),
        "simulator": node("simulator", domain_id, logs, scenario="trapezoid", **extra),
    }


@pytest.mark.dds
@pytest.mark.slow
def test_ten_start_stop_cycles_exit_0_with_clean_stderr(domain: int) -> None:
    logs = log_dir("lifecycle_cycles")
    for cycle in range(10):
        sig = signal.SIGINT if cycle % 2 == 0 else signal.SIGTERM
        procs = _start_three(domain, logs, cycle)
        try:
            for name, proc in procs.items():
                assert proc.wait_log(READY[name], 120.0), f"cycle {cycle}: {name} not up:\n" \
                    + proc.log()
            time.sleep(0.3 * (cycle % 4))  # stop at different points of the run
        finally:
            for proc in procs.values():  # one signal each, all at once (a launch's Ctrl-C)
                if proc.popen.poll() is None:
                    os.killpg(proc.popen.pid, sig)
            for proc in procs.values():
                # TimeoutExpired: stop() below aborts it (SIGABRT: faulthandler, which the
                # EventsExecutor enables, prints where each thread hangs), then kills it; its
                # exit code fails the test.
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.popen.wait(20.0)
            codes = {name: proc.stop(signal.SIGABRT) for name, proc in procs.items()}
        for name, proc in procs.items():
            log = read_log(proc)
            assert codes[name] == 0, f"cycle {cycle} ({sig.name}): {name} exit {codes[name]}" \
                f"\n{log}"
            assert_clean(f"cycle {cycle} {name}", log)
            assert "published:" in log, f"cycle {cycle}: {name} did not shut down in order\n{log}"


@pytest.mark.dds
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_activation_completes_it_then_shuts_down_in_order(sig, domain: int) -> None:
    # Configure has succeeded: the stop waits for the (short) activation, then the node shuts
    # down from active: its last zero torque is published and counted (main ended at once
    # without either: cycle 4 of the ten cycles, once, under load).
    ctrl = Proc(_faulty("signal-in-activate", sig.name), domain,
                os.path.join(log_dir("lifecycle_activate"), "controller.log"))
    with contextlib.suppress(subprocess.TimeoutExpired):
        ctrl.popen.wait(120.0)  # it ends by itself: the signal came from within
    code = ctrl.stop(signal.SIGABRT)  # still running: aborted (faulthandler), fails below
    log = read_log(ctrl)
    assert code == 0, log
    assert_clean("controller", log)
    assert "configured:" in log, log
    assert "/effort_controller/commands=1" in log.split("published:")[-1].split(), \
        f"no ordered shutdown from active (one zero torque):\n{log}"


@pytest.mark.dds
def test_a_hung_middleware_teardown_is_cut_after_the_ordered_shutdown(domain: int) -> None:
    # destroy_node hangs for 60 s: the process still ends with status 0 well before, with its
    # published: line and one WARN saying the teardown was cut (main: killed after 20 s).
    traj = Proc(_faulty("hang-in-destroy"), domain,
                os.path.join(log_dir("lifecycle_teardown"), "trajectory.log"))
    assert traj.wait_log("ready:", 120.0), traj.log()
    os.killpg(traj.popen.pid, signal.SIGINT)
    with contextlib.suppress(subprocess.TimeoutExpired):
        traj.popen.wait(30.0)  # TEARDOWN_TIMEOUT after the published: line
    code = traj.stop(signal.SIGKILL)
    log = read_log(traj)
    assert code == 0, log
    assert "published:" in log, log
    cut = [line for line in log.splitlines() if "middleware teardown did not finish" in line]
    assert len(cut) == 1 and cut[0].startswith("[WARN]") and "[trajectory]" in cut[0], log
    assert_clean("trajectory", log)


def _faulty(*args: str) -> list[str]:
    """Return the command line of a node of ``test/support/faulty_nodes.py`` (trapezoid)."""
    return [PY, os.path.join(SUPPORT, "faulty_nodes.py"), *args,
            "--ros-args", "-p", "scenario:=trapezoid"]


@pytest.mark.dds
@pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="needs numba")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_while_compiling_during_configure(sig, tmp_path, monkeypatch, domain: int) -> None:
    # An empty numba cache: configure compiles the kernels (tens of seconds); the first saved
    # kernel (NUMBA_DEBUG_CACHE on stdout) says the compile is under way.
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    monkeypatch.setenv("NUMBA_DEBUG_CACHE", "1")
    ctrl = node("controller", domain, log_dir("lifecycle_compile"), scenario="trapezoid")
    end = time.monotonic() + 120.0
    while time.monotonic() < end:
        line = ctrl.lines.get(timeout=120.0)
        assert line, "controller exited:\n" + ctrl.log()
        if line.startswith("[cache] data saved"):
            break
    assert "configured:" not in ctrl.log(), "configure finished before the signal"
    t0 = time.monotonic()
    code = ctrl.stop(sig, timeout=30.0)
    waited = time.monotonic() - t0
    log = read_log(ctrl)
    assert code == 0, log
    assert "configured:" not in log, f"the signal waited for configure to finish ({waited:.1f} s)"
    assert_clean("controller", log)


# ---- the lifecycle client process (rclpy initialized only here, in a child with dds_env) ----

def _client_main(target: str) -> None:  # pragma: no cover - runs in a child process
    rclpy.init()
    nd = rclpy.create_node("lifecycle_client")
    diags: list = []
    sub = nd.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.extend(s for s in m.status if target in s.name), QOS_STREAM)
    change = nd.create_client(ChangeState, f"/{target}/change_state")
    get = nd.create_client(GetState, f"/{target}/get_state")
    assert change.wait_for_service(timeout_sec=60.0) and get.wait_for_service(timeout_sec=10.0)
    end = time.monotonic() + 10.0
    while sub.get_publisher_count() == 0 and time.monotonic() < end:
        rclpy.spin_once(nd, timeout_sec=0.1)

    def call(client, request):
        future = client.call_async(request)
        rclpy.spin_until_future_complete(nd, future, timeout_sec=30.0)
        return future.result()

    done = call(change, ChangeState.Request(transition=Transition(
        id=Transition.TRANSITION_CONFIGURE)))
    state = call(get, GetState.Request())
    end = time.monotonic() + 10.0
    while not any(d.level == DiagnosticStatus.ERROR for d in diags) and time.monotonic() < end:
        rclpy.spin_once(nd, timeout_sec=0.1)
    errors = [d for d in diags if d.level == DiagnosticStatus.ERROR] or diags or [None]
    last = errors[-1]
    print(json.dumps({
        "configure_success": bool(done.success), "state": state.current_state.label,
        "diagnostic_level": None if last is None else ord(last.level),
        "diagnostic_message": None if last is None else last.message}), flush=True)
    sys.stdin.readline()  # wait for the test to stop us
    nd.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":  # pragma: no cover
    if sys.argv[1:2] == ["client"]:
        _client_main(sys.argv[2])
