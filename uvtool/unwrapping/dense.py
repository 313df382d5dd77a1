"""Dense symmetric positive definite solves for tiny charts, in numba.

A chart of a few dozen vertices has a system of about a hundred unknowns: a dense
Cholesky factorisation in the same numba call that assembles it costs less than
handing a sparse matrix to a library (libigl's LSCM and SLIM spend 90-300 µs a
call there, most of it outside the solve).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["cholesky_solve"]


@numba.njit(cache=True, nogil=True)
def cholesky_solve(A, x):  # pragma: no cover - numba
    """Solve ``A y = x`` for symmetric positive definite ``A`` (m, m), overwriting ``A``
    with its Cholesky factor (lower triangle) and ``x`` (m,) with ``y``. Returns False,
    leaving both undefined, when a pivot is not positive (``A`` is not positive definite
    to rounding)."""
    m = len(x)
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(m):  # L z = x
        s = x[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(m - 1, -1, -1):  # L^T y = z
        s = x[i]
        for k in range(i + 1, m):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True
