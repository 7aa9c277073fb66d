"""Compiled kernels of the time-optimal solver (:mod:`preshape.timeopt`).

Plain-array numba functions; the public API and its documentation live in
:mod:`preshape.timeopt`. Notation (per grid point ``i`` and joint ``j``)::

    a u + b x + v sqrt(x)  in  [L, U]

with ``x = sd**2``, ``u = sdd``, ``v = Fv q'`` (viscous friction), and ``L, U`` the torque
limits minus gravity, Coulomb friction and the in-segment safety margin. Segment ``i``
joins grid points ``i`` and ``i + 1`` with ``x_{i+1} = x_i + 2 h u_i`` and must satisfy
the constraints at *both* of its ends with its own ``u_i`` (toppra's "Interpolation").

Every 1-D sub-problem is a set of constraints ``P z² + Q z + R <= tol`` in
``z = sqrt(w) >= 0`` (``w`` is ``x`` or ``y = x_{i+1}``): viscous friction makes the
constraints linear in ``sqrt(w)`` and ``w``, i.e. quadratic in ``z``. The feasible set of
each is an interval or the complement of one, so their intersection can be a union of
intervals (the non-convexity toppra cannot represent); its largest (smallest) point is
``z_hi`` (``z_lo``) or a root of one of the quadratics, found exactly by checking every
candidate. Constraint rows are scaled by the joint's torque scale so ``tol`` is relative.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

from .._ahead import ahead

BIG = 1e12  # cap on x = sd² where nothing limits the speed (rad²/s² per rad²)


@njit(cache=True, inline="always")
def _feasible(P, Q, R, m, z, tol):
    for k in range(m):
        if Q[k] != 0.0 and (P[k] * z + Q[k]) * z + R[k] > tol:
            return False
    return True


def _extreme_z(P, Q, R, m, zlo, zhi, tol, want_max, C, W):
    """Largest (``want_max``) or smallest feasible ``z`` in ``[zlo, zhi]``.

    ``C``, ``W``: scratch arrays of length >= 2 m + 2 (candidates and their rows).
    Returns ``(z, row)``: ``z = -1`` if nothing is feasible; ``row`` is the constraint
    whose root ``z`` is (-1 for an end of the interval).

    The callers pass ``want_max`` as a run-time ``np.bool_``: a literal ``True`` or
    ``False`` would compile one more copy of it, and of :func:`_x_extreme`, per value.
    """
    # rows without a linear term are bounds on w = z²: intersect them first
    rlo = -1
    rhi = -1
    nq = 0
    whi = zhi * zhi
    wlo = zlo * zlo
    for kk in range(m):
        if Q[kk] != 0.0:
            nq += 1
            continue
        p = P[kk]
        r = R[kk]
        if p > 0.0:
            w = (tol - r) / p
            if w < whi:
                whi = w
                rhi = kk
        elif p < 0.0:
            w = (tol - r) / p
            if w > wlo:
                wlo = w
                rlo = kk
        elif r > tol:
            return -1.0, -1
    if whi < 0.0 or not (whi >= wlo):
        return -1.0, -1
    zhi = np.sqrt(whi)
    zlo = np.sqrt(wlo) if wlo > 0.0 else 0.0
    if nq == 0:
        return (zhi, rhi) if want_max else (zlo, rlo)
    C[0] = zlo
    W[0] = rlo
    C[1] = zhi
    W[1] = rhi
    nc = 2
    for kk in range(m):
        p = P[kk]
        q = Q[kk]
        r = R[kk]
        if q == 0.0:
            continue
        if p == 0.0:
            if q != 0.0:
                z = -r / q
                if z > zlo and z < zhi:
                    C[nc] = z
                    W[nc] = kk
                    nc += 1
            continue
        disc = q * q - 4.0 * p * r
        if disc < 0.0:
            continue
        sd = np.sqrt(disc)
        t = -0.5 * (q + sd) if q >= 0.0 else -0.5 * (q - sd)
        z = t / p
        if z > zlo and z < zhi:
            C[nc] = z
            W[nc] = kk
            nc += 1
        if t != 0.0:
            z = r / t
            if z > zlo and z < zhi:
                C[nc] = z
                W[nc] = kk
                nc += 1
    # best-first search over the candidates
    while nc > 0:
        best = 0
        for e in range(1, nc):
            if (C[e] > C[best]) if want_max else (C[e] < C[best]):
                best = e
        z = C[best]
        if _feasible(P, Q, R, m, z, tol):
            return z, W[best]
        nc -= 1
        C[best] = C[nc]
        W[best] = W[nc]
    return -1.0, -1


#: :func:`_extreme_z` compiled once and called by :func:`_x_extreme` and :func:`mvc_kernel`,
#: and inlined into the hot :func:`_y_extreme` (the bisections' feasibility test), the one
#: place where the call's overhead shows in the solve time (about 10 % at N = 8000): each
#: inlined copy costs about a second more of compilation on first use (a cold first plan
#: compiles every kernel it calls).
extreme_z = njit(cache=True)(_extreme_z)
extreme_z_inlined = njit(cache=True, inline="always")(_extreme_z)

NCOEF = 5  # row coefficients: x, y, sqrt(x), sqrt(y), constant
_STORE_MAX = 4_000_000  # most numbers the backward pass stores for the forward one


@ahead
@njit(cache=True)
def const_segments(A, azero):
    """Segments touching a zero-inertia point, shape (N,) bool: they keep a constant u."""
    N1, n = A.shape
    out = np.zeros(N1 - 1, dtype=np.bool_)
    for i in range(N1 - 1):
        for j in range(n):
            if abs(A[i, j]) <= azero[j] or abs(A[i + 1, j]) <= azero[j]:
                out[i] = True
    return out


@njit(cache=True)
def seg_rows(i, A, B, V, U, L, S, azero, h, cst, G, HB, LB):
    """Constraint rows of segment i, ``G[r] . (x, y, sqrt x, sqrt y, 1) <= 0``.

    The path acceleration is linear in s on the segment, ``u0`` at its start (with
    ``x = x_i``) and ``u1`` at its end (with ``y = x_{i+1}``), ``y - x = h (u0 + u1)``.
    Such ``u0, u1`` exist iff each end's interval of accelerations is not empty and
    ``(y - x)/h`` lies in the sum of the two intervals. The interval at an end is bounded
    by ``(T - b w - v sqrt(w))/a`` of every joint with ``a != 0`` (``T`` = the limit on the
    side given by the sign of ``a``); joints at zero inertia bound ``w`` alone. Rows are
    scaled to about a fraction of the torque limit. ``cst[i]``: the segment keeps a
    constant acceleration instead. ``HB``, ``LB``: scratch (2, n, 4).
    Returns the number of rows.
    """
    n = A.shape[1]
    r = 0
    if cst[i]:
        # constant path acceleration u = (y - x)/(2 h), every joint at both ends
        # (toppra's Interpolation scheme)
        k = 0.5 / h
        for j in range(n):
            sj = 1.0 / S[j]
            for sgn in (1.0, -1.0):
                for e in range(2):
                    p = i + e
                    T = U[p, j] if sgn > 0.0 else L[p, j]
                    if not np.isfinite(T):
                        continue
                    ak = A[p, j] * k
                    G[r, 0] = sgn * sj * (-ak + (B[p, j] if e == 0 else 0.0))
                    G[r, 1] = sgn * sj * (ak + (B[p, j] if e == 1 else 0.0))
                    G[r, 2] = sgn * sj * (V[p, j] if e == 0 else 0.0)
                    G[r, 3] = sgn * sj * (V[p, j] if e == 1 else 0.0)
                    G[r, 4] = -sgn * sj * T
                    r += 1
        return r
    for e in range(2):
        p = i + e
        for j in range(n):
            aj = A[p, j]
            HB[e, j, 3] = 0.0
            LB[e, j, 3] = 0.0
            if abs(aj) <= azero[j]:
                # zero inertia: b w + v sqrt(w) in [L, U]
                sj = S[j]
                ci = 0 if e == 0 else 1
                for sgn in (1.0, -1.0):
                    T = U[p, j] if sgn > 0.0 else L[p, j]
                    if not np.isfinite(T):
                        continue
                    for cc in range(NCOEF):
                        G[r, cc] = 0.0
                    G[r, ci] = sgn * B[p, j] / sj
                    G[r, ci + 2] = sgn * V[p, j] / sj
                    G[r, 4] = -sgn * T / sj
                    r += 1
                continue
            Th = U[p, j] if aj > 0.0 else L[p, j]
            Tl = L[p, j] if aj > 0.0 else U[p, j]
            # bound = c0 + c1 w + c2 sqrt(w); [3] = 1 if present
            if np.isfinite(Th):
                HB[e, j, 0] = Th / aj
                HB[e, j, 1] = -B[p, j] / aj
                HB[e, j, 2] = -V[p, j] / aj
                HB[e, j, 3] = 1.0
            if np.isfinite(Tl):
                LB[e, j, 0] = Tl / aj
                LB[e, j, 1] = -B[p, j] / aj
                LB[e, j, 2] = -V[p, j] / aj
                LB[e, j, 3] = 1.0
    ih = 1.0 / h
    for j in range(n):
        for k in range(n):
            w0 = min(abs(A[i, j]), abs(A[i + 1, k])) / max(S[j], S[k])
            # (y - x)/h <= hi0_j(x) + hi1_k(y)
            if HB[0, j, 3] > 0.0 and HB[1, k, 3] > 0.0:
                G[r, 0] = w0 * (-ih - HB[0, j, 1])
                G[r, 1] = w0 * (ih - HB[1, k, 1])
                G[r, 2] = -w0 * HB[0, j, 2]
                G[r, 3] = -w0 * HB[1, k, 2]
                G[r, 4] = -w0 * (HB[0, j, 0] + HB[1, k, 0])
                r += 1
            # lo0_j(x) + lo1_k(y) <= (y - x)/h
            if LB[0, j, 3] > 0.0 and LB[1, k, 3] > 0.0:
                G[r, 0] = w0 * (LB[0, j, 1] + ih)
                G[r, 1] = w0 * (LB[1, k, 1] - ih)
                G[r, 2] = w0 * LB[0, j, 2]
                G[r, 3] = w0 * LB[1, k, 2]
                G[r, 4] = w0 * (LB[0, j, 0] + LB[1, k, 0])
                r += 1
    # each end's interval is not empty: lo_j <= hi_k
    for e in range(2):
        p = i + e
        for j in range(n):
            if LB[e, j, 3] == 0.0:
                continue
            for k in range(n):
                if HB[e, k, 3] == 0.0:
                    continue
                w0 = min(abs(A[p, j]), abs(A[p, k])) / max(S[j], S[k])
                if k == j:
                    # a constant row: the joint's own limits (after the margin) cross
                    if L[p, j] - U[p, j] > 0.0:
                        for cc in range(NCOEF):
                            G[r, cc] = 0.0
                        G[r, 4] = (L[p, j] - U[p, j]) / S[j]
                        r += 1
                    continue
                G[r, 1 - e] = 0.0
                G[r, 3 - e] = 0.0
                G[r, e] = w0 * (LB[e, j, 1] - HB[e, k, 1])
                G[r, 2 + e] = w0 * (LB[e, j, 2] - HB[e, k, 2])
                G[r, 4] = w0 * (LB[e, j, 0] - HB[e, k, 0])
                r += 1
    return r


@njit(cache=True, inline="always")
def _rows_given_x(x, G, m, tol, P, Q, R):
    """Rows in z = sqrt(y) for given x (-1 if a row without y already fails)."""
    rx = np.sqrt(x)
    k = 0
    for r in range(m):
        base = G[r, 0] * x + G[r, 2] * rx + G[r, 4]
        if G[r, 1] == 0.0 and G[r, 3] == 0.0:
            if base > tol:
                return -1
            continue
        P[k] = G[r, 1]
        Q[k] = G[r, 3]
        R[k] = base
        k += 1
    return k


@njit(cache=True, inline="always")
def _rows_given_y(y, G, m, tol, P, Q, R, D):
    """Rows in z = sqrt(x) for given y; ``D[row]``: the row's derivative in y."""
    ry = np.sqrt(y)
    k = 0
    for r in range(m):
        base = G[r, 1] * y + G[r, 3] * ry + G[r, 4]
        if G[r, 0] == 0.0 and G[r, 2] == 0.0:
            if base > tol:
                return -1
            continue
        P[k] = G[r, 0]
        Q[k] = G[r, 2]
        R[k] = base
        d = G[r, 1]
        if G[r, 3] != 0.0:
            d += G[r, 3] / (2.0 * ry) if ry > 0.0 else 1e300 * G[r, 3]
        D[k] = d
        k += 1
    return k


