"""Compiled inner loops of the simulated plant (numba, plain-array arguments).

Everything here works on plain float64 arrays; :mod:`preshape.plants.simulated` builds
them from the robot, the controller and the unmodeled dynamics and documents the model.
One call of :func:`simulate_batch` runs a whole batch of references (shape
``(n_batch, n_steps, n_joints)``) through the closed loop.

State integrated over each hold interval (flat vector ``x`` of length ``4 n``)::

    x = [q (rad), qd (rad/s), tau_a (N·m, lagged motor torque), I (rad·s, integral of e)]

Integration: ``nsub`` classical RK4 substeps per control interval. Coulomb friction is
handled by a per-joint mode (``+1``/``-1`` sliding, ``0`` stuck): within a mode the
right-hand side is smooth; a sliding joint whose velocity crosses zero inside a substep
is stopped exactly at the crossing (located by Illinois regula falsi on the RK4 step
length), then the stick rule decides: it stays stuck while the torque needed to hold it
is within its Coulomb level, otherwise it slides on in the direction of the net torque.
A stuck joint breaks away (checked at every substep end) as soon as the holding torque
exceeds the Coulomb level; the acceleration is continuous there.

Performance notes: numba does not inline calls between jitted functions and every call
pays for its array arguments, so parameters travel packed in one vector ``P``
(:func:`pack`) and scratch in one vector ``W``; the hot case (planar two-joint arm, digital
law) takes :mod:`preshape.plants.kernels_planar`, scalar code in one function. The general path
(any joint count, continuous laws, the Python-callback robot) computes the same model.
:func:`simulate_batch_parallel` spreads the runs of a batch over numba's threads.

Robot models (``model``): 0 planar serial arm (relative coordinates), 1 planar
parallelogram arm (absolute coordinates), 2 any robot, through a Python callback
(``_GENERIC``, set by the plant for the duration of one call).

Controller laws (``law``), gain row ``j`` (8 values) of joint ``j`` in ``P``:

* 0 PD: ``kp, kv, deriv`` (deriv 0 = backward difference, 1 = ``yd - qd_m``);
* 1 PositionServo: ``kp, kv, backward`` (``backward`` 1: the velocity is the backward
  difference of the measured positions, ``0`` at ``k = 0``);
* 2 PID: ``kp, ki, kd, deriv``;
* 3 DDACascade: ``kp, kv, kdc, kva, kt, kfb, counts_per_rad, deriv``;
* 4 industrial PID: ``kp, ki, kd, alpha, kff`` (``alpha``: derivative low-pass pole
  ``exp(-dt / T_f)``; ``kff``: velocity feed-forward, N·m·s/rad);
* 5 discrete transfer function: coefficient rows ``tf_b[j]``, ``tf_a[j]`` (equal length);
* 10 continuous law: ``tau = kp (y - q) + kd (yd - qd) + ki I - kb qd`` with
  ``gains[j] = kp, kd, ki, kb`` and ``y(t)`` the cubic Hermite interpolant of the
  reference samples.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import numpy as np
from numba import objmode, prange

from .._jit import njit

from .kernels_planar import planar2_breakaway, rk4_planar2
from ._layout import (B_B, B_COUL, B_ROTOR, B_TLIM, B_U, B_VISC, B_Y0, B_Y1, B_YD0, B_YD1,
                     H_DT, H_LAG, H_LAW, H_MODEL, HEAD, LAW_CONT, LAW_DDA, LAW_INDUSTRIAL, LAW_PD,
                     LAW_PID, LAW_SERVO, NBLOCK, NG, block_offset, planar2)

#: A robot model for model 2: ``(q, qd)``, each shape (n_joints,), to ``(M, h + g)``.
DynamicsCallback = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

# Python callback for model 2: a list holding a function (q, qd) -> (M, h).
_GENERIC: list = [None]


_MAX_EVENTS_PER_SUBSTEP = 8


def _generic_dynamics(q, qd):
    return _GENERIC[0](q, qd)


@contextlib.contextmanager
def generic_dynamics(dyn: DynamicsCallback | None) -> Iterator[None]:
    """Use ``dyn(q, qd) -> (M, h)`` as robot model 2 during the ``with`` block.

    Parameters
    ----------
    dyn : callable
        ``(q, qd)``, each shape (n_joints,), to the mass matrix (n_joints, n_joints) and the
        bias ``h + g`` (n_joints,).
    """
    _GENERIC[0] = dyn
    try:
        yield
    finally:
        _GENERIC[0] = None


@njit(cache=True)
def _dynamics_callback(n, x, W):
    """Model 2: ``M`` and ``h`` (into ``W``) from the Python callback in ``_GENERIC``."""
    with objmode(Mo="float64[:,:]", ho="float64[:]"):
        Mo, ho = _generic_dynamics(x[:n].copy(), x[n:2 * n].copy())
    for i in range(n):
        W[n * n + i] = ho[i]
        for j in range(n):
            W[i * n + j] = Mo[i, j]


@njit(cache=True)
def _dynamics(P, n, x, W):
    """Mass matrix (``W[0:n*n]``, row major) and bias ``h + g`` (``W[n*n:n*n+n]``) at ``x``."""
    model = int(P[H_MODEL])
    if model == 2:
        _dynamics_callback(n, x, W)
    else:
        W[0], W[1], W[3], h0, h1 = planar2(model, P[5], P[6], P[7], P[8], P[9],
                                           x[0], x[1], x[2], x[3])
        W[2] = W[1]
        W[4] = h0
        W[5] = h1
    o = block_offset(n, B_ROTOR)
    for i in range(n):
        W[i * n + i] += P[o + i]


@njit(cache=True)
def _solve_free(P, n, mode, W):
    """``qdd`` (``W`` slot 4) from ``M qdd = rhs`` with ``qdd_j = 0`` for stuck joints.

    Scratch layout of ``W``: M (n*n), h, tc, rhs, qdd (n each), A (n*n), b (n).
    """
    oc = block_offset(n, B_COUL)
    iM, irhs, iqdd = 0, n * n + 2 * n, n * n + 3 * n
    iA, ib = n * n + 4 * n, 2 * n * n + 4 * n
    if n == 2 and (mode[0] != 0 or P[oc] == 0.0) and (mode[1] != 0 or P[oc + 1] == 0.0):
        det = W[0] * W[3] - W[1] * W[2]
        W[iqdd] = (W[3] * W[irhs] - W[1] * W[irhs + 1]) / det
        W[iqdd + 1] = (W[0] * W[irhs + 1] - W[2] * W[irhs]) / det
        return
    m = 0
    for i in range(n):
        if mode[i] != 0 or P[oc + i] == 0.0:
            W[ib + m] = W[irhs + i]
            mm = 0
            for j in range(n):
                if mode[j] != 0 or P[oc + j] == 0.0:
                    W[iA + m * n + mm] = W[iM + i * n + j]
                    mm += 1
            m += 1
    # Gaussian elimination with partial pivoting on the free block (m x m, row stride n).
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(W[iA + r * n + c]) > abs(W[iA + p * n + c]):
                p = r
        if p != c:
            for k in range(m):
                tmp = W[iA + c * n + k]
                W[iA + c * n + k] = W[iA + p * n + k]
                W[iA + p * n + k] = tmp
            tmp = W[ib + c]
            W[ib + c] = W[ib + p]
            W[ib + p] = tmp
        for r in range(c + 1, m):
            f = W[iA + r * n + c] / W[iA + c * n + c]
            for k in range(c, m):
                W[iA + r * n + k] -= f * W[iA + c * n + k]
            W[ib + r] -= f * W[ib + c]
    for c in range(m - 1, -1, -1):
        acc = W[ib + c]
        for k in range(c + 1, m):
            acc -= W[iA + c * n + k] * W[ib + k]
        W[ib + c] = acc / W[iA + c * n + c]
    m = 0
    for i in range(n):
        if mode[i] != 0 or P[oc + i] == 0.0:
            W[iqdd + i] = W[ib + m]
            m += 1
        else:
            W[iqdd + i] = 0.0


@njit(cache=True)
def _hermite(P, n, j, u):
    """Reference ``y, yd`` of joint ``j`` at interval fraction ``u`` (cubic Hermite)."""
    hh = P[H_DT]
    y0 = P[block_offset(n, B_Y0) + j]
    y1 = P[block_offset(n, B_Y1) + j]
    yd0 = P[block_offset(n, B_YD0) + j]
    yd1 = P[block_offset(n, B_YD1) + j]
    u2 = u * u
    u3 = u2 * u
    y = ((2 * u3 - 3 * u2 + 1) * y0 + (u3 - 2 * u2 + u) * hh * yd0 + (-2 * u3 + 3 * u2) * y1
         + (u3 - u2) * hh * yd1)
    yd = ((6 * u2 - 6 * u) / hh * y0 + (3 * u2 - 4 * u + 1) * yd0 + (-6 * u2 + 6 * u) / hh * y1
          + (3 * u2 - 2 * u) * yd1)
    return y, yd


@njit(cache=True)
def _command(P, n, x, frac, W, clip):
    """Commanded torque (``W`` slot ``tc``) at state ``x`` and interval fraction ``frac``."""
    law = int(P[H_LAW])
    itc = n * n + n
    og = HEAD + NBLOCK * n
    ou, ob, ol = block_offset(n, B_U), block_offset(n, B_B), block_offset(n, B_TLIM)
    for j in range(n):
        q = x[j]
        qd = x[n + j]
        if law == LAW_CONT:
            y, yd = _hermite(P, n, j, frac)
            g = og + NG * j
            t = P[g] * (y - q) + P[g + 1] * (yd - qd) + P[g + 2] * x[3 * n + j] - P[g + 3] * qd
        else:
            t = P[ou + j] - P[ob + j] * qd
        if clip:
            lim = P[ol + j]
            if t > lim:
                t = lim
            elif t < -lim:
                t = -lim
        W[itc + j] = t


@njit(cache=True)
def _deriv(P, n, x, frac, mode, dx, W):
    """Time derivative ``dx`` of the state ``x`` (``W``: scratch, see :func:`_solve_free`)."""
    lag = P[H_LAG]
    law = int(P[H_LAW])
    itc, irhs, iqdd = n * n + n, n * n + 2 * n, n * n + 3 * n
    oc, ov = block_offset(n, B_COUL), block_offset(n, B_VISC)
    _command(P, n, x, frac, W, True)
    _dynamics(P, n, x, W)
    for j in range(n):
        ta = x[2 * n + j] if lag > 0.0 else W[itc + j]
        f = P[ov + j] * x[n + j]
        if mode[j] != 0:
            f += P[oc + j] * mode[j]
        W[irhs + j] = ta - W[n * n + j] - f
    _solve_free(P, n, mode, W)
    for j in range(n):
        stuck = mode[j] == 0 and P[oc + j] > 0.0
        dx[j] = 0.0 if stuck else x[n + j]
        dx[n + j] = W[iqdd + j]
        dx[2 * n + j] = (W[itc + j] - x[2 * n + j]) / lag if lag > 0.0 else 0.0
        if law == LAW_CONT:
            y, _yd = _hermite(P, n, j, frac)
            dx[3 * n + j] = y - x[j]
        else:
            dx[3 * n + j] = 0.0


@njit(cache=True)
def _rk4(P, n, x, frac, dfrac, h, mode, xn, S, W):
    """One RK4 step of length ``h`` (s) from ``x`` (at fraction ``frac``) into ``xn``.

    ``S`` holds the stage scratch: k1, k2, k3, k4, xt (each of length ``x.size``).
    """
    if n == 2 and P[H_MODEL] != 2.0 and P[H_LAW] != LAW_CONT:
        rk4_planar2(P, x, h, mode, xn)
        return
    m = x.size
    k1, k2, k3, k4, xt = S[0], S[1], S[2], S[3], S[4]
    _deriv(P, n, x, frac, mode, k1, W)
    for i in range(m):
        xt[i] = x[i] + 0.5 * h * k1[i]
    _deriv(P, n, xt, frac + 0.5 * dfrac, mode, k2, W)
    for i in range(m):
        xt[i] = x[i] + 0.5 * h * k2[i]
    _deriv(P, n, xt, frac + 0.5 * dfrac, mode, k3, W)
    for i in range(m):
        xt[i] = x[i] + h * k3[i]
    _deriv(P, n, xt, frac + dfrac, mode, k4, W)
    for i in range(m):
        xn[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def _update_modes(P, n, x, frac, mode, W, dx, only):
    """Stick/slip decision for stuck joints (or joint ``only`` just stopped, ``only >= 0``).

    The holding torque of a stuck joint is ``rhs_j - (M qdd)_j`` with the stuck joints'
    accelerations constrained to zero.
    """
    oc = block_offset(n, B_COUL)
    irhs, iqdd = n * n + 2 * n, n * n + 3 * n
    if only >= 0:
        mode[only] = 0
    _deriv(P, n, x, frac, mode, dx, W)
    for j in range(n):
        if P[oc + j] > 0.0 and mode[j] == 0 and (only < 0 or j == only):
            hold = W[irhs + j]
            for i in range(n):
                hold -= W[j * n + i] * W[iqdd + i]
            if hold > P[oc + j]:
                mode[j] = 1
            elif hold < -P[oc + j]:
                mode[j] = -1


@njit(cache=True)
def _substep(P, n, x, frac, dfrac, h, mode, S, W):
    """Advance ``x`` by ``h`` s, stopping at velocity zero crossings of sliding joints.

    ``S`` rows: k1, k2, k3, k4, xt, xn, xs, dx.
    """
    xn, xs, dx = S[5], S[6], S[7]
    oc = block_offset(n, B_COUL)
    remaining = 1.0
    fr = frac
    for _ in range(_MAX_EVENTS_PER_SUBSTEP):
        hr = remaining * h
        dfr = remaining * dfrac
        _rk4(P, n, x, fr, dfr, hr, mode, xn, S, W)
        jc = -1
        th = 2.0
        has_stuck = False
        for j in range(n):
            if P[oc + j] > 0.0:
                if mode[j] == 0:
                    has_stuck = True
                else:
                    v0 = x[n + j]
                    v1 = xn[n + j]
                    if mode[j] * v0 > 0.0 and mode[j] * v1 < 0.0:
                        tj = v0 / (v0 - v1)
                        if tj < th:
                            th = tj
                            jc = j
        if jc < 0:
            for i in range(x.size):
                x[i] = xn[i]
            if has_stuck:
                _update_modes(P, n, x, fr + dfr, mode, W, dx, -1)
            return
        # Locate the crossing of joint jc: Illinois regula falsi on theta in (0, 1).
        a, fa = 0.0, x[n + jc]
        b, fb = 1.0, xn[n + jc]
        side = 0
        for _it in range(40):
            _rk4(P, n, x, fr, th * dfr, th * hr, mode, xs, S, W)
            fth = xs[n + jc]
            if abs(fth) < 1e-13 or (b - a) < 1e-14:
                break
            if (fth > 0.0) == (fa > 0.0):
                a, fa = th, fth
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb = th, fth
                if side == 1:
                    fa *= 0.5
                side = 1
            th = (a * fb - b * fa) / (fb - fa)
        for i in range(x.size):
            x[i] = xs[i]
        x[n + jc] = 0.0
        fr = fr + th * dfr
        remaining = remaining * (1.0 - th)
        _update_modes(P, n, x, fr, mode, W, dx, jc)
        if remaining <= 1e-15:
            return


@njit(cache=True)
def _simulate_one(P0, tf_b, tf_a, nsub, Y, YD, K, q0, ypre, cpr, delay, Q, QD, QM, QDM, TAU,
                  sat_count, sat_first, sat_max):
    n = q0.size
    P = P0.copy()
    nx = 4 * n
    dt = P[H_DT]
    law = int(P[H_LAW])
    lag = P[H_LAG]
    og = HEAD + NBLOCK * n
    ou, ob, ol = block_offset(n, B_U), block_offset(n, B_B), block_offset(n, B_TLIM)
    oy0, oy1 = block_offset(n, B_Y0), block_offset(n, B_Y1)
    oyd0, oyd1 = block_offset(n, B_YD0), block_offset(n, B_YD1)
    oc = block_offset(n, B_COUL)
    x = np.zeros(nx)
    for j in range(n):
        x[j] = q0[j]
    mode = np.zeros(n, dtype=np.int64)
    for j in range(n):
        if P[oc + j] == 0.0:
            mode[j] = 1
    W = np.zeros(2 * n * n + 5 * n)
    S = np.zeros((8, nx))
    itc = n * n + n
    ubuf = np.zeros((delay + 1, n))
    e_prev = np.zeros(n)
    qm_prev = np.zeros(n)
    integ = np.zeros(n)
    dfilt = np.zeros(n)
    L = tf_b.shape[1]
    e_hist = np.zeros((n, L))
    u_hist = np.zeros((n, L))
    sat_flag = np.zeros(n, dtype=np.bool_)
    for j in range(n):
        P[ob + j] = 0.0
        if law == LAW_DDA:
            g = og + NG * j
            P[ob + j] = P[g + 4] * P[g + 3] * P[g + 5]
    limited = False
    for j in range(n):
        if P[ol + j] < np.inf:
            limited = True
    h = dt / nsub
    dfrac = 1.0 / nsub
    fast = n == 2 and P[H_MODEL] != 2.0 and law != LAW_CONT
    xn = np.zeros(nx)
    for k in range(K):
        tk = k * dt
        # ---- measurement at t_k
        for j in range(n):
            Q[k, j] = x[j]
            QD[k, j] = x[n + j]
            qm = np.rint(x[j] * cpr) / cpr if cpr > 0.0 else x[j]
            QM[k, j] = qm
            if cpr > 0.0:
                QDM[k, j] = 0.0 if k == 0 else (qm - qm_prev[j]) / dt
            else:
                QDM[k, j] = x[n + j]
        # ---- digital law at t_k
        if law != LAW_CONT:
            slot = k % (delay + 1) if delay > 0 else 0
            for j in range(n):
                e = Y[k, j] - QM[k, j]
                if k == 0:  # e_{-1}: the reference the robot rested under (controllers.py)
                    e_prev[j] = ypre[j] - QM[0, j]
                g = og + NG * j
                if law == LAW_PD:
                    de = (e - e_prev[j]) / dt if P[g + 2] == 0.0 else YD[k, j] - QDM[k, j]
                    u = P[g] * e + P[g + 1] * de
                elif law == LAW_SERVO:  # feedback "backward": the measured positions' difference
                    v = QDM[k, j] if P[g + 2] == 0.0 else (
                        0.0 if k == 0 else (QM[k, j] - qm_prev[j]) / dt)
                    u = P[g] * e - P[g + 1] * v
                elif law == LAW_PID:
                    integ[j] += e * dt
                    de = (e - e_prev[j]) / dt if P[g + 3] == 0.0 else YD[k, j] - QDM[k, j]
                    u = P[g] * e + P[g + 1] * integ[j] + P[g + 2] * de
                elif law == LAW_DDA:
                    ec = e * P[g + 6]
                    if P[g + 7] == 0.0:
                        dec = (e - e_prev[j]) * P[g + 6] / dt
                    else:
                        dec = (YD[k, j] - QDM[k, j]) * P[g + 6]
                    u = P[g + 4] * P[g + 3] * P[g + 2] * (P[g] * ec + P[g + 1] * dec)
                elif law == LAW_INDUSTRIAL:
                    integ[j] += e * dt
                    dfilt[j] = P[g + 3] * dfilt[j] + (1.0 - P[g + 3]) * (e - e_prev[j]) / dt
                    u = P[g] * e + P[g + 1] * integ[j] + P[g + 2] * dfilt[j] + P[g + 4] * YD[k, j]
                    # anti-windup (conditional integration): no integration while the
                    # output saturates in the direction of the error
                    if abs(u) > P[ol + j] and u * e > 0.0:
                        integ[j] -= e * dt
                        u -= P[g + 1] * e * dt
                else:  # LAW_DTF: a0 u_k = sum b_i e_{k-i} - sum_{i>=1} a_i u_{k-i}
                    for i in range(L - 1, 0, -1):
                        e_hist[j, i] = e_hist[j, i - 1]
                        u_hist[j, i] = u_hist[j, i - 1]
                    e_hist[j, 0] = e
                    acc = 0.0
                    for i in range(L):
                        acc += tf_b[j, i] * e_hist[j, i]
                    for i in range(1, L):
                        acc -= tf_a[j, i] * u_hist[j, i]
                    u = acc / tf_a[j, 0]
                    u_hist[j, 0] = u
                e_prev[j] = e
                qm_prev[j] = QM[k, j]
                # computation delay: apply the command of sample k - delay (zero before)
                if delay == 0:
                    P[ou + j] = u
                    continue
                ubuf[slot, j] = u
                if k >= delay:
                    P[ou + j] = ubuf[(k - delay) % (delay + 1), j]
                else:
                    P[ou + j] = 0.0
        # ---- interval data
        k1 = k + 1 if k + 1 < K else k
        for j in range(n):
            P[oy0 + j] = Y[k, j]
            P[oy1 + j] = Y[k1, j]
            P[oyd0 + j] = YD[k, j]
            P[oyd1 + j] = YD[k1, j]
        if law == LAW_CONT:
            _command(P, n, x, 0.0, W, True)
            for j in range(n):
                TAU[k, j] = x[2 * n + j] if lag > 0.0 else W[itc + j]
        else:
            for j in range(n):
                t = min(max(P[ou + j] - P[ob + j] * x[n + j], -P[ol + j]), P[ol + j])
                TAU[k, j] = x[2 * n + j] if lag > 0.0 else t
        # the held command changed at t_k: stuck joints may break away right here
        if fast:
            if (mode[0] == 0 and P[oc] > 0.0) or (mode[1] == 0 and P[oc + 1] > 0.0):
                planar2_breakaway(P, x, mode)
        else:
            for j in range(n):
                if mode[j] == 0 and P[oc + j] > 0.0:
                    _update_modes(P, n, x, 0.0, mode, W, S[7], -1)
                    break
        if k == K - 1:
            break
        for j in range(n):
            sat_flag[j] = False
        fr = 0.0
        for _i in range(nsub):
            # saturation check at each substep start (the commanded torque before clipping)
            if limited:
                if law == LAW_CONT:
                    _command(P, n, x, fr, W, False)
                else:
                    for j in range(n):
                        W[itc + j] = P[ou + j] - P[ob + j] * x[n + j]
                for j in range(n):
                    ex = abs(W[itc + j]) - P[ol + j]
                    if ex > 0.0:
                        if not sat_flag[j]:
                            sat_flag[j] = True
                            sat_count[j] += 1
                        if sat_first[j] < 0.0:
                            sat_first[j] = tk + fr * dt
                        if ex > sat_max[j]:
                            sat_max[j] = ex
            if fast:
                # planar fast path: one RK4 step (stuck joints held); fall back to
                # _substep (from the same state) only if a sliding joint's velocity
                # changes sign
                rk4_planar2(P, x, h, mode, xn)
                simple = True
                for j in range(n):
                    if P[oc + j] > 0.0 and mode[j] * xn[n + j] < 0.0:
                        simple = False
                if simple:
                    for i in range(nx):
                        x[i] = xn[i]
                    if (mode[0] == 0 and P[oc] > 0.0) or (mode[1] == 0 and P[oc + 1] > 0.0):
                        planar2_breakaway(P, x, mode)
                else:
                    _substep(P, n, x, fr, dfrac, h, mode, S, W)
            else:
                _substep(P, n, x, fr, dfrac, h, mode, S, W)
            fr += dfrac


@njit(cache=True)
def simulate_batch(P, tf_b, tf_a, nsub, Y, YD, Ks, Q0, YPRE, cpr, delay, Q, QD, QM, QDM, TAU,
                   sat_count, sat_first, sat_max):
    """Run ``Y.shape[0]`` references through the closed loop.

    Parameters
    ----------
    P : ndarray, shape (packed_size(n),)
        Packed parameters (:func:`pack`): model, n, law, lag (s), dt (s), planar
        ``J1, J2, R, G1, G2``, then per joint the reflected rotor inertia (kg·m²), Coulomb
        (N·m) and viscous (N·m·s/rad) friction, torque limit (N·m), and the gain rows.
    tf_b, tf_a : ndarray, shape (n, L)
        Discrete transfer-function coefficients of ``z^-i`` (law 5).
    nsub : int
        RK4 substeps per control period.
    Y, YD : ndarray, shape (B, K, n)
        Reference positions (rad) and velocities (rad/s) on the grid ``k dt``.
    Ks : ndarray of int, shape (B,)
        Number of samples of each run (<= K).
    Q0 : ndarray, shape (B, n)
        Initial positions, rad (at rest).
    YPRE : ndarray, shape (B, n)
        Reference before the run, rad: the error history starts at ``YPRE - q_0``.
    cpr : float
        Encoder counts per radian of the measurement (0 = ideal).
    delay : int
        Computation delay, samples.
    Q, QD, QM, QDM, TAU : ndarray, shape (B, K, n)
        Outputs: true and measured positions/velocities, applied torque at ``t_k``.
    sat_count, sat_first, sat_max : ndarray, shape (B, n)
        Outputs: saturated intervals, first time (s; -1 = never), max excess (N·m).
    """
    for b in range(Y.shape[0]):
        _simulate_one(P, tf_b, tf_a, nsub, Y[b], YD[b], Ks[b], Q0[b], YPRE[b], cpr, delay, Q[b], QD[b],
                      QM[b], QDM[b], TAU[b], sat_count[b], sat_first[b], sat_max[b])


@njit(cache=True, parallel=True)
def simulate_batch_parallel(P, tf_b, tf_a, nsub, Y, YD, Ks, Q0, YPRE, cpr, delay, Q, QD, QM,
                            QDM, TAU, sat_count, sat_first, sat_max):
    """:func:`simulate_batch` with the runs spread over numba's threads (not for model 2,
    whose Python callback needs the GIL). Each run is computed exactly as serially."""
    for b in prange(Y.shape[0]):
        _simulate_one(P, tf_b, tf_a, nsub, Y[b], YD[b], Ks[b], Q0[b], YPRE[b], cpr, delay, Q[b], QD[b],
                      QM[b], QDM[b], TAU[b], sat_count[b], sat_first[b], sat_max[b])


