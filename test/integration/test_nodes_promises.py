"""
README promises of the controller node, over real DDS.

A probe plays simulator and trajectory node: a bad parameter is refused, ``sync: latest`` pairs
a state with the latest reference, a fixed ``momentum`` is used as given, an Euler-singular base
pose gives an ERROR and zero torque, deactivating publishes zero torque, and a reference that
arrives just after a simulator reset (time jumping back) is used without a re-send.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from support_controller_io import CMD, DT_NS, command_for, controller_error, good_messages
from support_domains import new_domain
from support_nodes import Probe, log_dir, node

import spacemanip_ros as sm
from spacemanip_ros.core.input_assembly import reference_at
from spacemanip_ros.core.lie import quat_from_rot

pytestmark = pytest.mark.dds

#: A total momentum unlike the scenario's estimate (the controller must use it as given).
MU = np.array([0.5, -0.3, 0.2, 1.0, -2.0, 0.5])
DEACTIVATE = 4  # lifecycle_msgs/msg/Transition.TRANSITION_DEACTIVATE


def _rig(domain: int, name: str, **params: object):
    scen = sm.load_scenario("trapezoid")
    d = log_dir(name)
    probe = Probe(domain, d, [CMD, "/diagnostics", "/rosout"])
    ctrl = None
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        ctrl = node("controller", domain, d, scenario="trapezoid", **params)
        probe.send({"op": "wait_matched", "pubs": ["js", "odom", "ref"]})
        probe.wait_for(lambda e: e.get("event") == "matched", 60.0, "controller matched")
        yield probe, scen, scen.controller_robot()
    finally:
        if ctrl is not None:
            ctrl.stop()
        probe.stop()


@pytest.fixture(scope="module")
def rig(module_domain: int):
    yield from _rig(module_domain, "promises")


@pytest.fixture(scope="module")
def latest_domain() -> int:
    """Return the domain of :func:`rig_latest` (the module's second rig, beside ``rig``'s)."""
    return new_domain()


@pytest.fixture(scope="module")
def rig_latest(latest_domain: int):
    yield from _rig(latest_domain, "promises_latest", sync="latest", momentum=MU.tolist())


def _send(probe: Probe, msgs: dict, keys=("js", "odom", "ref")) -> None:
    for key in keys:
        probe.send(msgs[key])


def _ask(probe: Probe, msgs: dict, keys: tuple, stamp: int, since: int) -> list:
    """
    Send ``msgs`` again every second until the command for ``stamp`` comes (20 s at most).

    With ``sync: latest`` the controller reads best effort: a message it had not matched yet
    is lost to it, as a real simulator's would be, which streams states or re-sends them.
    """
    end = time.monotonic() + 20.0
    while True:
        _send(probe, msgs, keys)
        try:
            return command_for(probe, stamp, since, timeout=1.0)
        except AssertionError:
            if time.monotonic() > end:
                raise


def _offline(scen: sm.Scenario, robot, msgs: dict, stamp: int | None = None,
             **overrides) -> np.ndarray:
    """
    Return the command a fresh offline controller computes from the same messages.

    :param stamp: The state's stamp, when the reference carries another one: the reference is
        then brought to it (``input_assembly.reference_at``), as the node does in ``latest``.
    """
    ctrl = scen.make_controller(**overrides)
    ref = msgs["ref"]
    g = np.eye(4)
    g[:3, :3] = sm.core.lie.rot_from_quat(np.asarray(ref["q"]))
    g[:3, 3] = ref["p"]
    reference = sm.Reference(g, np.asarray(ref["v"]), np.asarray(ref["a"]))
    if stamp is not None:
        reference, _ = reference_at({ref["stamp"]: reference}, stamp, 10**9)
    tau, _ = ctrl.step(scen.phi0, scen.dphi0, reference)
    return tau


def test_bad_parameter_is_refused(domain: int):
    d = log_dir("bad_param")
    proc = node("controller", domain, d, scenario="trapezoid", input_timeout=-1.0)
    try:
        rc = proc.popen.wait(60)
    finally:
        proc.stop()
    assert rc != 0
    log = proc.log()
    assert "input_timeout" in log and "-1.0" in log, log


def test_unsafe_gains_refused_naming_the_override_and_accepted_with_it(domain: int):
    """Gains against Theorem 1 (Kd - Ki not PD): refused with a hint naming a real parameter."""
    d = log_dir("unsafe_gains")
    refused = node("controller", domain, d, scenario="trapezoid", ki=[20.0])
    try:
        assert refused.wait_log("configure failed", 60.0), refused.log()
        assert "Kd - Ki" in refused.log() and "controller node's parameter" in refused.log()
    finally:
        refused.stop()
    accepted = node("controller", domain, d, scenario="trapezoid", ki=[20.0],
                    allow_unsafe_gains=True)
    try:
        assert accepted.wait_log("configured", 60.0), accepted.log()
        assert "configure failed" not in accepted.log()
    finally:
        accepted.stop()


def test_posture_parameter_reaches_the_law_and_is_checked(domain: int):
    """The node's ``posture`` (R1's q_c): a wrong length is refused at configure, naming it."""
    d = log_dir("posture_param")
    bad = node("controller", domain, d, scenario="trapezoid", posture=[0.0, 0.5])
    try:
        assert bad.wait_log("configure failed", 60.0), bad.log()
        assert "posture must be 7 finite joint angles" in bad.log(), bad.log()
    finally:
        bad.stop()


def test_sync_latest_and_fixed_momentum(rig_latest):
    """
    The state at stamp 0 takes a reference of another stamp, brought to its own; ``momentum``.

    The reference stamped 1 ms is propagated back to the state's stamp with its twist: the
    command is the offline one for that reference (and not for the unpropagated one).
    """
    probe, scen, robot = rig_latest
    msgs = good_messages(scen, robot, 0)
    msgs["ref"]["stamp"] = 1_000_000  # never equal to a state stamp: exact sync would not answer
    mark = probe.mark()
    tau = np.array(_ask(probe, msgs, ("ref", "odom", "js"), 0, mark))
    expected = _offline(scen, robot, msgs, 0, momentum=MU)
    assert np.abs(tau - expected).max() < 1e-9 * max(1.0, np.abs(expected).max())
    assert np.abs(expected - _offline(scen, robot, msgs, 0)).max() > 1e-3  # MU matters
    assert np.abs(expected - _offline(scen, robot, msgs, momentum=MU)).max() > 1e-6


def test_late_odometry_is_not_a_reset(rig_latest):
    """
    Take a late odometry for what it is, not for a simulator reset.

    Over a network the odometry of a state may arrive after a newer joint state was answered
    (two writers): that is no simulator reset. A real one (the joint state back at t = 0) is,
    and its log line, after the late odometry's on the same writer, shows there was one only.
    """
    probe, scen, robot = rig_latest
    mark = probe.mark()
    for k in (2, 3):
        _ask(probe, good_messages(scen, robot, k), ("ref", "odom", "js"), k * DT_NS, mark)
    for k in (4, 5):  # answered with the odometry of t = 3
        _ask(probe, good_messages(scen, robot, k), ("ref", "js"), k * DT_NS, mark)
    _send(probe, good_messages(scen, robot, 4), ("odom",))  # late: older than the answer
    _ask(probe, good_messages(scen, robot, 6), ("ref", "odom", "js"), 6 * DT_NS, mark)
    # A simulator reset:
    _ask(probe, good_messages(scen, robot, 0), ("ref", "odom", "js"), 0, mark)
    probe.wait_for(lambda e: e.get("topic") == "/rosout" and "time jumped back" in e["msg"],
                   20.0, "the reset's log line", mark)
    resets = [e for e in probe.seen[mark:]
              if e.get("topic") == "/rosout" and "time jumped back" in e["msg"]]
    assert len(resets) == 1 and resets[0]["level"] == 20, resets  # one writer each: INFO


def test_a_reset_with_a_second_state_writer_is_warned_naming_both(rig_latest, latest_domain):
    """
    Two plants on one domain: the stamps jump back and forth, and the reset says who writes.

    Measured: a main job beside the test suite on one domain reset its controller 11 times in
    one second and ended 3.4 m off with INFO lines only. With a second probe (a second
    ``joint_states`` and ``base/odom`` publisher) alive, a reset is a WARN naming both writers
    of the input whose stamps went back first (the odometry, sent before the joint state);
    with one writer (the test before) it is an INFO line. The last test of this rig.
    """
    probe, scen, robot = rig_latest
    second = Probe(latest_domain, log_dir("promises_second_writer"), ["/rosout"])
    try:
        second.wait_for(lambda e: e.get("event") == "ready", 60.0, "second probe ready")
        second.send({"op": "wait_matched", "pubs": ["js", "odom"]})  # the controller knows it
        second.wait_for(lambda e: e.get("event") == "matched", 60.0, "second writer matched")
        mark = probe.mark()
        for k in (20, 10):  # forward, then back: a reset (stamps no earlier test answered)
            _ask(probe, good_messages(scen, robot, k), ("ref", "odom", "js"), k * DT_NS, mark)
        line = probe.wait_for(lambda e: e.get("topic") == "/rosout"
                              and "time jumped back" in e["msg"], 20.0, "the reset's line", mark)
    finally:
        second.stop()
    # Both counted and named; the second probe's node name may not be discovered yet.
    assert re.search(r"2 publishers on /base/odom \(/probe, (/probe|a node not named in the "
                     r"graph yet)\)", line["msg"]), line
    assert "two plants on one ROS domain" in line["msg"] and line["level"] == 30, line  # WARN


def test_singular_base_pose_is_an_error_with_zero_torque(rig):
    probe, scen, robot = rig
    msgs = good_messages(scen, robot, 1)
    theta = scen.phi0[:6].copy()
    theta[robot.base_rot_index] = np.pi / 2  # second Euler rotation at 90 degrees
    g = sm.base_pose(robot, theta)
    msgs["odom"].update(p=list(g[:3, 3]), q=list(quat_from_rot(g[:3, :3])))
    mark = probe.mark()
    _send(probe, msgs, ("odom",))
    assert command_for(probe, msgs["odom"]["stamp"], mark) == [0.0] * robot.n_arm
    controller_error(probe, ["/base/odom", "singular"], mark)


def test_reference_right_after_a_reset_is_used(rig):
    """
    A reference that arrives just after a simulator reset is used without a re-send.

    After stamps up to 5, time jumps back to 0 (a simulator reset) and the reference for t = 0
    arrives before the state: the controller answers t = 0 from it, without a re-send.
    """
    probe, scen, robot = rig
    for k in range(2, 6):
        mark = probe.mark()
        _send(probe, good_messages(scen, robot, k))
        command_for(probe, k * DT_NS, mark)
    msgs = good_messages(scen, robot, 0)
    mark = probe.mark()
    probe.send(msgs["ref"])
    probe.wait_for(lambda e: e.get("event") == "done" and e["op"] == "ref", 10.0, "ref sent",
                   mark)
    time.sleep(0.5)  # let the reference arrive first, as it can after a reset
    _send(probe, msgs, ("odom", "js"))
    tau = np.array(command_for(probe, 0, mark))
    expected = _offline(scen, robot, msgs)
    assert np.abs(tau - expected).max() < 1e-9 * max(1.0, np.abs(expected).max())


def test_deactivate_publishes_zero_torque(rig):
    """Runs last on its rig: the controller stays inactive."""
    probe, scen, robot = rig
    mark = probe.mark()
    _send(probe, good_messages(scen, robot, 1))
    assert any(v != 0.0 for v in command_for(probe, DT_NS, mark))
    mark = probe.mark()
    probe.send({"op": "transition", "node": "controller", "id": DEACTIVATE})
    ev = probe.wait_for(lambda e: e.get("event") == "transition", 20.0, "deactivate answered",
                        mark)
    assert ev["success"]
    zero = probe.wait_for(lambda e: e.get("topic") == CMD and e["data"] == [0.0] * robot.n_arm,
                          20.0, "a zero-torque command on deactivation", mark)
    assert zero["stamp"] == DT_NS  # answered for the last state it saw
