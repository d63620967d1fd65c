"""
The TF tree against the model's product of exponentials; the frame prefix of a namespace.

The TF tree is built robot_state_publisher's way (URDF joint origins then the joint motion), the
product of exponentials is ``link_poses``: two independent computations of every link's world
pose.
"""

from __future__ import annotations

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.lie import rot_from_quat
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
    with open(robot.urdf_path, encoding="utf-8") as f:
        tree = TfTree(robot, f.read(), "robot1/", "world")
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
