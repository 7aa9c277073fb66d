"""Grid design: the adaptive grid and the short segments put across path breaks.

:func:`adapted_grid` places the grid points with a density from a coarse solution;
:func:`with_breaks` puts a short segment across every break of ``path.breaks`` (where
``q''`` jumps), so that no ordinary segment straddles a jump of the torque coefficients.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

from .._ahead import ahead



_ADAPT_BETA = 0.85  # weight of the adapted density against a uniform one

#: Fewest segments on each smooth stretch between breaks: the chord bound of the margins
#: needs neighbouring segments to see how the coefficients bend.
MIN_STRETCH_SEGMENTS = 8
#: Half-width of the segment put across each break of ``path.breaks``, relative to the
#: path length: its two ends carry the coefficients of the two sides of the jump.
BREAK_HALF_WIDTH = 1e-7


def with_breaks(s: np.ndarray, breaks, knots=()) -> tuple[np.ndarray, np.ndarray]:
    """The grid ``s`` with a point on every knot and just before and after every break.

    Where ``q''`` jumps (``path.breaks``) the torque coefficients ``b`` jump, so no
    ordinary segment may straddle it: its in-segment margin would cover the whole jump.
    Each break gets a segment of length ``2 eps`` (``eps = BREAK_HALF_WIDTH · length``)
    whose ends are evaluated on either side; grid points closer than ``2 eps`` are moved
    out, and a smooth stretch with fewer than :data:`MIN_STRETCH_SEGMENTS` segments (a
    short blend) gets evenly spaced points added. Where ``d³q/ds³`` jumps
    (``path.knots``) the torque has a kink that no in-segment estimate sees: the nearest
    interior grid point moves onto the knot (a point is added where none is free).
    Returns ``(s, jump)``, ``jump`` shape (N,) marking the break segments.
    """
    length = float(s[-1])
    eps = BREAK_HALF_WIDTH * length
    b = np.asarray(breaks, dtype=float).ravel()
    b = np.unique(b[(b > 3 * eps) & (b < length - 3 * eps)])
    b = b[np.r_[True, np.diff(b) > 3 * eps]] if b.size else b   # a piece shorter than that: one break
    k = np.asarray(knots, dtype=float).ravel()
    k = k[(k > 3 * eps) & (k < length - 3 * eps)]
    if b.size and k.size:
        k = k[np.abs(k[:, None] - b[None, :]).min(axis=1) > 3 * eps]
    s = _on_knots(s, np.unique(k))
    if b.size == 0:
        return s, np.zeros(s.size - 1, dtype=bool)
    inner = np.ones(s.size, dtype=bool)
    inner[[0, -1]] = False
    near = (np.abs(s[:, None] - b[None, :]) < 2 * eps).any(axis=1) & inner
    s2 = np.unique(np.concatenate([s[~near], b - eps, b + eps]))
    ends = np.concatenate([[0.0], np.ravel(np.column_stack([b - eps, b + eps])), [length]])
    extra = []
    for lo, hi in zip(ends[0::2], ends[1::2], strict=True):   # the smooth stretches
        n_in = np.count_nonzero((s2 > lo) & (s2 < hi))
        if n_in + 1 < MIN_STRETCH_SEGMENTS and hi > lo:
            extra.append(np.linspace(lo, hi, MIN_STRETCH_SEGMENTS + 1)[1:-1])
    if extra:
        s2 = np.unique(np.concatenate([s2, *extra]))
    jump = np.zeros(s2.size - 1, dtype=bool)
    jump[np.searchsorted(s2, b - eps)] = True
    return s2, jump


def _on_knots(s: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """``s`` with its nearest interior point moved onto each knot (sorted, inside)."""
    if knots.size == 0:
        return s
    s = s.copy()
    i = np.minimum(np.maximum(np.searchsorted(s, knots), 1), s.size - 1)
    near = np.where(knots - s[i - 1] < s[i] - knots, i - 1, i)
    taken: set[int] = set()
    added = []
    for kn, j in zip(knots.tolist(), near.tolist(), strict=True):
        if 0 < j < s.size - 1 and j not in taken:
            s[j] = kn
            taken.add(j)
        else:
            added.append(kn)
    return np.unique(np.concatenate([s, added]))


def adapted_grid(sc, xc, co, S, N):
    """``N + 1`` grid points with density ``(1 - beta) + beta sqrt(rho)`` (normalized).

    On a segment of constant path acceleration ``u`` the torque of joint ``j`` drifts
    at ``dtau_j/ds = a_j' u + b_j' x + 2 b_j u + c_j' + v_j' sd + v_j u / sd`` while only
    one end can be at the limit, so the segment loses time about ``h² rho`` with
    ``rho = max_j |dtau_j/ds| / (S_j sd)``; spacing ``h ∝ rho^(-1/2)`` minimizes the sum
    for a given number of segments. ``rho`` is taken from the coarse solution at its
    segment midpoints (the ``v u / sd`` term makes the grid fine near rest).
    """
    hc = np.diff(sc)[:, None]
    rho = _drift_kernel(sc, xc, co.a, co.b, co.c, co.v, S)
    dens = np.sqrt(rho)
    L = sc[-1] - sc[0]
    mean = np.sum(dens * hc[:, 0]) / L
    if not (np.isfinite(mean) and mean > 0):
        return np.linspace(sc[0], sc[-1], N + 1)
    n = (1 - _ADAPT_BETA) + _ADAPT_BETA * dens / mean
    cum = np.concatenate([[0.0], np.cumsum(n * hc[:, 0])])
    cum *= L / cum[-1]
    s = sc[0] + np.interp(np.linspace(0.0, L, N + 1), cum, sc - sc[0])
    s[0], s[-1] = sc[0], sc[-1]
    if not (np.diff(s) > 0).all():
        return np.linspace(sc[0], sc[-1], N + 1)
    return s


@ahead
@njit(cache=True)
def _drift_kernel(sc, xc, A, B, C, V, S):
    """``rho`` of :func:`adapted_grid` per coarse segment, shape (N_coarse,) (nan
    propagates, a zero speed everywhere gives inf or nan: the caller falls back).

    The body is :func:`_drift`, compiled with numpy's error model (a division by zero gives
    inf or nan instead of raising); this entry point has the default one, which is what the
    compiled-ahead version of a kernel gets (:mod:`preshape._ahead`).
    """
    return _drift(sc, xc, A, B, C, V, S)


@njit(cache=True, error_model="numpy")
def _drift(sc, xc, A, B, C, V, S):
    """The body of :func:`_drift_kernel`."""
    nc = sc.size - 1
    n = A.shape[1]
    sdm = np.empty(nc)
    top = -np.inf
    for i in range(nc):
        sdm[i] = 0.5 * (np.sqrt(xc[i]) + np.sqrt(xc[i + 1]))
        if sdm[i] > top or sdm[i] != sdm[i]:
            top = sdm[i]
    rho = np.empty(nc)
    for i in range(nc):
        h = sc[i + 1] - sc[i]
        u = (xc[i + 1] - xc[i]) / (2 * h)
        xm = 0.5 * (xc[i] + xc[i + 1])
        sm = sdm[i]
        m = -np.inf
        for j in range(n):
            bm = 0.5 * (B[i, j] + B[i + 1, j])
            vm = 0.5 * (V[i, j] + V[i + 1, j])
            drift = ((A[i + 1, j] - A[i, j]) / h * u + (B[i + 1, j] - B[i, j]) / h * xm
                     + 2 * bm * u + (C[i + 1, j] - C[i, j]) / h
                     + (V[i + 1, j] - V[i, j]) / h * sm)
            if sm > 0:
                drift += vm * u / sm
            val = abs(drift) / S[j]
            if val > m or val != val:
                m = val
            if m != m:
                break
        rho[i] = m / max(sm, 1e-6 * top)
    return rho