@njit(cache=True)
def _y_extreme(x, ylo, yhi, G, m, tol, want_max, P, Q, R, C, W):
    """Extreme feasible y = x_{i+1} in [ylo, yhi] from x_i = x; -1 if none."""
    k = _rows_given_x(x, G, m, tol, P, Q, R)
    if k < 0:
        return -1.0
    z, row = extreme_z_inlined(P, Q, R, k, np.sqrt(max(ylo, 0.0)), np.sqrt(max(yhi, 0.0)), tol,
                       want_max, C, W)
    return -1.0 if z < 0.0 else z * z


@njit(cache=True)
def _x_extreme(y, xlo, xhi, G, m, tol, want_max, P, Q, R, D, C, W):
    """Extreme feasible x = x_i in [xlo, xhi] reaching y = x_{i+1}; -1 if none.

    Returns ``(x, dgdy)``: ``dgdy`` is the y-derivative of the binding constraint
    (0 when an end of the interval binds).
    """
    k = _rows_given_y(y, G, m, tol, P, Q, R, D)
    if k < 0:
        return -1.0, 0.0
    z, row = extreme_z(P, Q, R, k, np.sqrt(max(xlo, 0.0)), np.sqrt(max(xhi, 0.0)), tol,
                       want_max, C, W)
    if z < 0.0:
        return -1.0, 0.0
    return z * z, (D[row] if row >= 0 else 0.0)


