"""Probes at the middle of every grid segment: resolution, curvature and the final check.

The problem (:class:`~preshape.timeopt._problem.Problem`) is evaluated once more at the
midpoint of every segment. From it:

* :func:`deviations`: each coefficient's measured distance from its chord at the middle,
  ``|f(mid) - (f_i + f_{i+1})/2|`` (exactly the largest chord distance of a quadratic),
  which the in-segment margin bound takes beside its slope-change estimate;
* :func:`unresolved`: the segments whose middle is far from what the neighbouring slopes
  predict (a feature of the path narrower than the grid): the solver splits them at the
  middle, whose evaluation becomes a grid point, and probes the halves
  (:func:`split`), until every segment is resolved or :data:`MAX_LEVELS` halvings;
* :func:`check`: the exact value of every row on the solution's own motion at the middle
  (``x`` quadratic, ``sdd`` linear in ``s`` on the segment), against its bound, and the
  speed rows' largest value over the segment; where one exceeds its limit the solver
  widens the margins and solves again, until it holds.
"""

from __future__ import annotations

import numpy as np

from .._ahead import ahead
from .._jit import njit

from ._margins import chord_estimates
from ._problem import Problem

#: The measured middle distance counts this many times in the margin bound (a quadratic's
#: largest chord distance is exactly at the middle; the factor covers higher-order shape).
DEV_FACTOR = 1.5
#: A segment is unresolved when its middle distance (in row units, weighted by the motion)
#: exceeds this many times the slope-change estimate ...
SPLIT_RATIO = 4.0
#: ... and this fraction of the row's scale.
SPLIT_MIN = 1e-4
#: Most halvings of one segment.
MAX_LEVELS = 16
#: At most this many points are added, as a multiple of the base grid's segments.
MAX_ADDED = 4.0
#: Fractions of a segment at which its speed rows are checked.
SPEED_THETAS = (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)   # equally spaced


def midpoints(s: np.ndarray) -> np.ndarray:
    """Middles of the segments of grid ``s``, shape (N,)."""
    return 0.5 * (s[:-1] + s[1:])


def deviations(grid: Problem, mid: Problem, brk: np.ndarray) -> tuple[np.ndarray, ...]:
    """``DEV_FACTOR`` times ``|f(mid) - chord|`` of a, b, c, v per segment, each (N, m);
    zero on break segments (their ends carry the two sides of a jump)."""
    out = []
    for f, fm in ((grid.a, mid.a), (grid.b, mid.b), (grid.c, mid.c), (grid.v, mid.v)):
        d = DEV_FACTOR * np.abs(fm - 0.5 * (f[:-1] + f[1:]))
        d[brk] = 0.0
        out.append(d)
    return tuple(out)


def unresolved(grid: Problem, mid: Problem, H: np.ndarray, brk: np.ndarray, x_est: np.ndarray,
               u_est: np.ndarray, S: np.ndarray, dev: tuple | None = None) -> np.ndarray:
    """Segments whose middle is not predicted by the neighbouring slopes, shape (N,) bool.

    ``x_est`` (N+1,) and ``u_est`` (N,) are rough sizes of ``sd²`` and ``|sdd|`` (from a
    coarse solution or the velocity limit curve), which weigh the coefficients' distances
    into row units; ``dev``: :func:`deviations` of these problems when the caller has it.
    """
    xs = np.maximum(x_est[:-1], x_est[1:])[:, None]
    us = np.abs(u_est)[:, None]
    rs = np.sqrt(np.maximum(xs, 0.0))
    if dev is None:
        dev = deviations(grid, mid, brk)
    dA, dB, dC, dV = (d / DEV_FACTOR for d in dev)
    eA, eB, eC, eV = chord_estimates(grid.a, grid.b, grid.c, grid.v, H)
    measured = dA * us + dB * xs + dC + dV * rs
    predicted = eA * us + eB * xs + eC + eV * rs
    bad = (measured > SPLIT_RATIO * predicted) & (measured > SPLIT_MIN * S[None, :])
    return bad.any(axis=1) & ~brk


def split(grid: Problem, mid: Problem, brk: np.ndarray, which: np.ndarray) -> tuple[Problem, np.ndarray]:
    """The grid with the middles of segments ``which`` inserted: ``(problem, breaks)``.

    The middles' evaluations become grid points (no new evaluation); the break mask
    follows its segments."""
    k = np.flatnonzero(which & ~brk)        # a break segment is never split
    n_old = grid.s.size
    order = np.argsort(np.concatenate([grid.s, mid.s[k]]), kind="stable")
    merged = grid.join(mid.subset(k), order)
    # the new segment starting at old point i is old segment i when that was not split
    # (so a break stays a break); one starting at a middle is a second half
    start = order[:-1]
    old = start < n_old
    new_brk = np.zeros(start.size, dtype=bool)
    new_brk[old] = brk[np.minimum(start[old], brk.size - 1)] & (start[old] < brk.size)
    return merged, new_brk


