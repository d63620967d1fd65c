"""
LAPACK into caller-owned arrays (``core/lapack_numba.py``): numba's ``np.linalg`` bit for bit.

The paper's kernel relies on it to keep the earlier releases' bits while allocating nothing:
``det``, ``solve`` and ``eigh`` must give exactly what numba's ``np.linalg.det``, ``solve`` and
``eigh`` give on the same matrix, raise the same errors, and allocate nothing.
"""

import numpy as np
import pytest

numba = pytest.importorskip("numba")
from spacemanip_ros.core import lapack_numba as K  # noqa: E402 - numba optional


@numba.njit(cache=True)
def _numba_linalg(m, x):
    e, Q = np.linalg.eigh(m)
    return np.linalg.det(m), np.linalg.solve(m, x), e, Q


@numba.njit(cache=True)
def _scratch_linalg(m, x, a, f, i):
    n = m.shape[0]
    d = K.det(m, a, i)
    K.solve(m, x, a, f, i)
    s = f[:n].copy()
    K.eigh(m, a, f, i)
    return d, s, f[n:2 * n].copy(), a.copy()


@numba.njit(cache=True)
def _det_solve_eigh(m, x, a, f, i):
    K.eigh(m, a, f, i)
    K.solve(m, x, a, f, i)
    return K.det(m, a, i)


@pytest.mark.parametrize("n", [3, 6])
def test_det_solve_and_eigh_equal_numba_bit_for_bit(n):
    rng = np.random.default_rng(n)
    ws = K.Workspace(n)
    for trial in range(300):
        A = rng.normal(size=(n, n + 1)) * rng.uniform(0.01, 10.0)
        m = A @ A.T + (trial % 3) * np.eye(n)  # symmetric positive definite, as J* J*^T
        if trial % 5 == 0:
            m = rng.normal(size=(n, n))  # general (det < 0 too): det and solve only
        x = rng.normal(size=n)
        want = _numba_linalg(m, x)
        got = _scratch_linalg(m, x, ws.a, ws.f, ws.i)
        assert got[0] == want[0], trial
        assert np.array_equal(got[1], want[1]), trial
        if trial % 5:
            assert np.array_equal(got[2], want[2]) and np.array_equal(got[3], want[3]), trial


def test_errors_are_numbas():
    ws = K.Workspace(3)
    singular, x = np.ones((3, 3)), np.ones(3)
    assert K.det(singular, ws.a, ws.i) == 0.0 == np.linalg.det(singular)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        K.solve(singular, x, ws.a, ws.f, ws.i)
    bad = np.eye(3)
    bad[1, 2] = np.nan
    with pytest.raises(np.linalg.LinAlgError, match="infs or NaNs"):
        K.eigh(bad, ws.a, ws.f, ws.i)
    with pytest.raises(np.linalg.LinAlgError, match="infs or NaNs"):
        K.solve(np.eye(3), np.array([1.0, np.inf, 0.0]), ws.a, ws.f, ws.i)


def test_a_call_allocates_nothing():
    from numba.core.runtime import _nrt_python as nrt  # noqa: PLC0415 - numba optional
    from numba.core.runtime import rtsys  # noqa: PLC0415

    ws = K.Workspace(6)
    m, x = np.eye(6) * 2.0, np.ones(6)
    was_on = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        _det_solve_eigh(m, x, ws.a, ws.f, ws.i)
        before = rtsys.get_allocation_stats().alloc
        d = _det_solve_eigh(m, x, ws.a, ws.f, ws.i)
        allocated = rtsys.get_allocation_stats().alloc - before
    finally:
        if not was_on:
            nrt.memsys_disable_stats()
    assert d == pytest.approx(64.0)
    assert allocated == 5  # the five array arguments' wrappers, nothing inside


@numba.njit(cache=True)
def _numba_inv(m):
    return np.linalg.inv(m)


@pytest.mark.parametrize("n", [3, 6])
def test_inv_equals_numba_bit_for_bit(n):
    """``inv`` (dgetrf + dgetri into the workspace) is numba's ``np.linalg.inv``, F-ordered."""
    rng = np.random.default_rng(10 + n)
    ws = K.Workspace(n)
    for trial in range(300):
        A = rng.normal(size=(n, n + 1)) * rng.uniform(0.01, 10.0)
        m = A @ A.T + (trial % 3) * np.eye(n)  # as the base's composite inertia I^c_0
        if trial % 4 == 0:
            m = rng.normal(size=(n, n))  # general
        want = _numba_inv(m)
        K.inv(m, ws.a, ws.f, ws.i)
        assert np.array_equal(ws.a, want) and want.flags.f_contiguous, trial
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        K.inv(np.ones((n, n)), ws.a, ws.f, ws.i)
