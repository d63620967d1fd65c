"""
Fuzzed messages (hypothesis) into the nodes' conversion functions and on into the control law.

The public conversion functions are chained as the controller node chains them: JointState,
Odometry, MultiDOFJointTrajectory, PoseStamped and Float64MultiArray with random field values
(NaN, +-Inf, 1e308, subnormals) and lengths (empty, short, long) and wrong joint names.

What must hold: a conversion either returns finite arrays of the right shape or raises the
package's ``InputError`` naming the topic and field; nothing else escapes; whenever every input
converts, the torque out of the law is finite and within the URDF effort limits. The number of
cases run is printed.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support_numerics import fuzz_budget

import spacemanip_ros as sm

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped, Transform, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from spacemanip_ros.core.trajectory import Reference
from spacemanip_ros.nodes.convert import (
    InputError,
    parse_command,
    parse_joint_state,
    parse_odom,
    parse_reference,
    pose_from_msg,
)

SCEN = sm.load_scenario("trapezoid")
ROBOT = SCEN.controller_robot()
NAMES = list(ROBOT.arm_joint_names)
INDEX = {name: k for k, name in enumerate(NAMES)}
N = ROBOT.n_arm
CASES = {"joint_state": 0, "odometry": 0, "reference": 0, "pose": 0, "command": 0,
         "law": 0, "accepted": 0}
FUZZ = settings(deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

#: Mostly sane values (so that whole messages do convert), with the nasty ones mixed in.
nasty = st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 5e-324,
                         0.0, -0.0])
value = st.one_of(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), nasty,
                  st.floats(allow_nan=True, allow_infinity=True))
name = st.one_of(st.sampled_from(NAMES), st.sampled_from(NAMES), st.text(max_size=8))


def vec(n: int) -> st.SearchStrategy[list[float]]:
    """N numbers: half of the time all sane (so whole messages convert), else anything."""
    return st.one_of(st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n),
                     st.lists(value, min_size=n, max_size=n))


def lengths(n: int) -> st.SearchStrategy[list[float]]:
    """Mostly the right length, sometimes empty, short or long."""
    return st.one_of(vec(n), vec(n), vec(n), st.lists(value, max_size=2 * n + 1))


def assert_named(err: InputError, topic: str) -> None:
    assert str(err).startswith(f"{topic}: field "), str(err)


sane = st.floats(-3.0, 3.0)
#: True 3 times in 4: most messages valid, so that a good share of cases reach the law.
often = st.integers(0, 3).map(bool)


@st.composite
def joint_states(draw: st.DrawFn) -> JointState:
    if draw(often):  # a valid message with random values (the law gets a case)
        names = draw(st.permutations(NAMES))
        return JointState(name=list(names), position=draw(st.lists(sane, min_size=N, max_size=N)),
                          velocity=draw(st.lists(sane, min_size=N, max_size=N)))
    names = draw(st.one_of(st.permutations(NAMES), st.lists(name, max_size=N + 2)))
    m = JointState(name=list(names))
    m.position, m.velocity = draw(lengths(len(names))), draw(lengths(len(names)))
    m.effort = draw(st.lists(value, max_size=N))
    return m


def _set_xyz(obj: object, v: list[float]) -> None:
    obj.x, obj.y, obj.z = v


def _quat(draw: st.DrawFn, valid: bool = False) -> list[float]:
    q = draw(st.one_of(st.just([0.0, 0.0, 0.0, 1.0]), vec(4)))
    if (valid or draw(st.booleans())) and all(np.isfinite(q)) and np.linalg.norm(q) > 1e-3:
        q = list(np.asarray(q) / np.linalg.norm(q))  # often a valid unit quaternion
    return q


def valid_vec(draw: st.DrawFn, valid: bool) -> list[float]:
    return draw(st.lists(sane, min_size=3, max_size=3) if valid else vec(3))


@st.composite
def odometries(draw: st.DrawFn) -> Odometry:
    valid = draw(often)
    m = Odometry()
    m.header.frame_id = draw(st.sampled_from(["world", "", "odom"]))
    m.child_frame_id = draw(st.sampled_from(["base_link", "", "x"]))
    _set_xyz(m.pose.pose.position, valid_vec(draw, valid))
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = _quat(draw, valid)
    _set_xyz(m.twist.twist.linear, valid_vec(draw, valid))
    _set_xyz(m.twist.twist.angular, valid_vec(draw, valid))
    return m


@st.composite
def references(draw: st.DrawFn) -> MultiDOFJointTrajectory:
    valid = draw(often)
    m = MultiDOFJointTrajectory(joint_names=draw(st.lists(st.sampled_from(
        ["ee_output", "", "other"]), max_size=2)))
    for _ in range(draw(st.integers(1 if valid else 0, 2))):
        p = MultiDOFJointTrajectoryPoint()
        for field in ("transforms", "velocities", "accelerations"):
            items = []
            for _ in range(draw(st.integers(1 if valid else 0, 2))):
                if field == "transforms":
                    t = Transform()
                    _set_xyz(t.translation, valid_vec(draw, valid))
                    t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = _quat(draw, valid)
                else:
                    t = Twist()
                    _set_xyz(t.linear, valid_vec(draw, valid))
                    _set_xyz(t.angular, valid_vec(draw, valid))
                items.append(t)
            setattr(p, field, items)
        m.points.append(p)
    return m


@st.composite
def poses(draw: st.DrawFn) -> PoseStamped:
    m = PoseStamped()
    _set_xyz(m.pose.position, draw(vec(3)))
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = _quat(draw)
    return m


@st.composite
def commands(draw: st.DrawFn) -> Float64MultiArray:
    m = Float64MultiArray(data=draw(lengths(N)))
    label = draw(st.one_of(st.just(""), st.text(max_size=12), st.just("effort;stamp=12"),
                           st.just("effort;stamp=x")))
    m.layout.dim = [MultiArrayDimension(label=label, size=len(m.data), stride=len(m.data))]
    return m


def convert(fn, *args):
    """Call a conversion: its result, or None after an InputError naming its topic."""
    try:
        return fn(*args)
    except InputError as err:
        assert_named(err, args[-1])
        return None


@fuzz_budget(full=300, fast=75)
def test_fuzzed_inputs_to_the_law(examples: int) -> None:
    """Fuzzed inputs never make the law raise or publish a non-finite or unbounded torque.

    The strategies must also reach the law (every input valid) in some cases, else the check
    of the law would pass without running: counted here, in this test, whatever runs before.
    """
    before = CASES["law"]
    settings(FUZZ, max_examples=examples)(
        given(js=joint_states(), odom=odometries(), ref=references())(check_inputs_to_the_law))()
    print("fuzzed inputs: " + ", ".join(f"{k} {v}" for k, v in CASES.items()))
    assert CASES["law"] > before, "no fuzzed case reached the law"


def check_inputs_to_the_law(js: JointState, odom: Odometry,
                            ref: MultiDOFJointTrajectory) -> None:
    """One fuzzed state and reference, converted and (when all convert) into the law."""
    CASES["joint_state"] += 1
    CASES["odometry"] += 1
    CASES["reference"] += 1
    arm = convert(parse_joint_state, js, INDEX, "/joint_states")
    if arm is not None:
        assert all(a.shape == (N,) and np.isfinite(a).all() for a in arm)
    try:  # as the controller node's odometry callback: pose -> base coordinates and rates
        g_s0, V_b = parse_odom(odom, "/base/odom")
        theta = sm.base_coordinates_from_pose(ROBOT, g_s0)
        base = theta, sm.base_rates_from_body_twist(ROBOT, theta, V_b)
    except InputError as err:
        assert_named(err, "/base/odom")
        base = None
    except sm.SingularBaseError:  # the controller node catches it too (base angles singular)
        base = None
    # Finite but huge odometry (1e308) may overflow to non-finite base rates here: the node
    # passes them on, and the law must answer them with a fault and zero torque (checked below).
    reference = convert(parse_reference, ref, "/ee/reference")
    if reference is not None:
        assert all(np.isfinite(a).all()
                   for a in (reference.pose, reference.twist, reference.accel))
    if arm is None or base is None or reference is None:
        return
    CASES["law"] += 1
    ctrl = SCEN.make_controller()
    phi = np.concatenate([base[0], arm[0]])
    dphi = np.concatenate([base[1], arm[1]])
    tau, info = ctrl.step(phi, dphi, reference)  # a LinAlgError here is a defect: a fault
    assert tau.shape == (N,) and np.isfinite(tau).all(), (tau, info.get("fault"))
    assert (np.abs(tau) <= ROBOT.effort_limits + 1e-9).all(), (tau, ROBOT.effort_limits)
    CASES["accepted"] += 1


@fuzz_budget(full=300, fast=75)
def test_fuzzed_pose_and_command(examples: int) -> None:
    settings(FUZZ, max_examples=examples)(
        given(pose=poses(), cmd=commands())(check_pose_and_command))()


def check_pose_and_command(pose: PoseStamped, cmd: Float64MultiArray) -> None:
    """One fuzzed goal pose and torque command through their conversions."""
    CASES["pose"] += 1
    CASES["command"] += 1
    g = convert(pose_from_msg, pose.pose, "/ee/goal")
    if g is not None:
        assert g.shape == (4, 4) and np.isfinite(g).all()
        assert np.allclose(g[:3, :3] @ g[:3, :3].T, np.eye(3), atol=1e-6)
    parsed = convert(parse_command, cmd, N, "/effort_controller/commands")
    if parsed is not None:
        assert parsed[0].shape == (N,) and np.isfinite(parsed[0]).all()
        assert parsed[1] is None or isinstance(parsed[1], int)


@pytest.mark.parametrize("safety", ["on", "off"])
def test_law_on_huge_finite_joint_velocity(safety: str) -> None:
    """A finite but huge joint velocity gives a fault and zero torque, not a LinAlgError.

    Found by the fuzzer: a finite but huge joint velocity (1e200 rad/s passes
    parse_joint_state) made the compiled law raise LinAlgError; now a fault, zero torque.
    """
    dphi = np.zeros(6 + N)
    dphi[8] = 1e200
    tau, info = SCEN.make_controller(safety=safety).step(
        np.zeros(6 + N), dphi, Reference(np.eye(4), np.zeros(6), np.zeros(6)))
    assert np.isfinite(tau).all() and not tau.any() and info["fault"]
