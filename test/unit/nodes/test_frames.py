"""
The TF tree against the model's product of exponentials; the frame prefix of a namespace.

Odometry from another stack is refused unless it is in the world frame with the twist in the
robot's base frame (REP 105), as README "Safety" promises.

The TF tree is built robot_state_publisher's way (URDF joint origins then the joint motion), the
product of exponentials is ``link_poses``: two independent computations of every link's world
pose.
"""

from __future__ import annotations

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.lie import rot_from_quat
from spacemanip_ros.nodes.convert import InputError, odom_msg, parse_odom
from spacemanip_ros.nodes.frames import TfTree, namespace_prefix


def _matrix(t) -> np.ndarray:
    g = np.eye(4)
    r, p = t.transform.rotation, t.transform.translation
    g[:3, :3] = rot_from_quat(np.array([r.x, r.y, r.z, r.w]))
    g[:3, 3] = [p.x, p.y, p.z]
    return g


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tf_chain_equals_link_poses(seed: int) -> None:
    robot = sm.load_robot(masses="table3")
    tree = TfTree(robot, "robot1/", "world")
    phi = np.random.default_rng(seed).normal(size=robot.n_dof)
    edges = {t.child_frame_id: (t.header.frame_id, _matrix(t))
             for t in tree.dynamic(sm.base_pose(robot, phi[:6]), phi[6:], 123) + tree.static(0)}
    assert all(t.header.stamp.nanosec == 123 for t in tree.dynamic(np.eye(4), phi[6:], 123))
    assert set(edges) == {"robot1/" + n for n in robot.links}
    poses = sm.link_poses(robot, phi)
    for link, g_ref in poses.items():
        child, g = "robot1/" + link, np.eye(4)
        while child != "world":
            child, g_pc = edges[child]
            g = g_pc @ g
        assert np.abs(g - g_ref).max() < 1e-12, link
    fixed = {t.child_frame_id for t in tree.static(0)}
    assert "robot1/ee_output" in fixed and "robot1/link2" not in fixed


def test_namespace_prefix() -> None:
    assert namespace_prefix("/") == "" and namespace_prefix("/robot1") == "robot1/"
    assert namespace_prefix("/fleet/robot2") == "fleet/robot2/"


@pytest.mark.parametrize("frame, child, prefix", [
    ("world", "base_link", ""), ("", "base_link", ""),  # an empty header frame counts as world
    ("world", "robot1/base_link", "robot1/"), ("world", "base_link", "robot1/"),
])
def test_odometry_in_the_expected_frames_accepted(frame: str, child: str, prefix: str) -> None:
    g = np.eye(4)
    g[:3, 3] = [0.1, 0.2, 0.3]
    msg = odom_msg(g, np.arange(6.0), 0, frame, child)
    g_s0, V_b = parse_odom(msg, "/robot1/base/odom", "world", "base_link", prefix)
    np.testing.assert_allclose(g_s0, g)
    np.testing.assert_allclose(V_b, np.arange(6.0))


@pytest.mark.parametrize("frame, child, prefix, words", [
    ("odom", "base_link", "", ["field header.frame_id is 'odom', expected 'world'"]),
    ("world", "base_footprint", "", ["field child_frame_id is 'base_footprint', expected "
                                     "'base_link'"]),
    ("world", "", "", ["field child_frame_id is '', expected 'base_link'"]),
    ("world", "robot2/base_link", "robot1/", ["field child_frame_id is 'robot2/base_link', "
                                              "expected 'robot1/base_link' or 'base_link'"]),
    ("robot1/world", "robot1/base_link", "robot1/", ["field header.frame_id is "
                                                     "'robot1/world', expected 'world'"]),
])
def test_odometry_in_other_frames_refused(frame: str, child: str, prefix: str,
                                          words: list[str]) -> None:
    msg = odom_msg(np.eye(4), np.zeros(6), 0, frame, child)
    with pytest.raises(InputError) as err:
        parse_odom(msg, "/robot1/base/odom", "world", "base_link", prefix)
    assert str(err.value).startswith("/robot1/base/odom: ")
    for w in words:
        assert w in str(err.value)
