"""
LAPACK's ``dgetrf``, ``dgetri``, ``dgesv``, ``dsyevd`` from compiled code into caller-owned arrays.

``np.linalg.det``, ``inv``, ``solve``, ``eigh`` in numba copy their operands and allocate pivots
and results on every call, and ``eigh`` also mallocs its workspace. These helpers make the same
LAPACK calls — the same routines (SciPy's ``cython_lapack``, which numba itself calls), the
same Fortran-ordered copies, the same ``lwork`` (queried once, as numba queries it per call),
the same sign and log-sum for the determinant — into a :class:`Workspace`'s three arrays, so
their results are numba's bit for bit (``test/unit/core/test_lapack_numba.py``) and a call
allocates nothing. Errors are numba's: ``LinAlgError`` for a non-finite operand or a singular
``dgesv``, ``ValueError`` when ``dsyevd`` does not converge.

The three arrays (few, since numba boxes each array argument of a call from Python):
``a`` (n, n) Fortran-ordered, the copy LAPACK overwrites (``eigh``: the eigenvectors);
``f`` floats: ``b`` (n, right-hand side, then the solution), ``w`` (n, eigenvalues), work;
``i`` int32: n, 1, info, lwork, liwork, the characters ``"VL"``, pivots (n), iwork.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numba
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

_jit = numba.njit(cache=True, nogil=True)

#: Offsets in the int32 array.
N, ONE, INFO, LWORK, LIWORK, CHARS, PIVOTS = range(7)


def _lapack(name: str, n_args: int) -> types.ExternalFunction:
    """
    Return SciPy's ``cython_lapack`` routine ``name`` (Fortran ABI: every argument a pointer).

    It is called by a symbol registered with LLVM, as numba calls its own helpers, so the
    kernels that call it can be cached (a ctypes pointer would make them uncacheable).
    """
    symbol = f"spacemanip_ros_{name}"
    llvm.add_symbol(symbol, get_cython_function_address("scipy.linalg.cython_lapack", name))
    return types.ExternalFunction(symbol, types.void(*([types.voidptr] * n_args)))


_dgetrf = _lapack("dgetrf", 6)  # m, n, a, lda, ipiv, info
_dgesv = _lapack("dgesv", 8)  # n, nrhs, a, lda, ipiv, b, ldb, info
_dsyevd = _lapack("dsyevd", 11)  # jobz, uplo, n, a, lda, w, work, lwork, iwork, liwork, info
_dgetri = _lapack("dgetri", 7)  # n, a, lda, ipiv, work, lwork, info


class Workspace:
    """The arrays ``a``, ``f``, ``i`` of :func:`det`, :func:`solve`, :func:`eigh` (n x n)."""

    def __init__(self, n: int) -> None:
        self.a = np.zeros((n, n), order="F")
        head = np.zeros(PIVOTS + n, dtype=np.int32)
        head[N], head[ONE] = n, 1
        head[CHARS:CHARS + 1].view(np.uint8)[:2] = (ord("V"), ord("L"))
        sizes = np.zeros(1)
        _query_eigh(self.a, np.zeros(n), sizes, head)  # as numba's helper queries, per call
        lwork, liwork = int(sizes[0]), int(head[LIWORK])
        head[LWORK], head[LIWORK] = lwork, liwork
        self.f = np.zeros(2 * n + lwork)
        self.i = np.concatenate([head, np.zeros(liwork, dtype=np.int32)])


@_jit
def _query_eigh(a, w, sizes, i):  # pragma: no cover - compiled
    """Ask ``dsyevd`` for its workspace: ``lwork`` into ``sizes[0]``, ``liwork`` into i."""
    i[LWORK] = -1
    i[LIWORK] = -1
    chars = i[CHARS:CHARS + 1].view(np.uint8)
    _dsyevd(chars[0:].ctypes, chars[1:].ctypes, i[N:].ctypes, a.ctypes, i[N:].ctypes,
            w.ctypes, sizes.ctypes, i[LWORK:].ctypes, i[PIVOTS:].ctypes, i[LIWORK:].ctypes,
            i[INFO:].ctypes)
    if i[INFO] != 0:
        raise ValueError("dsyevd: workspace query failed")
    i[LIWORK] = i[PIVOTS]


@_jit
def _copy_finite(src, a):  # pragma: no cover - compiled
    """Copy ``src`` into ``a`` (Fortran order); LinAlgError if any entry is not finite."""
    n = src.shape[0]
    for j in range(n):
        for r in range(n):
            v = src[r, j]
            if not np.isfinite(v):
                raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
            a[r, j] = v


@_jit
def _lu(src, a, i):  # pragma: no cover - compiled
    """Copy ``src`` into ``a`` and factor it by ``dgetrf`` (``i[INFO] > 0``: singular)."""
    _copy_finite(src, a)
    _dgetrf(i[N:].ctypes, i[N:].ctypes, a.ctypes, i[N:].ctypes, i[PIVOTS:].ctypes,
            i[INFO:].ctypes)
    if i[INFO] < 0:
        raise ValueError("dgetrf: invalid argument")


@_jit
def det(src, a, i):  # pragma: no cover - compiled
    """Return ``np.linalg.det(src)`` as numba computes it: sign and log-sum of ``dgetrf``'s U."""
    n = src.shape[0]
    _lu(src, a, i)
    if i[INFO] > 0:  # singular: numba's slogdet gives (0, -inf)
        return 0.0 * np.exp(-np.inf)
    sgn = 1
    for k in range(n):
        sgn = sgn + (i[PIVOTS + k] != (k + 1))
    sgn = sgn & 1
    if sgn == 0:
        sgn = -1
    acc = 0.0
    for k in range(n):
        v = a[k, k]
        if v < 0.0:
            sgn = -sgn
            v = -v
        acc = acc + np.log(v)
    return (sgn + 0.0) * np.exp(acc)


