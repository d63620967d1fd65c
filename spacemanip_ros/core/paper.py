"""
The paper's route behind the one dynamics interface (:mod:`~spacemanip_ros.core.model`).

:class:`PaperModel` answers the same calls as :class:`~spacemanip_ros.core.fast.FastModel`
with the paper's own construction: stacked body Jacobians and the ``dM/dphi`` tensor
(:mod:`~spacemanip_ros.core.dynamics`, eqs. 28–54), the momentum through the base Jacobian
inverse (:mod:`~spacemanip_ros.core.momentum`, eq. 65) and the level-set reduction
(:mod:`~spacemanip_ros.core.reduction`, eqs. 66–94). It is the slow, literal reference the fast
route is tested against; it holds no work arrays, so one instance may be shared.
"""

from __future__ import annotations

import numpy as np

from .dynamics import Dynamics, mass_matrix
from .dynamics import forward_dynamics as paper_forward_dynamics
from .kinematics import Kinematics
from .momentum import spatial_momentum
from .reduction import control_terms_paper, momentum_map
from .robot import RobotModel
from .terms import ControlTerms


class PaperModel:
    """
    The paper's dynamic terms of one robot (eqs. 27–94), one method per quantity.

    :param robot: The robot model (serial chain on a free-floating base).
    """

    #: The route's name, the value of ``dynamics`` that selects it.
    dynamics = "paper"

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot

    def mass_matrix(self, phi: np.ndarray) -> np.ndarray:
        """Return ``bar M(phi) = J^T D J`` (eqs. 34–39) plus the armature, shape (n, n)."""
        return mass_matrix(self.robot, phi)

    def bias(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``bar C(phi, dphi) dphi`` (eq. 48) from the ``dM/dphi`` tensor, shape (n,)."""
        return Dynamics(self.robot, phi).bias(np.asarray(dphi, dtype=float))

    def output_jacobian(self, phi: np.ndarray) -> np.ndarray:
        """Return the output frame's body Jacobian ``J_N^b`` (eq. 27), shape (6, n)."""
        return Kinematics(self.robot, phi).J_out

    def momentum(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """
        Return the total spatial momentum ``[linear; angular about the origin]``, eq. (65).

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        return spatial_momentum(self.robot, phi, dphi)

    def momentum_map(self, phi: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return ``S`` (eq. 69) and ``B`` (eq. 70); on the level set ``dtheta = B - S dq`` (68).

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        kin = Kinematics(self.robot, phi)
        return momentum_map(kin, mass_matrix(self.robot, phi, kin), np.asarray(mu, dtype=float))

    def forward_dynamics(self, phi: np.ndarray, dphi: np.ndarray,
                         tau_arm: np.ndarray) -> np.ndarray:
        """Return ``ddphi`` of eq. (51) with ``tau = [0; tau_m]``, shape (n,)."""
        return paper_forward_dynamics(self.robot, phi, dphi, tau_arm)

    def control_terms(self, phi: np.ndarray, dq: np.ndarray, mu: np.ndarray) -> ControlTerms:
        """
        Return :class:`~spacemanip_ros.core.terms.ControlTerms` (eqs. 68, 83–91).

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        return control_terms_paper(self.robot, phi, dq, mu)

    def control_terms_measured(self, phi: np.ndarray,
                               dphi: np.ndarray) -> tuple[np.ndarray, ControlTerms]:
        """
        Return ``(mu, terms)`` for a measured state.

        ``mu`` is its momentum (eq. 65) and ``terms`` the control terms on its level set (on
        which ``dphi`` lies by construction).

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        mu = self.momentum(phi, dphi)
        return mu, self.control_terms(phi, np.asarray(dphi, dtype=float)[6:], mu)
