"""
Rebuild a run's arrays from a recorded bag alone: states, torques, output and reference.

Samples are joined on the stamp of the state they belong to (lockstep runs stamp the state,
the reference, ``/ee/pose`` and the telemetry ``t`` with ``t_k``; commands carry it in their
layout label); a stamp seen twice (a state re-sent by the simulator) is kept once. The output
twist is recomputed from the recorded joint states and odometry with the robot model.
"""

from __future__ import annotations

import os

import numpy as np

from ..bag.reader import read_bag
from ..core.base_state import base_coordinates_from_pose, base_rates_from_body_twist
from ..core.control import TELEMETRY_FIELDS
from ..core.errors import SpacemanipError
from ..core.kinematics import Kinematics
from ..core.lie import rot_from_quat
from ..core.robot import RobotModel, load_robot
from ..nodes.convert import parse_command
from .run_data import RunData

TOPICS = ("/joint_states", "/base/odom", "/ee/reference", "/effort_controller/commands",
          "/controller/telemetry")


def _first_by_stamp(stamps_ns: np.ndarray) -> dict:
    """Return ``{stamp: first index}``."""
    out: dict = {}
    for i, s in enumerate(stamps_ns.tolist()):
        out.setdefault(int(s), i)
    return out


def _ns(stamp_s: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(stamp_s) * 1e9).astype(np.int64)


def _pose(position: np.ndarray, orientation: np.ndarray) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3] = rot_from_quat(orientation / np.linalg.norm(orientation))
    g[:3, 3] = position
    return g


def states_from_bag(bag: dict, robot: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return ``(stamps_ns (K,), phi (K, n_dof), dphi (K, n_dof))`` from joint states + odometry.

    :raises SpacemanipError: If a topic is missing or a joint of the model is not recorded.
    """
    for topic in ("/joint_states", "/base/odom"):
        if topic not in bag or len(bag[topic]) == 0:
            raise SpacemanipError(f"bag has no messages on {topic}")
    js, od = bag["/joint_states"], bag["/base/odom"]
    missing = [n for n in robot.arm_joint_names if n not in js.names]
    if missing:
        raise SpacemanipError(f"/joint_states: joints {missing} of the model are not recorded")
    cols = [js.names.index(n) for n in robot.arm_joint_names]
    js_at, od_at = _first_by_stamp(_ns(js.stamp)), _first_by_stamp(_ns(od.stamp))
    stamps = sorted(set(js_at) & set(od_at))
    K, n = len(stamps), robot.n_dof
    phi, dphi = np.empty((K, n)), np.empty((K, n))
    theta = None
    for k, s in enumerate(stamps):
        i, j = js_at[s], od_at[s]
        g = _pose(od["position"][j], od["orientation"][j])
        theta = base_coordinates_from_pose(robot, g, theta_hint=theta)
        V_b = np.concatenate([od["linear"][j], od["angular"][j]])
        phi[k, :6], phi[k, 6:] = theta, js["position"][i, cols]
        dphi[k, :6] = base_rates_from_body_twist(robot, theta, V_b)
        dphi[k, 6:] = js["velocity"][i, cols]
    return np.array(stamps, dtype=np.int64), phi, dphi


def run_from_bag(bag_dir: str | os.PathLike, name: str = "",
                 robot: RobotModel | None = None) -> RunData:
    """
    Return the :class:`RunData` of a recorded run (for the report), from the bag alone.

    :param robot: The controller's model (kinematics only); None → the paper's robot.
    """
    robot = robot if robot is not None else load_robot()
    bag = read_bag(bag_dir, topics=TOPICS, keep_messages=True)
    for topic in TOPICS[2:]:
        if topic not in bag or len(bag[topic]) == 0:
            raise SpacemanipError(f"{bag_dir}: no messages on {topic}")
    stamps, phi, dphi = states_from_bag(bag, robot)
    ref, tel, cmd = bag["/ee/reference"], bag["/controller/telemetry"], bag[
        "/effort_controller/commands"]
    ref_at = _first_by_stamp(_ns(ref.stamp))
    tel_stamps = _ns(tel.column("t"))
    tel_at = _first_by_stamp(tel_stamps)
    cmd_at: dict = {}
    for msg in cmd.messages:
        tau, s = parse_command(msg, robot.n_arm, "/effort_controller/commands")
        if s is not None:
            cmd_at.setdefault(int(s), tau)
    keep = [k for k, s in enumerate(stamps) if s in ref_at and s in tel_at and s in cmd_at]
    if not keep:
        raise SpacemanipError(f"{bag_dir}: no stamp has state, reference, command and telemetry")
    K = len(keep)
    ee_pose, ee_twist = np.empty((K, 4, 4)), np.empty((K, 6))
    ref_pose, ref_twist = np.empty((K, 4, 4)), np.empty((K, 6))
    tau = np.empty((K, robot.n_arm))
    telemetry = {f: np.empty(K) for f in TELEMETRY_FIELDS}
    for out_k, k in enumerate(keep):
        s = int(stamps[k])
        kin = Kinematics(robot, phi[k])
        ee_pose[out_k], ee_twist[out_k] = kin.g_out, kin.J_out @ dphi[k]
        r = ref_at[s]
        ref_pose[out_k] = _pose(ref["position"][r], ref["orientation"][r])
        ref_twist[out_k] = np.concatenate([ref["linear"][r], ref["angular"][r]])
        tau[out_k] = cmd_at[s]
        row = tel_at[s]
        for f in TELEMETRY_FIELDS:
            telemetry[f][out_k] = tel.column(f)[row]
    t = (stamps[keep] - stamps[keep][0]) * 1e-9
    return RunData(name or os.path.basename(os.path.normpath(bag_dir)), t, tau, ee_pose,
                   ee_twist, ref_pose, ref_twist, telemetry, None, "", f"bag {bag_dir}",
                   robot.arm_joint_names)