@ahead
@njit(cache=True)
def mvc_kernel(A, B, V, U, L, S, vcap, azero, tol):
    """Maximum velocity curve: largest x at each point with some u satisfying its limits.

    Returns x_max, shape (N+1,) (``BIG`` where unlimited, -1 where even x = 0 fails).
    """
    N1, n = A.shape
    mmax = 2 * n * n + 2 * n
    P = np.empty(mmax)
    Q = np.empty(mmax)
    R = np.empty(mmax)
    C = np.empty(2 * mmax + 2)
    W = np.empty(2 * mmax + 2, dtype=np.int64)
    out = np.empty(N1)
    for i in range(N1):
        m = np.int64(0)   # not the literal 0: extreme_z would be compiled for it too
        for j in range(n):
            aj = A[i, j]
            sj = S[j]
            if abs(aj) <= azero[j]:
                # zero inertia: a constraint on x alone
                if np.isfinite(U[i, j]):
                    P[m] = B[i, j] / sj
                    Q[m] = V[i, j] / sj
                    R[m] = -U[i, j] / sj
                    m += 1
                if np.isfinite(L[i, j]):
                    P[m] = -B[i, j] / sj
                    Q[m] = -V[i, j] / sj
                    R[m] = L[i, j] / sj
                    m += 1
                continue
            # lower bound of u from joint j: (T - B x - V z)/a
            T = L[i, j] if aj > 0 else U[i, j]
            if not np.isfinite(T):
                continue
            for kk in range(n):
                if kk == j:
                    continue
                ak = A[i, kk]
                if abs(ak) <= azero[kk]:
                    continue
                Sk = U[i, kk] if ak > 0 else L[i, kk]
                if not np.isfinite(Sk):
                    continue
                w = min(abs(aj), abs(ak)) / max(sj, S[kk])
                P[m] = w * (-B[i, j] / aj + B[i, kk] / ak)
                Q[m] = w * (-V[i, j] / aj + V[i, kk] / ak)
                R[m] = w * (T / aj - Sk / ak)
                m += 1
        zhi = np.sqrt(min(vcap[i], BIG))
        z, row = extreme_z(P, Q, R, m, 0.0, zhi, tol, np.bool_(True), C, W)
        out[i] = -1.0 if z < 0.0 else z * z
    return out


