"""Natural cubic interpolating splines as piecewise polynomials (numpy only).

The same polynomials as ``scipy.interpolate.CubicSpline(x, y, bc_type="natural")`` and
the same coefficient layout as its ``PPoly`` (``c[0]`` the highest power), without
importing ``scipy.interpolate``: that import takes about half a second, a third of a
warm ``preshape plan`` (benchmarks/bench_startup.py). tests/test_cubic.py compares both.
"""

from __future__ import annotations

import numpy as np


class Pieces:
    """A piecewise polynomial ``p(u) = sum_k c[k, i] (u - x[i])**(K-1-k)`` on ``[x[i], x[i+1]]``,
    extended beyond ``[x[0], x[-1]]`` by its end pieces.

    Parameters
    ----------
    x : ndarray, shape (n_pieces + 1,)
        Strictly increasing breakpoints.
    c : ndarray, shape (K, n_pieces, n_dims)
        Coefficients, highest power first.
    """

    def __init__(self, x: np.ndarray, c: np.ndarray) -> None:
        self.x = x
        self.c = c

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Values at ``u`` (shape (n,)), shape (n, n_dims), by Horner."""
        u = np.asarray(u, dtype=float)
        i = np.clip(np.searchsorted(self.x, u, side="right") - 1, 0, self.x.size - 2)
        w = (u - self.x[i])[..., None]
        out = self.c[0, i]
        for k in range(1, self.c.shape[0]):
            out = out * w + self.c[k, i]
        return out

    def derivative(self, nu: int = 1) -> Pieces:
        """The ``nu``-th derivative, a :class:`Pieces` of degree ``K - 1 - nu``."""
        c = self.c
        for _ in range(nu):
            deg = c.shape[0] - 1
            c = c[:-1] * np.arange(deg, 0, -1, dtype=float)[:, None, None]
        return Pieces(self.x, c)


def natural_cubic(x: np.ndarray, y: np.ndarray) -> Pieces:
    """The C2 cubic spline through ``(x[i], y[i])`` with zero second derivative at both ends.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Strictly increasing knots (n >= 2; two knots give the straight line).
    y : ndarray, shape (n, n_dims)
        Values at the knots.

    Returns
    -------
    Pieces
        Coefficients of shape (4, n - 1, n_dims).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    h = np.diff(x)
    slope = np.diff(y, axis=0) / h[:, None]
    n = x.size
    m = np.zeros_like(y)            # second derivatives at the knots, zero at the ends
    if n > 2:
        # tridiagonal system for the interior second derivatives (Thomas algorithm;
        # diagonally dominant, so no pivoting is needed)
        diag = 2.0 * (h[:-1] + h[1:])
        rhs = 6.0 * np.diff(slope, axis=0)
        for i in range(1, n - 2):
            f = h[i] / diag[i - 1]
            diag[i] = diag[i] - f * h[i]
            rhs[i] = rhs[i] - f * rhs[i - 1]
        inner = np.empty_like(rhs)
        inner[-1] = rhs[-1] / diag[-1]
        for i in range(n - 4, -1, -1):
            inner[i] = (rhs[i] - h[i + 1] * inner[i + 1]) / diag[i]
        m[1:-1] = inner
    hh = h[:, None]
    c = np.empty((4, n - 1, y.shape[1]))
    c[0] = (m[1:] - m[:-1]) / (6.0 * hh)
    c[1] = 0.5 * m[:-1]
    c[2] = slope - hh * (2.0 * m[:-1] + m[1:]) / 6.0
    c[3] = y[:-1]
    return Pieces(x, c)
