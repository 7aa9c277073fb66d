"""In-segment torque margins: how far the torque may leave the chord of its grid values.

Between grid points the torque of the parameterized motion leaves the chord of its end
values; :func:`margin_kernel` bounds how far (from the coefficients' chords and the
segment's motion), :func:`sliding_max` widens a margin over neighbouring points, and
:func:`stretch_margins` applies the bound on each smooth stretch of a path with breaks
(the break segments of :func:`preshape.timeopt._grid.with_breaks` get none).
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

from .._ahead import ahead
from ._reachability import BIG


def stretch_margins(x, u0, u1, xcap, H, A, B, Cg, V, U, L, azero, safety, prior, jump=None,
                    dev=None):
    """:func:`margin_kernel` on each smooth stretch between the break segments ``jump``
    (which get none: they are ``2 eps`` long and their ends carry each side's torque).

    ``dev``: the coefficients' measured chord distances at the segments' middles (four
    (N, m) arrays, :func:`preshape.timeopt._probe.deviations`), or None."""
    if dev is None:
        z = np.zeros((H.size, A.shape[1]))
        dev = (z, z, z, z)
    if jump is None or not jump.any():
        return margin_kernel(x, u0, u1, xcap, H, A, B, Cg, V, U, L, azero, safety, prior, *dev)
    out = np.zeros(A.shape)
    cuts = np.flatnonzero(jump)
    for p0, p1 in zip(np.r_[0, cuts + 1], np.r_[cuts, H.size], strict=True):
        if p1 <= p0:
            continue
        pt, sg = slice(p0, p1 + 1), slice(p0, p1)
        out[pt] = np.maximum(out[pt], margin_kernel(
            x[pt], u0[sg], u1[sg], xcap[pt], H[sg], A[pt], B[pt], Cg[pt], V[pt], U[pt], L[pt],
            azero, safety, prior, dev[0][sg], dev[1][sg], dev[2][sg], dev[3][sg]))
    return out


def chord_estimates(A, B, Cg, V, H) -> tuple[np.ndarray, ...]:
    """The slope-change estimates of :func:`_chords` for the four coefficient arrays."""
    return _chords_ahead(A, H), _chords_ahead(B, H), _chords_ahead(Cg, H), _chords_ahead(V, H)


@njit(cache=True)
def _chords(f, H):
    """Bound on the distance of f from its chord on each segment, shape (N, n).

    ``h/4`` times the slope changes at both ends of the segment: for a kink of the
    slope (a jump of f') anywhere inside the segment, the distance is at most
    ``h theta (1 - theta) J <= h J / 4`` and the two slope changes add up to ``J``; for a
    smooth f it is ``h² |f''| / 2`` (four times the exact ``h² |f''| / 8``).
    """
    N1, n = f.shape
    N = N1 - 1
    out = np.zeros((N, n))
    if N < 2:
        return out
    sl = np.empty((N, n))
    for i in range(N):
        for j in range(n):
            sl[i, j] = (f[i + 1, j] - f[i, j]) / H[i]
    for i in range(N):
        for j in range(n):
            d = 0.0
            if i > 0:
                d += abs(sl[i, j] - sl[i - 1, j])
            if i < N - 1:
                d += abs(sl[i + 1, j] - sl[i, j])
            if i == 0 or i == N - 1:
                d *= 2.0
            out[i, j] = 0.25 * H[i] * d
    return out


#: :func:`_chords` for calls from Python (margin_kernel calls the dispatcher itself)
_chords_ahead = ahead(_chords)


@njit(cache=True)
def _raise_to(a, b):
    """``np.maximum(a, b)`` into ``a`` (2-D, same shape), NaN winning as there: a loop, as
    numba compiles an array ufunc of two 2-D arrays in about a second."""
    if a.shape[0] != b.shape[0] or a.shape[1] != b.shape[1]:
        raise ValueError("_raise_to: arrays of different shapes")
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not (a[i, j] >= b[i, j] or a[i, j] != a[i, j]):
                a[i, j] = b[i, j]
    return a


@ahead
@njit(cache=True)
def margin_kernel(x, u0, u1, xcap, H, A, B, Cg, V, U, L, azero, safety, prior, dA, dB, dC, dV):
    """Safety margin per point (N+1, n), N·m: ``safety`` times the bound on the distance
    of the in-segment torque from its chord, maximized over the adjacent segments.

    ``H``: segment lengths, shape (N,). ``prior``: bound from ``x <= xcap`` and the
    point-wise acceleration bound (before any solution is known; the viscous concavity
    term is left out). Otherwise from the solution ``x``. ``dA, dB, dC, dV`` (N, n): the
    coefficients' measured distances from their chords at the segments' middles; each
    coefficient's chord distance is the larger of that and the slope-change estimate.
    """
    N1, n = A.shape
    N = N1 - 1
    out = np.zeros((N1, n))
    ub = np.zeros(N1)
    eA = _raise_to(_chords(A, H), dA)
    eB = _raise_to(_chords(B, H), dB)
    eC = _raise_to(_chords(Cg, H), dC)
    eV = _raise_to(_chords(V, H), dV)
    if prior:
        for i in range(N1):
            xc = min(xcap[i], BIG)
            rc = np.sqrt(xc)
            best = np.inf
            for j in range(n):
                if abs(A[i, j]) > azero[j]:
                    lim = 0.0
                    if np.isfinite(U[i, j]):
                        lim = abs(U[i, j])
                    if np.isfinite(L[i, j]):
                        lim = max(lim, abs(L[i, j]))
                    w = (lim + abs(B[i, j]) * xc + abs(V[i, j]) * rc) / abs(A[i, j])
                    if w < best:
                        best = w
            ub[i] = best if np.isfinite(best) else 0.0
    for i in range(N):
        h = H[i]
        if prior:
            xs = min(xcap[i], BIG)
            xe = min(xcap[i + 1], BIG)
            au = min(ub[i], ub[i + 1])
            du = 2.0 * au
            dx = 2.0 * h * au
            xm = max(xs, xe)
            rm = np.sqrt(xm)
            dr = rm
            conc = 0.0
            dev = du * h / 4.0
            rdev = np.sqrt(dev)
        else:
            xs = x[i]
            xe = x[i + 1]
            xm = max(xs, xe)
            r0 = np.sqrt(xs)
            r1 = np.sqrt(xe)
            rm = max(r0, r1)
            au = max(abs(u0[i]), abs(u1[i]))
            du = abs(u1[i] - u0[i])
            dx = abs(xe - xs)
            dr = abs(r1 - r0)
            conc = dr * dr / (4.0 * (r0 + r1)) if r0 + r1 > 0.0 else 0.0
            # x(s) is quadratic: |x - chord| <= |u1 - u0| h / 4, and sqrt(x) moves by
            # at most sqrt(dev) or dev / sqrt(min(x)) from sqrt(chord)
            dev = du * h / 4.0
            rmin = min(r0, r1)
            rdev = np.sqrt(dev)
            if rmin > 0.0:
                rdev = min(rdev, dev / rmin)
        for j in range(n):
            e = eA[i, j] * au + eB[i, j] * (xm + dev) + eC[i, j] + eV[i, j] * (rm + rdev)
            e += abs(A[i + 1, j] - A[i, j]) * du / 4.0
            e += abs(B[i + 1, j] - B[i, j]) * dx / 4.0 + abs(V[i + 1, j] - V[i, j]) * dr / 4.0
            e += max(abs(B[i, j]), abs(B[i + 1, j])) * dev
            e += max(abs(V[i, j]), abs(V[i + 1, j])) * (conc + rdev)
            e *= safety
            if e > out[i, j]:
                out[i, j] = e
            if e > out[i + 1, j]:
                out[i + 1, j] = e
    return out


@ahead
@njit(cache=True)
def sliding_max(M, w):
    """Maximum over a window of ``w`` points on either side, per column, shape like M."""
    N1, n = M.shape
    out = np.empty_like(M)
    for i in range(N1):
        a = max(0, i - w)
        b = min(N1, i + w + 1)
        for j in range(n):
            m = M[a, j]
            for r in range(a + 1, b):
                if M[r, j] > m:
                    m = M[r, j]
            out[i, j] = m
    return out
