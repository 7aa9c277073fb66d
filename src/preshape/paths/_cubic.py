"""Natural cubic interpolating splines as piecewise polynomials (numpy only).

The polynomials of ``scipy.interpolate.CubicSpline(x, y, bc_type="natural")``, computed
by the same floating-point operations (the slopes at the knots from the same tridiagonal
system, solved as LAPACK's ``dgtsv`` does: Gaussian elimination with partial pivoting;
the coefficients as ``CubicHermiteSpline``'s; the values as ``PPoly``'s evaluation), so the
paths give the very numbers they gave with scipy, and the same coefficient layout (``c[0]``
the highest power), without importing ``scipy.interpolate``: that import takes about half
a second, a third of a warm ``preshape plan`` (benchmarks/bench_startup.py).
tests/test_cubic.py compares both.
"""

from __future__ import annotations

import numpy as np


class Pieces:
    """A piecewise polynomial ``p(u) = sum_k c[k, i] (u - x[i])**(K-1-k)`` on ``[x[i], x[i+1]]``,
    extended beyond ``[x[0], x[-1]]`` by its end pieces (as ``scipy.interpolate.PPoly``).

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
        """Values at ``u`` (shape (n,)), shape (n, n_dims): the powers summed from the
        lowest, as ``PPoly`` does."""
        u = np.asarray(u, dtype=float)
        i = np.clip(np.searchsorted(self.x, u, side="right") - 1, 0, self.x.size - 2)
        w = (u - self.x[i])[..., None]
        k = self.c.shape[0]
        out = np.zeros(u.shape + self.c.shape[2:])
        z = np.ones_like(w)
        for p in range(k):
            out = out + self.c[k - 1 - p, i] * z
            if p < k - 1:
                z = z * w
        return out

    def derivative(self, nu: int = 1) -> Pieces:
        """The ``nu``-th derivative, a :class:`Pieces` of degree ``K - 1 - nu``."""
        c = self.c
        for _ in range(nu):
            c = c[:-1] * np.arange(c.shape[0] - 1, 0, -1, dtype=float)[:, None, None]
        return Pieces(self.x, c)


def _tridiagonal_solve(dl: np.ndarray, d: np.ndarray, du: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A x = b`` for the tridiagonal ``A`` (sub-diagonal ``dl``, diagonal ``d``,
    super-diagonal ``du``), ``b`` of shape (n, m): Gaussian elimination with partial
    pivoting, in the order of operations of LAPACK's ``dgtsv``."""
    dl, d, du, b = dl.copy(), d.copy(), du.copy(), b.copy()
    n = d.size
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):               # no row interchange
            if d[i] == 0.0:
                raise np.linalg.LinAlgError("singular spline system")
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            b[i + 1] = b[i + 1] - fact * b[i]
            if i < n - 2:
                dl[i] = 0.0
        else:                                     # interchange rows i and i + 1
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                dl[i] = du[i + 1]
                du[i + 1] = -fact * dl[i]
            du[i] = temp
            row = b[i].copy()
            b[i] = b[i + 1]
            b[i + 1] = row - fact * b[i + 1]
    if d[n - 1] == 0.0:
        raise np.linalg.LinAlgError("singular spline system")
    b[n - 1] = b[n - 1] / d[n - 1]
    if n > 1:
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i]
    return b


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
    dx = np.diff(x)
    dxr = dx[:, None]
    slope = np.diff(y, axis=0) / dxr
    # the first derivatives s at the knots: 3 slope-weighted rows inside, and at both ends
    # the natural condition (second derivative 0) written on the first derivatives
    d = np.empty(x.size)
    d[1:-1] = 2 * (dx[:-1] + dx[1:])
    du = np.empty(x.size - 1)
    du[1:] = dx[:-1]
    dl = np.empty(x.size - 1)
    dl[:-1] = dx[1:]
    b = np.empty_like(y)
    b[1:-1] = 3 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
    d[0], du[0] = 2 * dx[0], dx[0]
    b[0] = -0.0 + 3 * (y[1] - y[0])
    d[-1], dl[-1] = 2 * dx[-1], dx[-1]
    b[-1] = 0.0 + 3 * (y[-1] - y[-2])
    s = _tridiagonal_solve(dl, d, du, b)
    # the cubic Hermite pieces through the values and slopes
    t = (s[:-1] + s[1:] - 2 * slope) / dxr
    c = np.stack((t / dxr, (slope - s[:-1]) / dxr - t, s[:-1], y[:-1]))
    return Pieces(x, c)