@njit(cache=True)
def _exists_y(x, ylo, yhi, G, m, tol, P, Q, R, C, W):
    return _y_extreme(x, ylo, yhi, G, m, tol, np.bool_(True), P, Q, R, C, W) >= 0.0


@njit(cache=True)
def _bisect(xa, xb, ylo, yhi, G, m, tol, P, Q, R, C, W):
    """Boundary between feasible xa and infeasible xb (either order)."""
    for _ in range(60):
        if abs(xb - xa) <= 1e-10 * (1e-3 + abs(xa)):
            break
        xm = 0.5 * (xa + xb)
        if _exists_y(xm, ylo, yhi, G, m, tol, P, Q, R, C, W):
            xa = xm
        else:
            xb = xm
    return xa


@njit(cache=True)
def _seg_mvc(ylo, yhi, cap, G, m, rx, ry, al, be, ga):
    """Largest x_i of the segment with some x_{i+1} in [ylo, yhi], the sqrt terms frozen
    at ``sqrt(x) = rx``, ``sqrt(y) = ry`` (exact without viscous friction).

    Every row is ``alpha x + beta y + gamma <= 0``; rows with beta > 0 bound y from
    above, beta < 0 from below; each (lower, upper) pair bounds x. Returns (x, y) or
    (-1, -1) when no x in [0, cap] is feasible.
    """
    r = 0
    for p in range(m):
        al[r] = G[p, 0]
        be[r] = G[p, 1]
        ga[r] = G[p, 2] * rx + G[p, 3] * ry + G[p, 4]
        r += 1
    al[r] = 0.0
    be[r] = 1.0
    ga[r] = -yhi
    r += 1
    al[r] = 0.0
    be[r] = -1.0
    ga[r] = ylo
    r += 1
    xmax = cap
    xmin = 0.0
    # rows -> y bounds m + n x (stored in al = n, ga = m; be keeps the sign)
    for p in range(r):
        if be[p] == 0.0:
            if al[p] > 0.0:
                xmax = min(xmax, -ga[p] / al[p])
            elif al[p] < 0.0:
                xmin = max(xmin, -ga[p] / al[p])
            continue
        inv = 1.0 / be[p]
        ga[p] = -ga[p] * inv
        al[p] = -al[p] * inv
    for p in range(r):
        if be[p] >= 0.0:
            continue
        for q in range(r):
            if be[q] <= 0.0:
                continue
            d = al[p] - al[q]
            if d > 0.0:
                xmax = min(xmax, (ga[q] - ga[p]) / d)
            elif d < 0.0:
                xmin = max(xmin, (ga[q] - ga[p]) / d)
    if xmax < xmin:
        return -1.0, -1.0
    y = np.inf
    for q in range(r):
        if be[q] > 0.0:
            y = min(y, ga[q] + al[q] * xmax)
    return xmax, y



