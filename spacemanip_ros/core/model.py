"""
One dynamics interface, two routes: what the plant, the controller and the tools call.

:class:`DynamicsModel` is the protocol; it has two implementations that compute the same
quantities by independent constructions, and that the tests cross-check method by method:

* :class:`~spacemanip_ros.core.paper.PaperModel` (``dynamics="paper"``): the paper's own
  route, stacked body Jacobians and the ``dM/dphi`` tensor (eqs. 28–94);
* :class:`~spacemanip_ros.core.fast.FastModel` (``dynamics="fast"``, ``"numba"`` or
  ``"numpy"``): CRBA + RNEA in the world frame, compiled with numba where it imports.

:func:`dynamics_model` turns the one name of the choice (constructor argument ``dynamics`` of
:class:`~spacemanip_ros.core.plant.Plant` and
:class:`~spacemanip_ros.core.control.WorkspaceController`, scenario key
``controller.dynamics``, node parameter ``dynamics``; values
:data:`~spacemanip_ros.core.terms.DYNAMICS`) into a model. A model may own work arrays
(``FastModel`` does): use one per thread.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .fast import FastModel
from .paper import PaperModel
from .robot import RobotModel
from .terms import DYNAMICS, ControlTerms, resolve_dynamics


@runtime_checkable
class DynamicsModel(Protocol):
    """
    The dynamic terms of one robot at a state, by either route.

    Shapes: ``n`` = ``robot.n_dof`` (6 base coordinates, then the arm), ``phi`` and ``dphi``
    (n,), ``dq`` and ``tau_arm`` (n - 6,), ``mu`` (6,) the total spatial momentum
    ``[linear; angular about the origin]``. ``dynamics`` is the resolved route name
    (``"paper"``, ``"numba"`` or ``"numpy"``).
    """

    robot: RobotModel
    dynamics: str

    def mass_matrix(self, phi: np.ndarray) -> np.ndarray:
        """Return ``bar M(phi)`` (eqs. 34–39) with the arm joints' armature, shape (n, n)."""
        ...

    def bias(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``bar C(phi, dphi) dphi`` (eq. 48), shape (n,)."""
        ...

    def output_jacobian(self, phi: np.ndarray) -> np.ndarray:
        """Return the output frame's body Jacobian ``J_N^b`` (eq. 27), shape (6, n)."""
        ...

    def momentum(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return the total spatial momentum (eq. 65), shape (6,)."""
        ...

    def momentum_map(self, phi: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``S`` (eq. 69) and ``B`` (eq. 70): ``dtheta = B - S dq`` on the level set."""
        ...

    def forward_dynamics(self, phi: np.ndarray, dphi: np.ndarray,
                         tau_arm: np.ndarray) -> np.ndarray:
        """Return ``ddphi`` of eq. (51) with ``tau = [0; tau_arm]``, shape (n,)."""
        ...

    def control_terms(self, phi: np.ndarray, dq: np.ndarray, mu: np.ndarray) -> ControlTerms:
        """Return the terms of the feedback linearization (eqs. 68, 83–91) for momentum ``mu``."""
        ...

    def control_terms_measured(self, phi: np.ndarray,
                               dphi: np.ndarray) -> tuple[np.ndarray, ControlTerms]:
        """Return ``(mu, terms)``: the momentum of a measured state and its control terms."""
        ...


def dynamics_model(robot: RobotModel, dynamics: str = "fast") -> DynamicsModel:
    """
    Return the model of ``robot`` on the route named ``dynamics`` (one of :data:`DYNAMICS`).

    :raises ValueError: If ``dynamics`` is not a route name (the message lists them).
    """
    route = resolve_dynamics(dynamics, DYNAMICS)
    return PaperModel(robot) if route == "paper" else FastModel(robot, route)
