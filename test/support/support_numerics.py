"""
Numerical helpers of the formula tests: central differences, relative closeness, random states.

Also :func:`fuzz_budget`, the hypothesis example budget of a fuzz test (fast and ``slow``).
"""

from __future__ import annotations

import numpy as np
import pytest


def central_difference(f, x: np.ndarray, direction: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Return ``(f(x + h d) - f(x - h d)) / 2h``: the derivative of ``f`` along ``d``."""
    return (np.asarray(f(x + h * direction)) - np.asarray(f(x - h * direction))) / (2.0 * h)


def richardson(f, x: np.ndarray, direction: np.ndarray, h: float = 1e-4) -> np.ndarray:
    """Central difference with one Richardson step: error O(h^4) instead of O(h^2)."""
    half, full = (central_difference(f, x, direction, s) for s in (h / 2, h))
    return (4.0 * half - full) / 3.0


def assert_close_rel(actual: np.ndarray, expected: np.ndarray, rel: float, what: str,
                     scale: float = 0.0) -> None:
    """Assert ``max |actual - expected| <= rel * max(max |expected|, scale)``."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    scale = max(float(np.abs(expected).max()), scale, 1e-12)
    err = float(np.abs(actual - expected).max())
    assert err <= rel * scale, f"{what}: max error {err:.3e} > {rel:.1e} x scale {scale:.3e}"


def random_state(robot, seed: int, spread: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """Return a random (phi, dphi) away from the Euler singularity of the base."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-spread, spread, robot.n_dof)
    phi[:3] = rng.uniform(-1.0, 1.0, 3)
    dphi = rng.normal(0.0, 0.5, robot.n_dof)
    return phi, dphi


def fuzz_budget(full: int, fast: int) -> pytest.MarkDecorator:
    """
    Parametrize a fuzz test by its hypothesis example budget, passed as ``examples``.

    ``fast`` examples run in the fast subset (``-m "not slow"``), the ``full`` count is marked
    ``slow`` (the default suite runs both). The property checked is the same, on fewer random
    cases.
    """
    return pytest.mark.parametrize("examples", [
        pytest.param(fast, id=f"{fast}_examples"),
        pytest.param(full, id=f"{full}_examples", marks=pytest.mark.slow)])