@njit(cache=True)
def _static_ok(U, L, S, i, tol):
    for j in range(U.shape[1]):
        if U[i, j] < -tol * S[j] or L[i, j] > tol * S[j]:
            return False
    return True


@ahead
@njit(cache=True)
def backward_kernel(A, B, V, U, L, S, azero, cst, xcap, x_end, H, tol, redo, lo_prev, hi_prev,
                    nb_prev, GS, MS):
    """Controllable sets K_i = [lo_i, hi_i] from the end (x_N = x_end).

    Returns (lo, hi, fail, n_bisect, nb, GS, MS): fail = -1 on success, else the index of
    the first stage (from the end) whose controllable set is empty; ``nb[i]``: the
    bisections of stage i; ``GS[i], MS[i]``: the rows of segment i for the forward pass
    (empty when they would take more than _STORE_MAX numbers, then rebuilt there).

    A re-solve on the same grid passes the previous pass's ``lo_prev``, ``hi_prev``,
    ``nb_prev``, ``GS``, ``MS`` (updated in place) and ``redo``, the segments whose
    inputs (bounds at either end, cap, constant-acceleration flag) changed: a stage whose
    segment is not in ``redo`` and whose next set is unchanged has the previous result
    (the pass is a recurrence, so this is exactly what recomputing it gives). A first
    solve passes ``redo`` all True and empty ``GS``, ``MS``.
    """
    N1, n = A.shape
    N = N1 - 1
    mmax = 4 * n * n + 4 * n
    G = np.empty((mmax, NCOEF))
    if GS.shape[0] != N or GS.shape[1] != mmax:
        store = N * mmax * NCOEF <= _STORE_MAX
        GS = np.empty((N if store else 0, mmax, NCOEF))
        MS = np.zeros(N if store else 0, dtype=np.int64)
    store = GS.shape[0] == N
    nb = np.zeros(N, dtype=np.int64)
    HB = np.empty((2, n, 4))
    LB = np.empty((2, n, 4))
    P = np.empty(mmax)
    Q = np.empty(mmax)
    R = np.empty(mmax)
    D = np.empty(mmax)
    C = np.empty(2 * mmax + 2)
    W = np.empty(2 * mmax + 2, dtype=np.int64)
    lo = np.zeros(N1)
    hi = np.zeros(N1)
    lo[N] = x_end
    hi[N] = x_end
    nbis = 0
    ok_next = _static_ok(U, L, S, N, tol)
    al = np.empty(mmax + 2)
    be = np.empty(mmax + 2)
    ga = np.empty(mmax + 2)
    has_v = False
    for i in range(N1):
        for j in range(n):
            if V[i, j] != 0.0:
                has_v = True
    for i in range(N - 1, -1, -1):
        ylo = lo[i + 1]
        yhi = hi[i + 1]
        ok_here = _static_ok(U, L, S, i, tol)
        if not redo[i] and ylo == lo_prev[i + 1] and yhi == hi_prev[i + 1]:
            lo[i] = lo_prev[i]
            hi[i] = hi_prev[i]
            nb[i] = nb_prev[i]
            nbis += nb[i]
            ok_next = ok_here
            continue
        nb0 = nbis
        if store:
            G = GS[i]
        m = seg_rows(i, A, B, V, U, L, S, azero, H[i], cst, G, HB, LB)
        if store:
            MS[i] = m
        cap = xcap[i]
        # ---- upper end: decelerate as hard as possible onto hi_{i+1}
        x1, dgdy = _x_extreme(yhi, 0.0, cap, G, m, tol, np.bool_(True), P, Q, R, D, C, W)
        if x1 >= 0.0 and (x1 >= cap * (1.0 - 1e-10) or dgdy <= 0.0):
            h = x1
        else:
            # a smaller x_{i+1} allows a larger x_i: the tip of the segment's feasible
            # region, in closed form with the sqrt terms frozen (fixed-point steps; exact
            # in one step without viscous friction), confirmed by the exact test and
            # taken 1e-9 (relative) inside
            xg = max(x1, 0.0)
            yg = yhi
            xs = -1.0
            for _ in range(6):
                xn, yn = _seg_mvc(ylo, yhi, cap, G, m, np.sqrt(max(xg, 0.0)),
                                  np.sqrt(max(yg, 0.0)), al, be, ga)
                if xn < 0.0:
                    break
                done = abs(xn - xs) <= 1e-12 * (1.0 + xn) or not has_v
                xs = xn
                xg = xn
                yg = yn
                if done:
                    break
            h = -1.0
            if xs >= cap * (1.0 - 1e-12) and _exists_y(cap, ylo, yhi, G, m, tol, P, Q, R, C, W):
                h = cap
            elif xs >= 0.0:
                xt = min(xs, cap) * (1.0 - 1e-9)
                if xt >= max(x1, 0.0) and _exists_y(xt, ylo, yhi, G, m, tol, P, Q, R, C, W):
                    h = xt
            if h < 0.0:
                # not confirmed: bisection from a feasible point
                xa = x1
                if xa < 0.0:
                    for t in range(0, 17):
                        yy = ylo + (yhi - ylo) * t / 16.0
                        xa, dgdy = _x_extreme(yy, 0.0, cap, G, m, tol, np.bool_(True), P, Q, R, D, C, W)
                        if xa >= 0.0:
                            break
                if xa < 0.0:
                    return lo, hi, i, nbis, nb, GS, MS
                h = _bisect(xa, cap, ylo, yhi, G, m, tol, P, Q, R, C, W)
                nbis += 1
        hi[i] = h
        # ---- lower end
        if ylo == 0.0 and ok_here and ok_next:
            lo[i] = 0.0
        elif _exists_y(0.0, ylo, yhi, G, m, tol, P, Q, R, C, W):
            lo[i] = 0.0
        else:
            x3, dgdy = _x_extreme(ylo, 0.0, h, G, m, tol, np.bool_(False), P, Q, R, D, C, W)
            if x3 < 0.0:
                x3 = h
            dx = 1e-9 * (1.0 + x3)
            if x3 - dx > 0.0 and _exists_y(x3 - dx, ylo, yhi, G, m, tol, P, Q, R, C, W):
                lo[i] = _bisect(x3 - dx, 0.0, ylo, yhi, G, m, tol, P, Q, R, C, W)
                nbis += 1
            else:
                lo[i] = x3
        nb[i] = nbis - nb0
        ok_next = ok_here
    return lo, hi, -1, nbis, nb, GS, MS


