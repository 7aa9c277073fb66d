"""The motion inside one grid segment: path acceleration linear in ``s``, exact in time.

On segment ``i`` the path acceleration is ``sdd = u0_i + kappa (s - s_i)``, ``kappa =
(u1_i - u0_i) / h_i``, so ``x = sd²`` is quadratic in ``s``: :func:`segment_accels` picks
``u0, u1`` from ``x`` and the bounds, :func:`segment_times` solves the linear ODE in closed
form (Stumpff functions) for the segment durations, :func:`sample_kernel` samples it.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

from .._ahead import ahead


@njit(cache=True)
def _interval(A, B, V, U, L, azero, p, w):
    """Interval of path accelerations allowed at point p with x = w: (lo, hi)."""
    n = A.shape[1]
    lo = -np.inf
    hi = np.inf
    rw = np.sqrt(max(w, 0.0))
    for j in range(n):
        aj = A[p, j]
        if abs(aj) <= azero[j]:
            continue
        rest = B[p, j] * w + V[p, j] * rw
        Th = U[p, j] if aj > 0.0 else L[p, j]
        Tl = L[p, j] if aj > 0.0 else U[p, j]
        if np.isfinite(Th):
            hi = min(hi, (Th - rest) / aj)
        if np.isfinite(Tl):
            lo = max(lo, (Tl - rest) / aj)
    return lo, hi


@ahead
@njit(cache=True)
def segment_accels(A, B, V, U, L, azero, cst, x, H):
    """Path accelerations ``u0`` (start) and ``u1`` (end) of every segment, shape (N,).

    ``u0 + u1 = (x_{i+1} - x_i)/h_i``; among the feasible pairs, the one closest to a
    constant acceleration (smallest ``|u1 - u0|``).
    """
    N = H.size
    u0 = np.empty(N)
    u1 = np.empty(N)
    for i in range(N):
        d = (x[i + 1] - x[i]) / H[i]
        if cst[i]:
            u0[i] = 0.5 * d
            u1[i] = 0.5 * d
            continue
        l0, h0 = _interval(A, B, V, U, L, azero, i, x[i])
        l1, h1 = _interval(A, B, V, U, L, azero, i + 1, x[i + 1])
        lo = max(l0, d - h1)
        hi = min(h0, d - l1)
        if lo > hi:  # within the feasibility tolerance
            v = 0.5 * (lo + hi)
        else:
            v = min(max(0.5 * d, lo), hi)
        u0[i] = v
        u1[i] = d - v
    return u0, u1


@njit(cache=True, inline="always")
def stumpff(z):
    """``(c0, c1, c2)(z)``: cosh(r), sinh(r)/r, (cosh(r) - 1)/r², r = sqrt(z) (z < 0:
    the circular functions)."""
    if abs(z) < 1e-3:
        c0 = 1.0 + z * (0.5 + z * (1.0 / 24.0 + z * (1.0 / 720.0 + z / 40320.0)))
        c1 = 1.0 + z * (1.0 / 6.0 + z * (1.0 / 120.0 + z * (1.0 / 5040.0 + z / 362880.0)))
        c2 = 0.5 + z * (1.0 / 24.0 + z * (1.0 / 720.0 + z * (1.0 / 40320.0 + z / 3628800.0)))
        return c0, c1, c2
    if z > 0.0:
        r = np.sqrt(z)
        sh = np.sinh(0.5 * r)
        return np.cosh(r), np.sinh(r) / r, 2.0 * sh * sh / z
    r = np.sqrt(-z)
    sn = np.sin(0.5 * r)
    return np.cos(r), np.sin(r) / r, 2.0 * sn * sn / (-z)


@njit(cache=True, inline="always")
def _advance(v0, u0, kap, tau):
    """Distance and speed after ``tau`` of ``sigma'' = u0 + kap sigma`` from (0, v0)."""
    c0, c1, c2 = stumpff(kap * tau * tau)
    return v0 * tau * c1 + u0 * tau * tau * c2, v0 * c0 + u0 * tau * c1


@ahead
@njit(cache=True)
def speed_dips(x, u0, u1, H):
    """Segments whose quadratic ``x(s)`` falls below a tenth of its smaller end value
    inside (the path speed nearly stops there), shape (N,) bool."""
    N = H.size
    out = np.zeros(N, dtype=np.bool_)
    for i in range(N):
        kap = (u1[i] - u0[i]) / H[i]
        if kap > 0.0:
            sg = -u0[i] / kap
            if 0.0 < sg < H[i]:
                out[i] = x[i] - u0[i] * u0[i] / kap <= 0.1 * min(x[i], x[i + 1])
    return out


@ahead
@njit(cache=True)
def segment_times(x, u0, u1, H):
    """Durations of the segments, shape (N,), s; -1 where the speed vanishes inside.

    On a segment ``sdd = u0 + kap sigma`` (``sigma = s - s_i``, ``kap = (u1 - u0)/h``), a
    linear ODE solved in closed form (:func:`stumpff`); the duration solves
    ``sigma(T) = h`` (safeguarded Newton from the slower end, where the root is simple).
    """
    N = H.size
    T = np.empty(N)
    for i in range(N):
        h = H[i]
        kap = (u1[i] - u0[i]) / h
        r0 = np.sqrt(max(x[i], 0.0))
        r1 = np.sqrt(max(x[i + 1], 0.0))
        if r0 <= r1:
            v, u = r0, u0[i]
        else:
            v, u = r1, -u1[i]
        # the speed inside: x(sigma) is quadratic; its interior minimum must be > 0
        xmin = min(x[i], x[i + 1])
        if kap > 0.0:
            sg = -u0[i] / kap
            if 0.0 < sg < h:
                xmin = min(xmin, x[i] - u0[i] * u0[i] / kap)
        if xmin <= 0.0 and not (x[i] == 0.0 or x[i + 1] == 0.0) or r0 + r1 <= 0.0:
            T[i] = -1.0
            continue
        t = 2.0 * h / (r0 + r1)
        # bracket [ta, tb] with sigma(ta) <= h <= sigma(tb)
        ta = 0.0
        tb = t
        for _ in range(200):
            sb, vb = _advance(v, u, kap, tb)
            if sb >= h:
                break
            ta = tb
            tb *= 2.0
        for _ in range(100):
            sg, vg = _advance(v, u, kap, t)
            f = sg - h
            if f > 0.0:
                tb = min(tb, t)
            else:
                ta = max(ta, t)
            if abs(f) <= 1e-15 * h:
                break
            tn = t - f / vg if vg > 0.0 else -1.0
            if not (ta < tn < tb):
                tn = 0.5 * (ta + tb)
            if abs(tn - t) <= 1e-15 * t:
                t = tn
                break
            t = tn
        T[i] = t
    return T


@ahead
@njit(cache=True)
def sample_kernel(seg, tau, s, x, u0, u1, H):
    """Path parameter, speed and acceleration at ``tau`` after the start of segments
    ``seg`` (arrays of the same length)."""
    ns = seg.size
    so = np.empty(ns)
    vo = np.empty(ns)
    uo = np.empty(ns)
    for k in range(ns):
        i = seg[k]
        h = H[i]
        kap = (u1[i] - u0[i]) / h
        sg, v = _advance(np.sqrt(max(x[i], 0.0)), u0[i], kap, tau[k])
        sg = min(max(sg, 0.0), h)
        so[k] = s[i] + sg
        vo[k] = max(v, 0.0)
        uo[k] = u0[i] + kap * sg
    return so, vo, uo
