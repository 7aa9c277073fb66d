"""Batched small linear solves for the tool paths (compiled).

``np.linalg.solve`` on a batch of 6x6 systems calls LAPACK once per system with its
overhead (about 1 us each: 4 ms for a 10 kHz resampling of a UR5e motion); the tool path's
Newton steps and exact rates solve thousands of them per evaluation.
"""

from __future__ import annotations

import numpy as np
from .._ahead import ahead
from .._jit import njit


@ahead
@njit(cache=True)
def solve_kernel(A, b, out):  # pragma: no cover - compiled
    """``out[i] = A[i]^-1 b[i]`` by Gaussian elimination with partial pivoting (as LAPACK's
    ``gesv``); returns the first ``i`` whose matrix is exactly singular, else -1."""
    n, k = b.shape
    M = np.empty((k, k))
    x = np.empty(k)
    for i in range(n):
        for r in range(k):
            for c in range(k):
                M[r, c] = A[i, r, c]
            x[r] = b[i, r]
        for c in range(k):
            p = c
            big = abs(M[c, c])
            for r in range(c + 1, k):
                if abs(M[r, c]) > big:
                    big = abs(M[r, c])
                    p = r
            if big == 0.0:
                return i
            if p != c:
                for cc in range(k):
                    tmp = M[c, cc]
                    M[c, cc] = M[p, cc]
                    M[p, cc] = tmp
                tmp = x[c]
                x[c] = x[p]
                x[p] = tmp
            piv = M[c, c]
            for r in range(c + 1, k):
                f = M[r, c] / piv
                if f != 0.0:
                    for cc in range(c + 1, k):
                        M[r, cc] -= f * M[c, cc]
                    x[r] -= f * x[c]
        for r in range(k - 1, -1, -1):
            s = x[r]
            for cc in range(r + 1, k):
                s -= M[r, cc] * out[i, cc]
            out[i, r] = s / M[r, r]
    return -1


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` for a batch of square systems.

    Parameters
    ----------
    A : ndarray, shape (n, k, k)
        Matrices.
    b : ndarray, shape (n, k)
        Right-hand sides.

    Returns
    -------
    ndarray, shape (n, k)

    Raises
    ------
    numpy.linalg.LinAlgError
        One of the matrices is exactly singular (as ``np.linalg.solve``).
    """
    A = np.ascontiguousarray(A, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    out = np.empty_like(b)
    if b.shape[0] and solve_kernel(A, b, out) >= 0:
        raise np.linalg.LinAlgError("Singular matrix")
    return out