@ahead
@njit(cache=True)
def forward_kernel(A, B, V, U, L, S, azero, cst, lo, hi, x_start, H, tol, GS, MS, redo, lo_prev,
                   hi_prev, x_prev):
    """Greedy forward pass: at each stage the largest x_{i+1} inside K_{i+1}.

    ``GS, MS``: the rows stored by :func:`backward_kernel` (rebuilt if empty). Returns
    (x, fail): fail = -1 on success, else the stage with no feasible successor. A
    re-solve passes the previous sets and motion (``lo_prev``, ``hi_prev``, ``x_prev``)
    and ``redo`` as :func:`backward_kernel`: a stage not in ``redo`` from the previous
    ``x_i`` into the previous set keeps the previous ``x_{i+1}``.
    """
    N1, n = A.shape
    N = N1 - 1
    mmax = 4 * n * n + 4 * n
    G = np.empty((mmax, NCOEF))
    HB = np.empty((2, n, 4))
    LB = np.empty((2, n, 4))
    P = np.empty(mmax)
    Q = np.empty(mmax)
    R = np.empty(mmax)
    C = np.empty(2 * mmax + 2)
    W = np.empty(2 * mmax + 2, dtype=np.int64)
    x = np.zeros(N1)
    x[0] = x_start
    for i in range(N):
        if (not redo[i] and x[i] == x_prev[i] and lo[i + 1] == lo_prev[i + 1]
                and hi[i + 1] == hi_prev[i + 1]):
            x[i + 1] = x_prev[i + 1]
            continue
        if MS.size == N:
            G = GS[i]
            m = MS[i]
        else:
            m = seg_rows(i, A, B, V, U, L, S, azero, H[i], cst, G, HB, LB)
        y = _y_extreme(x[i], lo[i + 1], hi[i + 1], G, m, tol, np.bool_(True), P, Q, R, C, W)
        if y < 0.0:
            # numerical slack: retry with a looser tolerance before giving up
            y = _y_extreme(x[i], lo[i + 1], hi[i + 1], G, m, 100.0 * tol, np.bool_(True), P, Q, R, C,
                           W)
            if y < 0.0:
                return x, i
        x[i + 1] = y
    return x, -1
