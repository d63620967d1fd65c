"""
A Pinocchio-based reference of the controller step: the same law on terms from Pinocchio.

:class:`PinocchioTerms` computes the feedback linearization's terms
(:class:`~spacemanip_ros.core.terms.ControlTerms`) from Pinocchio's rigid-body quantities of
the same URDF (the base as six explicit joints in the paper's order,
``test/support/support_robots.py: pinocchio_model``): the full mass matrix (CRBA), the Coriolis
matrix with ``dM/dt = C + C^T``, the base's spatial (``WORLD``) Jacobian and the output frame's
body (``LOCAL``) Jacobian with their time derivatives; the momentum reduction (eqs. 65, 68–73,
84–92) is then numpy on those, as the paper writes it. No code of the package's dynamics routes
is used, so it is an independent check of both
(``test/unit/core/test_pinocchio_controller.py``).

:class:`PinocchioController` is :class:`~spacemanip_ros.core.control.WorkspaceController` with
these terms and the package's numpy law (:func:`~spacemanip_ros.core.control.control_law`):
the reference step that ``benchmarks/bench_controller.py`` times the package's step against.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "test", "support"))

from support_robots import pinocchio_model

from spacemanip_ros.core.control import WorkspaceController
from spacemanip_ros.core.errors import SingularBaseError
from spacemanip_ros.core.kinematics import BASE_SINGULARITY_COS
from spacemanip_ros.core.robot import RobotModel
from spacemanip_ros.core.terms import ControlTerms

#: Pinocchio's joint index of the base body (the last of the six base joints).
BASE_JOINT = 6


class PinocchioTerms:
    """
    The controller's terms of one robot from Pinocchio (a Model/Data pair: one per thread).

    The robot of its URDF file (``robot.urdf_path``, so no mass overrides) plus the arm
    joints' armature (``model.armature``). Provides the two methods of the dynamics interface
    (:class:`~spacemanip_ros.core.model.DynamicsModel`) the controller's step calls with the
    measured momentum: :meth:`control_terms_measured` and :meth:`output_jacobian`.
    """

    dynamics = "pinocchio"

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = pinocchio_model(robot)
        self.model.armature[6:] = robot.joint_armature
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(robot.output_frame)
        self._rot = int(robot.base_rot_index)
        self._lower = np.tril_indices(self.model.nv, -1)

    def output_jacobian(self, phi: np.ndarray) -> np.ndarray:
        """Return the output frame's body Jacobian ``J_N^b`` (eq. 27), shape (6, n)."""
        return pin.computeFrameJacobian(self.model, self.data, phi, self.frame, pin.LOCAL)

    def control_terms_measured(self, phi: np.ndarray,
                               dphi: np.ndarray) -> tuple[np.ndarray, ControlTerms]:
        """
        Return ``(mu, terms)`` at a measured state: eqs. (65), (68)–(73), (84)–(92).

        ``mu = (bar J_0^s)^-T [H_o H_om] dphi`` (65), ``S``, ``B`` (69–70) and their time
        derivatives (72–73) with ``dH/dt`` the first six rows of ``C + C^T`` and ``d/dt
        bar J_0^s`` Pinocchio's ``WORLD`` Jacobian time variation of the base body; the
        reduced ``M`` (84), ``h = C dq + E`` (85–86), ``J*`` (90), 𝕁* (92), ``V_out`` (89) and
        ``out_bias`` (91) from the output frame's ``LOCAL`` Jacobian and its time variation.
        ``dphi`` lies on its own level set, so it is the terms' ``dphi`` (68).

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        if abs(np.cos(phi[self._rot])) < BASE_SINGULARITY_COS:
            raise SingularBaseError(float(phi[self._rot]))
        model, data, fid = self.model, self.data, self.frame
        M_bar = pin.crba(model, data, phi)
        M_bar[self._lower] = M_bar.T[self._lower]  # crba fills the upper triangle
        C_bar = pin.computeCoriolisMatrix(model, data, phi, dphi)
        pin.computeJointJacobiansTimeVariation(model, data, phi, dphi)
        J0 = pin.getJointJacobian(model, data, BASE_JOINT, pin.WORLD)[:, :6]
        J0d = pin.getJointJacobianTimeVariation(model, data, BASE_JOINT, pin.WORLD)[:, :6]
        J_out = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        Jd_out = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL)
        g_out = pin.updateFramePlacement(model, data, fid).homogeneous
        H_o, H_om, H_m = M_bar[:6, :6], M_bar[:6, 6:], M_bar[6:, 6:]
        P_bar = M_bar[:6] @ dphi  # eq. (64)
        mu = np.linalg.solve(J0.T, P_bar)  # eq. (65)
        dq = dphi[6:]
        H_o_inv = np.linalg.inv(H_o)  # 6x6 SPD, four products below
        S = H_o_inv @ H_om  # eq. (69)
        B = H_o_inv @ P_bar  # eq. (70), (bar J_0^s)^T mu = P_bar
        Md = C_bar[:6] + C_bar[:, :6].T  # the first six rows of dM/dt = C + C^T
        Hd_o, Hd_om = Md[:, :6], Md[:, 6:]
        Sd = H_o_inv @ (Hd_om - Hd_o @ S)  # eq. (72)
        Bd = H_o_inv @ (J0d.T @ mu - Hd_o @ B)  # eq. (73)
        C_mo, C_m = C_bar[6:, :6], C_bar[6:, 6:]
        C = C_m - H_om.T @ Sd - C_mo @ S  # eq. (85)
        E = H_om.T @ Bd + C_mo @ B  # eq. (86)
        J_o, J_m = J_out[:, :6], J_out[:, 6:]
        Jd_o, Jd_m = Jd_out[:, :6], Jd_out[:, 6:]
        Jd_star = Jd_m - Jd_o @ S - J_o @ Sd  # eq. (92)
        J_star = J_m - J_o @ S  # eq. (90)
        terms = ControlTerms(M=H_m - H_om.T @ S,  # eq. (84)
                             h=C @ dq + E, J_star=J_star,
                             out_bias=Jd_star @ dq + Jd_o @ B + J_o @ Bd,  # eq. (91)
                             V_out=J_star @ dq + J_o @ B,  # eq. (89)
                             g_out=g_out, dphi=dphi.copy())
        return mu, terms


class PinocchioController(WorkspaceController):
    """
    :class:`~spacemanip_ros.core.control.WorkspaceController` on :class:`PinocchioTerms`.

    The same step (guards, posture task, observer, integral, saturation, telemetry) and the
    package's numpy law :func:`~spacemanip_ros.core.control.control_law` (the ``"numpy"``
    route's), with every dynamic term from Pinocchio. The momentum is always the measured
    one (no ``momentum`` argument).
    """

    def __init__(self, robot: RobotModel, kp: float | np.ndarray, kd: float | np.ndarray,
                 ki: float | np.ndarray, **kwargs: object) -> None:
        super().__init__(robot, kp, kd, ki, dynamics="numpy", **kwargs)
        self.model = PinocchioTerms(robot)
        self.dynamics = self.model.dynamics
