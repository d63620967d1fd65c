"""
What both dynamics routes share: the result type of the control terms and the one name for the
choice of route.

The paper's route (:mod:`~spacemanip_ros.core.dynamics`, :mod:`~spacemanip_ros.core.reduction`,
``dM/dphi`` tensors) and the fast route (:mod:`~spacemanip_ros.core.fast`, CRBA + RNEA, on the
``numba`` or ``numpy`` backend) compute the same quantities; neither imports the other's types.
The choice is called ``dynamics`` everywhere: :class:`~spacemanip_ros.core.plant.Plant`,
:class:`~spacemanip_ros.core.fast.FastModel`, the controller, the scenario key and the
controller node's parameter.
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
