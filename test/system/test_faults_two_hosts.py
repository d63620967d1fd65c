"""
Two emulated hosts: simulator + recorder on host a, trajectory + controller on host b.

The hosts are network namespaces joined by a veth pair (``tools/two_hosts.py``); DDS runs over
UDP on the link only.

Cases: a clean realtime run; a 1 s partition in realtime (the simulator applies zero torque
after ``command_timeout`` and reports it, the controller reports stale input, both recover by
themselves); a partition in lockstep (the run finishes); 20 +- 5 ms delay and 2 % loss through
a user-space relay (no netem/iptables on this kernel), lockstep and realtime. In every case the
recorder's own counts equal the bag's.
Needs root (``ip netns``); skips without it.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from support_nodes import ROOT, dds_env, log_dir
from support_scenarios import hold_scenario

import spacemanip_ros as sm
from spacemanip_ros.bag.reader import read_bag

pytestmark = [
    pytest.mark.dds, pytest.mark.slow,
    pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                       reason="two hosts need root and iproute2 (ip netns) to make namespaces"),
]


def two_hosts(domain: int, *args: str) -> tuple[subprocess.CompletedProcess, str]:
    """Run the two_hosts tool; return the process and the run directory."""
    out = os.path.join(log_dir("two_hosts"), "run")
    proc = subprocess.run([sys.executable, "-m", "spacemanip_ros.tools.two_hosts", *args,
                           "--output", out], cwd=ROOT, env=dds_env(domain),
                          capture_output=True, text=True, timeout=600)
    return proc, out


def assert_recorder_counts_equal_bag(out: str) -> dict[str, int]:
    """Assert that the recorder's final line (its counts per topic) equals the bag's metadata."""
    with open(os.path.join(out, "recorder.out"), encoding="utf-8") as f:
        line = [ln for ln in f if ln.startswith("recorded ")][-1]
    logged = {t: int(n) for t, n in re.findall(r"(/\S+)=(\d+)", line.split(";", 1)[1])}
    with open(os.path.join(out, "bag", "metadata.yaml"), encoding="utf-8") as f:
        meta = yaml.safe_load(f)["rosbag2_bagfile_information"]
    in_bag = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert logged == in_bag and sum(in_bag.values()) == meta["message_count"] > 0
    return in_bag


def final_tracking_error(out: str) -> float:
    """
    Return the position error [m] at the last stamp with both an output and a desired pose.

    NaN when no stamp has both (a lossy link can leave none: the figure is printed only).
    """
    data = read_bag(os.path.join(out, "bag"), ["/ee/pose", "/ee/desired_pose"],
                    keep_messages=False)
    pose, want = data["/ee/pose"], data["/ee/desired_pose"]
    common = np.intersect1d(pose.stamp, want.stamp)
    if common.size == 0:
        return math.nan
    t = common[-1]
    return float(np.linalg.norm(pose["position"][pose.stamp == t][-1]
                                - want["position"][want.stamp == t][-1]))


def levels(out: str, node: str) -> list[int]:
    """
    Return the diagnostic levels a node reported while the simulator ran, in the recorded order.

    Reports received after the simulator's last state are left out: once the run has ended the
    controller rightly reports stale input before it is stopped.
    """
    data = read_bag(os.path.join(out, "bag"), ["/diagnostics", "/joint_states"])
    diag, end = data["/diagnostics"], data["/joint_states"].t[-1]
    return [int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else int(s.level)
            for m, t in zip(diag.messages, diag.t, strict=True) if t <= end
            for s in m.status if s.name.endswith(node)]


def test_two_hosts_clean_realtime(domain: int) -> None:
    scen = hold_scenario(log_dir("two_hosts_clean"), 3.0, spin=False)
    proc, out = two_hosts(domain, scen, "--mode", "realtime")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "finished: 300 steps" in proc.stdout, proc.stdout
    counts = assert_recorder_counts_equal_bag(out)
    assert counts["/effort_controller/commands"] > 0
    error = final_tracking_error(out)
    assert error < 1e-3
    print(f"two hosts, realtime: final tracking error {error * 1e3:.3g} mm; "
          f"{sum(counts.values())} messages recorded")


def partition_realtime(domain: int, scenario: str, duration: float,
                       at: float = 2.0) -> tuple[str, str, int]:
    """
    Run in realtime with the link down for 1 s, ``at`` s after the start.

    :returns: ``(stdout, dir, timeouts)``.
    """
    proc, out = two_hosts(domain, "--partition", f"{at}:1", scenario, "--mode", "realtime",
                          "--duration", str(duration), "-p", "simulator:command_timeout=0.3",
                          "-p", "controller:input_timeout=0.3")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "link was down for 1.0 s" in proc.stdout, proc.stdout
    with open(os.path.join(out, "simulator.log"), encoding="utf-8") as f:
        sim_log = f.read()
    with open(os.path.join(out, "controller.log"), encoding="utf-8") as f:
        ctrl_log = f.read()
    assert "(command_timeout 0.3 s): zero torque" in sim_log  # the link was in the data path
    assert "stale input: /joint_states" in ctrl_log
    timeouts = int(re.search(r"command timeouts (\d+)", sim_log).group(1))
    assert timeouts > 0
    seq = levels(out, "simulator")  # recorded on its own host: the error, then OK by itself
    assert 2 in seq and 0 in seq[seq.index(2):], ("simulator", seq)
    # The controller's reports cross the cut link (its error is in its log, above); it too is
    # back to OK by itself: its last report of the run is OK.
    seq = levels(out, "controller")
    assert seq and seq[-1] == 0, ("controller", seq)
    assert_recorder_counts_equal_bag(out)
    return proc.stdout, out, timeouts


def test_two_hosts_partition_realtime_recovers(domain: int) -> None:
    """At rest (no drift while the torque is zero): the reporting and the recovery."""
    scen = hold_scenario(log_dir("two_hosts_hold"), 6.0, spin=False)
    stdout, out, timeouts = partition_realtime(domain, scen, 6.0)
    assert "finished: 600 steps" in stdout, stdout
    print(f"two hosts, 1 s partition in realtime (at rest): {timeouts} zero-torque steps "
          f"(command timeouts), simulator and controller back to OK by themselves")


def test_two_hosts_partition_realtime_during_motion(domain: int) -> None:
    """
    Cut the link during the trapezoid's motion: the controller brings the arm back.

    The cut falls 1 s after the start; with the base at rest the controller brings the arm
    back to the held end pose within the run. With the scenario's spinning base no controller
    could: held past its 3.45 s, the arm ends out of reach by 6 s even without a cut (the
    offline loop shows it).
    """
    scen = hold_scenario(log_dir("two_hosts_motion"), 6.0, spin=False, hold=False)
    stdout, out, timeouts = partition_realtime(domain, scen, 6.0, at=1.0)
    assert "finished: 600 steps" in stdout, stdout
    js = read_bag(os.path.join(out, "bag"), ["/joint_states"],
                  keep_messages=False)["/joint_states"]
    driven = np.abs(js["effort"]).max(axis=1) > 0.0
    cut = js.stamp[np.argmax(driven):][~driven[np.argmax(driven):]]  # zero torque once driven
    motion_end = sm.load_scenario(scen).make_trajectory(np.eye(4)).duration
    assert cut.size and cut.min() < motion_end, ("zero torque after the motion", cut)
    error = final_tracking_error(out)
    print(f"two hosts, 1 s partition in realtime during the trapezoid (at rest): {timeouts} "
          f"zero-torque steps at t = {cut.min():.2f} .. {cut.max():.2f} s (motion ends at "
          f"{motion_end:.2f} s); final tracking error {error * 1e3:.3g} mm")
    assert error < 1e-3


def test_two_hosts_partition_lockstep_finishes(domain: int) -> None:
    proc, out = two_hosts(domain, "--partition", "0.3:1", "trapezoid", "--duration", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "finished: 200 steps" in proc.stdout and "link was down for 1.0 s" in proc.stdout
    counts = assert_recorder_counts_equal_bag(out)
    with open(os.path.join(out, "simulator.log"), encoding="utf-8") as f:
        timeouts = int(re.search(r"command timeouts (\d+)", f.read()).group(1))
    # Every step was answered, or taken with zero torque after command_timeout (a 1 s cut
    # against the 1 s default timeout: either may happen, depending on when the link drops).
    assert counts["/effort_controller/commands"] + timeouts >= 200, (counts, timeouts)
    print(f"two hosts, 1 s partition in lockstep: finished ({timeouts} command timeouts); "
          f"final tracking error "
          f"{final_tracking_error(out) * 1e3:.3f} mm")


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_two_hosts_delay_and_loss(mode: str, domain: int) -> None:
    """20 +- 5 ms and 2 % loss on every datagram (lossy_relay in a routing namespace)."""
    scen = ("trapezoid" if mode == "lockstep"
            else hold_scenario(log_dir("two_hosts_relay"), 4.0, spin=False))
    duration = "1" if mode == "lockstep" else "4"
    proc, out = two_hosts(domain, "--relay", "20:5:0.02", scen,
                          "--mode", mode, "--duration", duration,
                          "-p", "simulator:command_timeout=0.5")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    steps = int(float(duration) * 100)
    assert f"finished: {steps} steps" in proc.stdout, proc.stdout
    forwarded, dropped = map(int, re.search(r"relay: forwarded (\d+) dropped (\d+)",
                                            proc.stdout).groups())
    assert dropped > 0 and forwarded > 10 * dropped
    data = read_bag(os.path.join(out, "bag"), ["/effort_controller/commands", "/joint_states"],
                    keep_messages=False)
    assert np.isfinite(data["/effort_controller/commands"]["data"]).all()
    assert np.isfinite(data["/joint_states"]["effort"]).all()
    assert_recorder_counts_equal_bag(out)
    timing = re.search(r"timing: (.*)", proc.stdout).group(1)
    print(f"two hosts via relay 20+-5 ms, 2 % loss, {mode}: {dropped} of "
          f"{forwarded + dropped} datagrams dropped; final tracking error "
          f"{final_tracking_error(out) * 1e3:.3g} mm; {timing}")
