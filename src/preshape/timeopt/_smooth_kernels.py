"""Compiled kernels of the smooth (third-order) time-optimal solver (internal).

The unknowns are ``y = (x_0, u_0, x_1, u_1, ..., x_N, u_N)``: the squared path speed
``x = sd²`` and the path acceleration ``u = sdd`` at the grid points. Segment ``i`` has
one of three kinds (:mod:`preshape.timeopt.smooth` derives them):

* 0, interior: ``u`` linear in ``s`` from ``u_i`` to ``u_{i+1}`` (so ``x`` is quadratic,
  ``du/ds = k = (u_{i+1} - u_i)/h`` and ``du/dt = sd k``);
* 1, a start at rest: ``s(t) = s_0 + j t³/6`` (constant path jerk ``j``), which in ``s``
  is ``u = u_1 θ^(1/3)``, ``x = x_1 θ^(4/3)`` with ``x_1 = 1.5 h u_1``, ``θ = (s - s_0)/h``
  (a path acceleration linear in ``s`` cannot leave rest with zero acceleration: its time
  to cross the segment is infinite);
* 2, an end at rest: the mirror image (``u = u_{N-1} φ^(1/3)``, ``φ = 1 - θ``).

Every quantity at a sample point ``(segment, θ)`` is a function of that segment's four
slots ``(x_i, u_i, x_{i+1}, u_{i+1})``. Every row (second order, speed, third order) is
one linear form in the point's six *features* ``φ = (x, u, sd, j, sd u, sd x)`` (``j =
du/dt``, the path jerk): ``value = w · φ``. :func:`rows_kernel` returns every row's value
and its gradient over the four slots; the interior-point method
(:mod:`preshape.timeopt._smooth_barrier`) works on those with the helpers below.
"""

from __future__ import annotations

import numpy as np
from .._ahead import ahead
from .._jit import njit

#: Number of features per sample point (see the module docstring).
N_FEAT = 6


@njit(cache=True, inline="always")
def _features(y, i, kind, h, th, F, D):
    """Features ``F`` (6,) at ``θ = th`` of segment ``i`` and, if ``D`` has 6 rows, their
    gradients over the slots ``D`` (6, 4). Returns False outside the domain (``x <= 0``
    where the speed's square root is taken, or a rest segment whose end acceleration has
    the wrong sign)."""
    grad = D.shape[0] == 6
    if kind == 0:
        xi = y[2 * i]
        ui = y[2 * i + 1]
        uj = y[2 * i + 3]
        k = (uj - ui) / h
        u = ui + k * th * h
        c1 = h * (2.0 * th - th * th)
        c3 = h * th * th
        x = xi + c1 * ui + c3 * uj
        if not x > 0.0:
            return False
        sd = np.sqrt(x)
        F[0] = x
        F[1] = u
        F[2] = sd
        F[3] = sd * k
        F[4] = sd * u
        F[5] = sd * x
        if grad:
            for r in range(6):
                for c in range(4):
                    D[r, c] = 0.0
            D[0, 0] = 1.0
            D[0, 1] = c1
            D[0, 3] = c3
            D[1, 1] = 1.0 - th
            D[1, 3] = th
            q = 0.5 / sd
            for c in range(4):
                ds = D[0, c] * q
                D[2, c] = ds
                D[3, c] = k * ds
                D[4, c] = u * ds + sd * D[1, c]
                D[5, c] = x * ds + sd * D[0, c]
            D[3, 1] -= sd / h
            D[3, 3] += sd / h
        return True
    if kind == 1:
        p = y[2 * i + 3]
        slot = 3
        phi = th
        sign = 1.0
    else:
        p = -y[2 * i + 1]
        slot = 1
        phi = 1.0 - th
        sign = -1.0
    if not p > 0.0:
        return False
    c13 = phi ** (1.0 / 3.0)
    c43 = phi * c13
    u = sign * p * c13
    x = 1.5 * h * p * c43
    sd = np.sqrt(x)
    j = p * np.sqrt(p) * np.sqrt(1.5 * h) / (3.0 * h)
    F[0] = x
    F[1] = u
    F[2] = sd
    F[3] = j
    F[4] = sd * u
    F[5] = sd * x
    if grad:
        for r in range(6):
            for c in range(4):
                D[r, c] = 0.0
        # d/dp, then the chain d p / d slot = sign
        dx = sign * 1.5 * h * c43
        du = c13                       # d(sign p c13)/d slot = sign * sign * c13
        ds = sign * sd / (2.0 * p)
        D[0, slot] = dx
        D[1, slot] = du
        D[2, slot] = ds
        D[3, slot] = sign * 1.5 * j / p
        D[4, slot] = u * ds + sd * du
        D[5, slot] = x * ds + sd * dx
    return True


