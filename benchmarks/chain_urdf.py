"""
Generated test/benchmark robots: the paper's base carrying an N-revolute serial chain.

Joint axes alternate z, y, x; link masses, lengths and inertias vary along the chain (so no
two bodies are alike), every joint origin carries a small rotation, the last link has a
fixed-joint flange (merged into the last body) and a rotated, massless output frame
``ee_output``.
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from spacemanip_ros.core.robot import RobotModel, load_robot

_AXES = ("0 0 1", "0 1 0", "1 0 0")


def _inertial(mass: float, size: np.ndarray) -> str:
    """Return an ``<inertial>`` block of a solid box (eq. 129)."""
    x, y, z = size
    ixx, iyy, izz = (mass / 12.0 * (y * y + z * z), mass / 12.0 * (x * x + z * z),
                     mass / 12.0 * (x * x + y * y))
    return (f'<inertial><origin xyz="{x / 4:.6f} 0 0" rpy="0 0 0"/><mass value="{mass:.6f}"/>'
            f'<inertia ixx="{ixx:.9f}" ixy="0" ixz="0" iyy="{iyy:.9f}" iyz="0" izz="{izz:.9f}"/>'
            f'</inertial><visual><geometry><box size="{x:.6f} {y:.6f} {z:.6f}"/></geometry>'
            '</visual>')


def chain_urdf(n_arm: int) -> str:
    """
    Return the URDF text of the paper's base (200 kg, 1 m cube) with ``n_arm`` revolute joints.

    :param n_arm: Number of arm joints, at least 1.
    """
    if n_arm < 1:
        raise ValueError(f"n_arm must be at least 1, got {n_arm}")
    parts = ['<?xml version="1.0"?>', f'<robot name="chain_{n_arm}">',
             f'<link name="base_link">{_inertial(200.0, np.array([1.0, 1.0, 1.0]))}</link>']
    parent, length = "base_link", 0.5
    for i in range(n_arm):
        child = f"link{i + 1}"
        mass = 0.5 + 2.0 * (i % 5) / 4.0 + 0.1 * i
        size = np.array([0.3 + 0.05 * (i % 3), 0.08 + 0.01 * (i % 2), 0.06 + 0.01 * (i % 4)])
        parts.append(
            f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{length:.6f} {0.02 * (i % 3):.6f} 0.01" '
            f'rpy="{0.05 * (i % 2):.3f} {-0.04 * (i % 3):.3f} 0.03"/>'
            f'<axis xyz="{_AXES[i % 3]}"/><limit lower="-3.14" upper="3.14" effort="50" '
            'velocity="5"/></joint>')
        parts.append(f'<link name="{child}">{_inertial(mass, size)}</link>')
        parent, length = child, float(size[0])
    parts.append(f'<joint name="flange_mount" type="fixed"><parent link="{parent}"/>'
                 f'<child link="flange"/><origin xyz="{length:.6f} 0 0" rpy="0 0 0"/></joint>')
    parts.append(f'<link name="flange">{_inertial(0.3, np.array([0.05, 0.1, 0.1]))}</link>')
    parts.append('<joint name="output_mount" type="fixed"><parent link="flange"/>'
                 '<child link="ee_output"/><origin xyz="0.05 0 0" rpy="0.3 -0.2 0.1"/></joint>')
    parts.append('<link name="ee_output"/>')
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def write_chain_urdf(path: str, n_arm: int) -> str:
    """Write :func:`chain_urdf` to ``path`` and return ``path``."""
    with open(path, "w", encoding="utf-8") as f:
        f.write(chain_urdf(n_arm))
    return path


def load_chain(directory: str, n_arm: int) -> RobotModel:
    """Write the ``n_arm`` chain's URDF under ``directory`` and load it with :func:`load_robot`."""
    return load_robot(urdf_path=write_chain_urdf(os.path.join(directory, f"chain_{n_arm}.urdf"),
                                                 n_arm))
