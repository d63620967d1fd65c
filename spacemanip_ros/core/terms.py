"""
What both dynamics routes share: the control terms' result type and the name of the route.

The paper's route (:class:`~spacemanip_ros.core.paper.PaperModel`, ``dM/dphi`` tensors) and the
fast route (:class:`~spacemanip_ros.core.fast.FastModel`, CRBA + RNEA, on the ``numba`` or
``numpy`` backend) compute the same quantities behind one interface
(:mod:`~spacemanip_ros.core.model`); neither imports the other's types. The choice is called
``dynamics`` everywhere: :class:`~spacemanip_ros.core.plant.Plant`, the controller, the
scenario keys ``plant.dynamics`` and ``controller.dynamics`` and the nodes' parameter.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

import numpy as np

#: Values of ``dynamics``: ``"fast"`` is the fast route on its best backend (``"numba"`` where
#: numba imports, else ``"numpy"``); ``"numba"``/``"numpy"`` force a backend of the fast route.
DYNAMICS = ("fast", "paper", "numba", "numpy")


def resolve_dynamics(dynamics: str, allowed: tuple[str, ...] = DYNAMICS) -> str:
    """
    Return the concrete route of ``dynamics``: ``"paper"``, ``"numba"`` or ``"numpy"``.

    :raises ValueError: If ``dynamics`` is not one of ``allowed``.
    """
    if dynamics not in allowed:
        raise ValueError(f"unknown dynamics '{dynamics}' (use one of {', '.join(allowed)})")
    if dynamics == "fast":
        return "numba" if importlib.util.find_spec("numba") is not None else "numpy"
    return dynamics


@dataclass(frozen=True)
class ControlTerms:
    """
    What the feedback linearization (eq. 95) needs at one state, from either route.

    ``M`` (n, n) reduced inertia (84); ``h`` (n,) = ``C dq + E`` (83); ``J_star`` (6, n) (90);
    ``out_bias`` (6,) = 𝕁* dq + 𝕁_o B + J_o 𝔹 (91); ``V_out`` (6,) output body twist (89);
    ``g_out`` (4, 4) output pose (14); ``dphi`` (n_dof,) full velocity on the level set (68).
    """

    M: np.ndarray
    h: np.ndarray
    J_star: np.ndarray
    out_bias: np.ndarray
    V_out: np.ndarray
    g_out: np.ndarray
    dphi: np.ndarray