@_jit
def solve(src, x, a, f, i):  # pragma: no cover - compiled
    """Write ``np.linalg.solve(src, x)`` (``x`` a vector) into ``f[:n]`` by ``dgesv``."""
    n = src.shape[0]
    _copy_finite(src, a)
    for r in range(n):
        if not np.isfinite(x[r]):
            raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
        f[r] = x[r]
    _dgesv(i[N:].ctypes, i[ONE:].ctypes, a.ctypes, i[N:].ctypes, i[PIVOTS:].ctypes, f.ctypes,
           i[N:].ctypes, i[INFO:].ctypes)
    if i[INFO] < 0:
        raise ValueError("dgesv: invalid argument")
    if i[INFO] > 0:
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")


@_jit
def inv(src, a, f, i):  # pragma: no cover - compiled
    """
    Write ``np.linalg.inv(src)`` into ``a`` (Fortran order, as numba returns it).

    ``dgetrf`` then ``dgetri``, as numba's ``inv``; ``dgetri``'s work is ``f[2n:]``
    (``eigh``'s, at least ``n``: below its block size of 64 ``dgetri`` runs unblocked, so its
    result does not depend on the work's length).
    """
    n = src.shape[0]
    _lu(src, a, i)
    if i[INFO] > 0:
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")
    _dgetri(i[N:].ctypes, a.ctypes, i[N:].ctypes, i[PIVOTS:].ctypes, f[2 * n:].ctypes,
            i[LWORK:].ctypes, i[INFO:].ctypes)
    if i[INFO] < 0:
        raise ValueError("dgetri: invalid argument")
    if i[INFO] > 0:
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")


@_jit
def eigh(src, a, f, i):  # pragma: no cover - compiled
    """``np.linalg.eigh(src)`` by ``dsyevd``: eigenvalues into ``f[n:2n]``, vectors into ``a``."""
    n = src.shape[0]
    _copy_finite(src, a)
    chars = i[CHARS:CHARS + 1].view(np.uint8)
    _dsyevd(chars[0:].ctypes, chars[1:].ctypes, i[N:].ctypes, a.ctypes, i[N:].ctypes,
            f[n:].ctypes, f[2 * n:].ctypes, i[LWORK:].ctypes, i[PIVOTS + n:].ctypes,
            i[LIWORK:].ctypes, i[INFO:].ctypes)
    if i[INFO] < 0:
        raise ValueError("dsyevd: invalid argument")
    if i[INFO] > 0:
        raise ValueError("Internal algorithm failed to converge.")
