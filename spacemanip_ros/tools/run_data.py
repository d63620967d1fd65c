"""
What the section-10 report needs from one run, whatever its source (offline or a bag).

Its own module so that the report (:mod:`~spacemanip_ros.tools.report`) and the bag reader
(:mod:`~spacemanip_ros.tools.bag_run`) both import it without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.closed_loop import ClosedLoopResult
from ..core.lie import log_so3


@dataclass
class RunData:
    """What the report needs from one run, whatever its source."""

    name: str
    t: np.ndarray  # (K,)
    tau: np.ndarray  # (K, n_arm) applied
    ee_pose: np.ndarray  # (K, 4, 4)
    ee_twist: np.ndarray  # (K, 6) body
    ref_pose: np.ndarray  # (K, 4, 4)
    ref_twist: np.ndarray  # (K, 6) body
    telemetry: dict  # name -> (K,)
    tau_demand: np.ndarray | None = None  # (K, n_arm) before saturation, if known
    stopped: str = ""
    source: str = "offline"
    joint_names: tuple = field(default_factory=tuple)

    @classmethod
    def from_result(cls, res: ClosedLoopResult, names: tuple = ()) -> RunData:
        """Wrap an offline closed-loop result."""
        return cls(res.name, res.t, res.tau, res.ee_pose, res.ee_twist, res.ref_pose,
                   res.ref_twist, res.telemetry, res.tau_demand, res.stopped, "offline", names)

    @property
    def position_error(self) -> np.ndarray:
        """Spatial position error ``p - bar p``, (K, 3) (Figs. 3d, 6b)."""
        return self.ee_pose[:, :3, 3] - self.ref_pose[:, :3, 3]

    @property
    def velocity_error(self) -> np.ndarray:
        """Body velocity error ``V_e^b`` (eq. 104), (K, 6) (Figs. 3b, 4b)."""
        return np.stack([self.telemetry[f"ve_{c}"] for c in
                         ("vx", "vy", "vz", "wx", "wy", "wz")], axis=1)

    @property
    def rotation_error(self) -> np.ndarray:
        """Rotation-vector of ``R_e = bar R^T R`` (body axes), (K, 3) (Fig. 4d)."""
        return np.array([log_so3(gr[:3, :3].T @ g[:3, :3])
                         for g, gr in zip(self.ee_pose, self.ref_pose, strict=True)])

    @property
    def rotation(self) -> np.ndarray:
        """Rotation vector of the output orientation ``R``, (K, 3) (Fig. 4c)."""
        return np.array([log_so3(g[:3, :3]) for g in self.ee_pose])

    @property
    def ref_rotation(self) -> np.ndarray:
        """Rotation vector of the desired orientation, (K, 3)."""
        return np.array([log_so3(g[:3, :3]) for g in self.ref_pose])