@ahead
@njit(cache=True)
def rows_kernel(y, kind, h, pseg, pth, rptr, w, v, g, want):
    """Every row's value ``v`` (R,) and, if ``want``, its gradient ``g`` (R, 4) over its
    segment's slots, written in place.

    Point ``p`` is ``(pseg[p], pth[p])``; its rows are ``rptr[p]:rptr[p + 1]``, row ``r``
    has the weights ``w[r]`` (6,) on the point's features. Returns False (``v`` partly
    written) if a point lies outside the domain."""
    F = np.empty(N_FEAT)
    D = np.empty((N_FEAT, 4)) if want else np.empty((1, 4))
    for p in range(pseg.size):
        i = pseg[p]
        if not _features(y, i, kind[i], h[i], pth[p], F, D):
            return False
        for r in range(rptr[p], rptr[p + 1]):
            acc = 0.0
            for f in range(N_FEAT):
                acc += w[r, f] * F[f]
            v[r] = acc
            if want:
                for c in range(4):
                    acc = 0.0
                    for f in range(N_FEAT):
                        acc += w[r, f] * D[f, c]
                    g[r, c] = acc
    return True


@ahead
@njit(cache=True)
def slacks_kernel(v, lo, hi, c_lo, c_hi):
    """Slacks ``v - lo`` and ``hi - v`` (``inf`` where the bound is absent) in place;
    returns the smallest finite slack."""
    smin = np.inf
    for r in range(v.size):
        a = v[r] - lo[r]
        b = hi[r] - v[r]
        c_lo[r] = a
        c_hi[r] = b
        if a < smin:
            smin = a
        if b < smin:
            smin = b
    return smin


@njit(cache=True)
def log_barrier(c_lo, c_hi, shift):
    """``-sum log(c + shift)`` over the finite slacks (``inf`` if one is not positive).

    The logarithm of products of up to eight slacks at a time (one ``log`` per eight
    terms); a product outside ``[1e-280, 1e280]`` is taken term by term."""
    acc = 0.0
    prod = 1.0
    k = 0
    for r in range(c_lo.size):
        for side in range(2):
            a = c_lo[r] if side == 0 else c_hi[r]
            if a < np.inf:
                a += shift
                if not a > 0.0:
                    return np.inf
                prod *= a
                k += 1
                if k == 8:
                    if 1e-280 < prod < 1e280:
                        acc -= np.log(prod)
                    else:
                        return _log_barrier_terms(c_lo, c_hi, shift)
                    prod = 1.0
                    k = 0
    if k:
        if 1e-280 < prod < 1e280:
            acc -= np.log(prod)
        else:
            return _log_barrier_terms(c_lo, c_hi, shift)
    return acc


@njit(cache=True)
def _log_barrier_terms(c_lo, c_hi, shift):
    acc = 0.0
    for r in range(c_lo.size):
        a = c_lo[r]
        if a < np.inf:
            acc -= np.log(a + shift)
        b = c_hi[r]
        if b < np.inf:
            acc -= np.log(b + shift)
    return acc