def segment_motion(x: np.ndarray, u0: np.ndarray, u1: np.ndarray, H: np.ndarray, theta: float):
    """``(x, u)`` of every segment's motion at fraction ``theta`` of its length."""
    d = theta * H
    kap = (u1 - u0) / H
    return np.maximum(x[:-1] + 2.0 * u0 * d + kap * d * d, 0.0), u0 + kap * d


def check(mid: Problem, grid: Problem, x: np.ndarray, u0: np.ndarray, u1: np.ndarray,
          H: np.ndarray, brk: np.ndarray, S: np.ndarray, exact: ExactSpeeds | None = None,
          ratio: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Excess of the exact row values at the middles over their bounds.

    Returns ``(up, dn, speed)``: ``up``, ``dn`` (N, m) in row units (0 where within), the
    excess over the upper and under the lower bound; ``speed`` (N, k), the factor by
    which the largest speed inside the segment exceeds its limit (1 where within), over
    :func:`speed_ratios` (``grid``: the problem at the grid points), or from ``ratio``,
    the speed ratios of this motion without ``exact.peak`` when the caller has them
    (:func:`peak_ratios` adds the peaks).
    """
    xm, um = segment_motion(x, u0, u1, H, 0.5)
    rm = np.sqrt(xm)
    sign = np.where(mid.joint[None, :] >= 0,
                    np.sign(mid.dq[:, np.maximum(mid.joint, 0)]), 0.0)
    val = mid.a * um[:, None] + mid.b * xm[:, None] + mid.c + mid.v * rm[:, None] \
        + mid.coulomb[None, :] * sign
    up = np.maximum(val - mid.hi, 0.0)
    dn = np.maximum(mid.lo - val, 0.0)
    up[brk] = 0.0
    dn[brk] = 0.0
    speed = np.ones((H.size, mid.w.shape[1]))
    if mid.w.shape[1]:
        if ratio is None or exact is None:
            ratio, _, _ = speed_ratios(mid, grid, x, u0, u1, H, exact)
        else:
            ratio = peak_ratios(ratio, x, u0, u1, H, mid.vmax, exact)
        speed = np.maximum(ratio, 1.0)
        speed[brk] = 1.0
    return up, dn, speed


class ExactSpeeds:
    """The path's own speed rows inside some segments (those near a speed limit).

    Parameters
    ----------
    n_segments, n_rows : int
        Segments of the grid and speed rows.

    Attributes
    ----------
    have : ndarray of bool, shape (N,)
        Segments whose ``w`` at :data:`SPEED_THETAS` is known (``w``, shape (N, 7, k)).
    peak : ndarray of bool, shape (N,)
        Segments with ``w`` known at ``theta`` (N,) too (``w_peak``, shape (N, k)).
    """

    def __init__(self, n_segments: int, n_rows: int) -> None:
        self.have = np.zeros(n_segments, dtype=bool)
        self.w = np.zeros((n_segments, len(SPEED_THETAS), n_rows))
        self.peak = np.zeros(n_segments, dtype=bool)
        self.theta = np.zeros(n_segments)
        self.w_peak = np.zeros((n_segments, n_rows))


def _conditions(nodes: tuple, slopes: tuple) -> np.ndarray:
    """The matrix mapping monomial coefficients to values at ``nodes`` and slopes at
    ``slopes`` (square: degree ``len(nodes) + len(slopes) - 1``)."""
    k = np.arange(len(nodes) + len(slopes))
    return np.vstack([np.asarray(nodes, float)[:, None] ** k[None, :],
                      k[None, :] * np.asarray(slopes, float)[:, None] ** np.maximum(k - 1, 0)[None, :]])


def _basis(nodes: tuple, slopes: tuple, theta: np.ndarray) -> np.ndarray:
    """Values at ``theta`` of the Hermite basis with values at ``nodes`` and slopes at
    ``slopes``, shape (theta.size, len(nodes) + len(slopes))."""
    k = np.arange(len(nodes) + len(slopes))
    return (theta[:, None] ** k[None, :]) @ np.linalg.inv(_conditions(nodes, slopes))


_THETA_ALL = np.concatenate([[0.0], SPEED_THETAS, [1.0]])
#: Quintic through w and w' at 0, 1/2, 1 (order: w0, wm, w1, w0', wm', w1').
_B5 = np.ascontiguousarray(_basis((0.0, 0.5, 1.0), (0.0, 0.5, 1.0), _THETA_ALL))
#: Quartic without the middle slope: its distance to the quintic estimates the error.
_B4 = np.ascontiguousarray(np.insert(_basis((0.0, 0.5, 1.0), (0.0, 1.0), _THETA_ALL), 4, 0.0,
                                     axis=1))
#: Monomial coefficients of the quintic (rows: powers 0..5) from its six conditions.
_C5 = np.ascontiguousarray(np.linalg.inv(_conditions((0.0, 0.5, 1.0), (0.0, 0.5, 1.0))))
#: Parabola steps that locate the peak of a ratio between its samples (on the interpolant),
#: where the samples come within PEAK_NEAR of the limit.
PEAK_STEPS = 3
PEAK_NEAR = 1e-2


def speed_ratios(mid: Problem, grid: Problem, x: np.ndarray, u0: np.ndarray,
                 u1: np.ndarray, H: np.ndarray, exact: ExactSpeeds | None = None,
                 segments: np.ndarray | None = None, with_err: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Largest ``w sd / vmax`` inside every segment, shape (N, k), where it peaks, and
    how far the interpolation of ``w`` may be off.

    ``sd`` from the segment's exact ``x``; ``w`` at :data:`SPEED_THETAS` from the quintic
    through ``w`` and ``dw/ds`` at the ends and the middle where the rows give ``dw``
    (else the quadratic through the three values), or the path's own values where
    ``exact`` has them. Between samples the peak is the vertex of the parabola through
    the best sample and its neighbours (only inside their bracket); ``exact.w_peak`` adds
    the path's own value at such a vertex. Returns ``(ratios, theta, err)``: ``theta``
    (N,), the fraction of the segment where its largest ratio peaks; ``err`` (N,), the
    largest distance (in ratio) between the quintic and the quartic without the middle
    slope, an estimate of the interpolation error that errs high (``inf`` where ``dw`` is
    unknown, 0 where ``exact`` has the values; zeros without ``with_err``, for callers
    that do not use it: the quartic is a third of the work).
    """
    k = grid.w.shape[1]
    if exact is None:
        exact = ExactSpeeds(H.size, k)
    seg = np.arange(H.size) if segments is None else np.asarray(segments, dtype=np.int64)
    return _speed_kernel(_THETA_ALL, _B5, _B4, _C5, x, u0, u1, H, grid.w, mid.w, grid.dw,
                         mid.dw, mid.vmax, exact.have, exact.w, exact.peak, exact.theta,
                         exact.w_peak, seg, bool(with_err))


def peak_ratios(ratio: np.ndarray, x: np.ndarray, u0: np.ndarray, u1: np.ndarray,
                H: np.ndarray, vmax: np.ndarray, exact: ExactSpeeds) -> np.ndarray:
    """``ratio`` (N, k) of :func:`speed_ratios` computed without ``exact.peak``, raised
    where ``exact.peak`` has the path's own value at a peak (as :func:`speed_ratios` with
    it does, without evaluating the segments again)."""
    idx = np.flatnonzero(exact.peak)
    out = ratio.copy()
    if idx.size == 0:
        return out
    kap = (u1[idx] - u0[idx]) / H[idx]
    d = exact.theta[idx] * H[idx]
    xp = np.maximum(x[idx] + 2.0 * u0[idx] * d + kap * d * d, 0.0)
    live = (vmax > 0.0) & np.isfinite(vmax)
    rp = exact.w_peak[idx] * np.sqrt(xp)[:, None] / np.where(live, vmax, 1.0)[None, :]
    out[idx] = np.where(live[None, :], np.maximum(out[idx], rp), out[idx])
    return out


@njit(cache=True)
def _ratio_at(tt, c, slopes, f, x0, u0, kap, H, vmax):
    """The interpolated ratio ``w sd / vmax`` at fraction ``tt`` of a segment."""
    if slopes:
        w = c[5]
        for k in range(4, -1, -1):
            w = w * tt + c[k]
    else:
        w = f[0] * (1 - tt) * (1 - 2 * tt) + 4 * f[1] * tt * (1 - tt) + f[2] * tt * (2 * tt - 1)
    d = tt * H
    return w * np.sqrt(max(x0 + 2.0 * u0 * d + kap * d * d, 0.0)) / vmax


@ahead
@njit(cache=True)
def _speed_kernel(th, B5, B4, C5, x, u0, u1, H, gw, wm, gdw, mdw, vmax, have, wex, peak,
                  theta_p, wpk, seg, with_err):
    """:func:`speed_ratios`, compiled, on the segments ``seg`` (the outputs elsewhere:
    ratio 0, peak at 0.5, error 0; the error 0 everywhere without ``with_err``)."""
    N = H.size
    k = gw.shape[1]
    T = th.size
    best = np.zeros((N, k))
    where = np.full(N, 0.5)
    err = np.zeros(N)
    vals = np.empty(T)
    sq = np.empty(T)
    w5 = np.empty(T)
    w4 = np.empty(T)
    B5T = np.ascontiguousarray(B5.T)
    B4T = np.ascontiguousarray(B4.T)
    f = np.empty(6)
    cf = np.zeros(6)
    h = th[2] - th[1]
    iv = np.zeros(k)         # 1 / vmax: a product per sample instead of a division
    for r in range(k):
        if vmax[r] > 0.0 and np.isfinite(vmax[r]):
            iv[r] = 1.0 / vmax[r]
    for i in seg:
        kap = (u1[i] - u0[i]) / H[i]
        for t in range(T):          # sd at the samples (the same for every row)
            d = th[t] * H[i]
            sq[t] = np.sqrt(max(x[i] + 2.0 * u0[i] * d + kap * d * d, 0.0))
        top = 0.0
        for r in range(k):
            if not (vmax[r] > 0.0 and np.isfinite(vmax[r])):
                continue
            slopes = (np.isfinite(gdw[i, r]) and np.isfinite(mdw[i, r])
                      and np.isfinite(gdw[i + 1, r]))
            f[0] = gw[i, r]
            f[1] = wm[i, r]
            f[2] = gw[i + 1, r]
            if slopes:
                f[3] = H[i] * gdw[i, r]
                f[4] = H[i] * mdw[i, r]
                f[5] = H[i] * gdw[i + 1, r]
                # the quintic and the quartic at every sample (lanes over the samples)
                if with_err:
                    for t in range(T):
                        w5[t] = 0.0
                        w4[t] = 0.0
                    for c in range(6):
                        fc = f[c]
                        for t in range(T):
                            w5[t] += B5T[c, t] * fc
                            w4[t] += B4T[c, t] * fc
                else:
                    for t in range(T):
                        w5[t] = 0.0
                    for c in range(6):
                        fc = f[c]
                        for t in range(T):
                            w5[t] += B5T[c, t] * fc
            for t in range(T):
                rx = sq[t] * iv[r]
                if have[i] and 0 < t < T - 1:
                    w = wex[i, t - 1, r]
                elif slopes:
                    w = w5[t]
                    if with_err:
                        e = abs(w - w4[t]) * rx
                        if e > err[i]:
                            err[i] = e
                else:
                    tt = th[t]
                    w = (f[0] * (1 - tt) * (1 - 2 * tt) + 4 * f[1] * tt * (1 - tt)
                         + f[2] * tt * (2 * tt - 1))
                    if with_err and 0 < t < T - 1:
                        err[i] = np.inf
                vals[t] = w * rx
            kb = 0
            for t in range(1, T):
                if vals[t] > vals[kb]:
                    kb = t
            b = vals[kb]
            tb = th[kb]
            km = min(max(kb, 1), T - 2)
            f0 = vals[km - 1]
            f1 = vals[km]
            f2 = vals[km + 1]
            curv = f0 - 2.0 * f1 + f2
            if curv < 0.0:
                off = 0.5 * h * (f0 - f2) / curv
                if abs(off) <= h:
                    pk = f1 - (f2 - f0) ** 2 / (8.0 * curv)
                    if pk > b:
                        b = pk
                        tb = min(max(th[km] + off, 0.0), 1.0)
                    # the vertex of a parabola is not the peak of the ratio: near the
                    # limit a few more parabola steps on the interpolant itself, in
                    # shrinking brackets
                    steps = PEAK_STEPS if b > 1.0 - PEAK_NEAR else 0
                    if steps and slopes:      # the quintic's monomial coefficients
                        for q in range(6):
                            acc = 0.0
                            for m in range(6):
                                acc += C5[q, m] * f[m]
                            cf[q] = acc
                    dd = 0.25 * h
                    tc = tb
                    for _ in range(steps):
                        ta_ = max(tc - dd, 0.0)
                        tz_ = min(tc + dd, 1.0)
                        ga = _ratio_at(ta_, cf, slopes, f, x[i], u0[i], kap, H[i], vmax[r])
                        gc = _ratio_at(tc, cf, slopes, f, x[i], u0[i], kap, H[i], vmax[r])
                        gz = _ratio_at(tz_, cf, slopes, f, x[i], u0[i], kap, H[i], vmax[r])
                        a_ = ta_ - tc
                        z_ = tz_ - tc
                        den = 2.0 * (z_ * (ga - gc) - a_ * (gz - gc))
                        tn = tc
                        if den != 0.0:
                            tn = tc + min(max((z_ * z_ * (ga - gc) - a_ * a_ * (gz - gc)) / den,
                                              a_), z_)
                        gn = _ratio_at(tn, cf, slopes, f, x[i], u0[i], kap, H[i], vmax[r])
                        for tt, gg in ((ta_, ga), (tc, gc), (tz_, gz), (tn, gn)):
                            if gg > b:
                                b = gg
                                tb = tt
                        tc = tb
                        dd *= 0.25
            if peak[i]:
                d = theta_p[i] * H[i]
                xp = max(x[i] + 2.0 * u0[i] * d + kap * d * d, 0.0)
                rp = wpk[i, r] * np.sqrt(xp) / vmax[r]
                if rp > b:
                    b = rp
            best[i, r] = b
            if b > top:
                top = b
                where[i] = tb
    return best, where, err


@ahead
@njit(cache=True)
def peak_round_kernel(th, w, x0, u0, kap, H, inv, centre, best_th, best_w, best_r, row, d,
                      last):
    """One round of the speed-peak search of the solver (in place).

    For segment ``i`` the ratios ``w sd inv`` at fractions ``th[i]`` (``sd`` of its
    motion ``x0 + 2 u0 t + kap t²``, ``t = th H``; rows whose limit is infinite have
    ``inv`` 0), the best of them kept in ``best_th``, ``best_w``, ``best_r`` (the first
    one on ties; a sample with a NaN ratio never counts). Unless ``last``: ``row[i]`` (when
    negative) becomes the row that peaks at the centre sample ``th[i, 0]``, and ``centre``
    moves to the vertex of the parabola through that row's three samples, kept inside
    their bracket and ``[0, 1]``.

    Parameters
    ----------
    th : ndarray, shape (n, c)
        Fractions of the segments (``c`` = 3: centre, centre - d, centre + d; or 1).
    w : ndarray, shape (n, c, k)
        The path's speed rows there.
    x0, u0, kap, H : ndarray, shape (n,)
        ``sd²`` at the segments' starts, the path acceleration there and its slope
        (1/s², m/s² per m), the segments' lengths (m).
    inv : ndarray, shape (k,)
        Reciprocal speed limits (0 where infinite).
    centre, best_th, best_r : ndarray, shape (n,)
    best_w : ndarray, shape (n, k)
    row : ndarray of int64, shape (n,)
    d : float
        The bracket's half-width (fraction of the segment).
    last : bool
    """
    n, c, k = w.shape
    r = np.empty((c, k))
    for i in range(n):
        cb = 0
        rb = -np.inf
        for j in range(c):
            t = th[i, j] * H[i]
            x = x0[i] + 2.0 * u0[i] * t + kap[i] * t * t
            sq = 0.0 if x <= 0.0 else np.sqrt(x)
            m = -np.inf
            nan = False
            for q in range(k):
                r[j, q] = w[i, j, q] * sq * inv[q]
                if r[j, q] != r[j, q]:
                    nan = True
                elif r[j, q] > m:
                    m = r[j, q]
            if not nan and m > rb:
                rb = m
                cb = j
        if rb > best_r[i]:
            best_th[i] = th[i, cb]
            for q in range(k):
                best_w[i, q] = w[i, cb, q]
            best_r[i] = rb
        if last:
            continue
        if row[i] < 0:
            rw = 0
            for q in range(k):
                if r[0, q] != r[0, q]:
                    rw = q
                    break
                if r[0, q] > r[0, rw]:
                    rw = q
            row[i] = rw
        f0, f1, f2 = r[1, row[i]], r[0, row[i]], r[2, row[i]]
        a_ = th[i, 1] - centre[i]
        b_ = th[i, 2] - centre[i]
        num = b_ * b_ * (f0 - f1) - a_ * a_ * (f2 - f1)
        den = 2.0 * (b_ * (f0 - f1) - a_ * (f2 - f1))
        off = 0.0
        if den != 0.0:
            off = num / den
            if not np.isfinite(off):
                off = 0.0
        centre[i] = min(max(centre[i] + min(max(off, a_), b_), 0.0), 1.0)