@ahead
@njit(cache=True)
def hessian_blocks(rseg, g, W, Hb):
    """``Hb[seg_r] += W_r g_r g_rᵀ`` over the rows (Gauss-Newton blocks, (N, 4, 4))."""
    acc = np.zeros(10)
    cur = -1
    for r in range(rseg.size + 1):
        i = rseg[r] if r < rseg.size else -2
        if i != cur:
            if cur >= 0:
                k = 0
                for a in range(4):
                    for b in range(a, 4):
                        Hb[cur, a, b] += acc[k]
                        if b != a:
                            Hb[cur, b, a] += acc[k]
                        acc[k] = 0.0
                        k += 1
            cur = i
        if r == rseg.size:
            break
        wr = W[r]
        if wr == 0.0:
            continue
        g0 = g[r, 0]
        g1 = g[r, 1]
        g2 = g[r, 2]
        g3 = g[r, 3]
        w0 = wr * g0
        w1 = wr * g1
        w2 = wr * g2
        w3 = wr * g3
        acc[0] += w0 * g0
        acc[1] += w0 * g1
        acc[2] += w0 * g2
        acc[3] += w0 * g3
        acc[4] += w1 * g1
        acc[5] += w1 * g2
        acc[6] += w1 * g3
        acc[7] += w2 * g2
        acc[8] += w2 * g3
        acc[9] += w3 * g3


@ahead
@njit(cache=True)
def jt_vector(rseg, g, rho, out):
    """``out[2 seg_r + a] += rho_r g_r[a]`` (``Jᵀ rho``; ``out`` (2 (N+1),))."""
    for r in range(rseg.size):
        q = rho[r]
        if q == 0.0:
            continue
        base = 2 * rseg[r]
        for a in range(4):
            out[base + a] += q * g[r, a]


@njit(cache=True)
def j_vector(rseg, g, dy, out):
    """``out_r = g_r · dy[2 seg_r : 2 seg_r + 4]`` (``J dy``; ``out`` (R,))."""
    for r in range(rseg.size):
        base = 2 * rseg[r]
        out[r] = (g[r, 0] * dy[base] + g[r, 1] * dy[base + 1] + g[r, 2] * dy[base + 2]
                  + g[r, 3] * dy[base + 3])


@ahead
@njit(cache=True)
def objective_kernel(y, kind, H_seg, want):
    """Duration estimate ``sum 2 h / (sd_i + sd_{i+1})`` (``3 h / sd`` on a rest
    segment: exact there), its gradient (2 (N+1),) and Hessian blocks (N, 4, 4)."""
    N = kind.size
    grad = np.zeros(2 * (N + 1))
    H = np.zeros((N, 4, 4)) if want else np.zeros((1, 4, 4))
    f = 0.0
    for i in range(N):
        h = H_seg[i]
        if kind[i] == 0:
            xa = y[2 * i]
            xb = y[2 * i + 2]
            if xa < 0.0 or xb < 0.0 or xa + xb <= 0.0:
                return np.inf, grad, H
            p = np.sqrt(xa)
            q = np.sqrt(xb)
            den = p + q
            f += 2.0 * h / den
            if want:
                # d/dxa = -h / (den² p); second derivatives by the chain rule
                if p > 0.0:
                    ga = -h / (den * den * p)
                    grad[2 * i] += ga
                    H[i, 0, 0] += h * (2.0 / (den ** 3 * p) + 1.0 / (den * den * p * p)) / (2.0 * p)
                if q > 0.0:
                    gb = -h / (den * den * q)
                    grad[2 * i + 2] += gb
                    H[i, 2, 2] += h * (2.0 / (den ** 3 * q) + 1.0 / (den * den * q * q)) / (2.0 * q)
                if p > 0.0 and q > 0.0:
                    cross = h / (den ** 3 * p * q)
                    H[i, 0, 2] += cross
                    H[i, 2, 0] += cross
        else:
            slot = 2 if kind[i] == 1 else 0
            xv = y[2 * i + slot]
            if xv <= 0.0:
                return np.inf, grad, H
            r = np.sqrt(xv)
            f += 3.0 * h / r
            if want:
                grad[2 * i + slot] += -1.5 * h / (xv * r)
                H[i, slot, slot] += 2.25 * h / (xv * xv * r)
    return f, grad, H

