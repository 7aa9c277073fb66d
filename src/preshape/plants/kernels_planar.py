"""Compiled fast path of the simulated plant: a planar two-joint arm under a digital law.

The plant's inner loop (see :mod:`preshape.plants.kernels` for the model, the packed
parameter vector ``P`` and the state layout). These functions compute exactly what the
general kernels compute for this case (``_command``, ``_dynamics``, ``_solve_free``,
``_update_modes``), written out with scalar locals in one function each, because numba
does not inline calls between jitted functions and every call pays for its array
arguments. The tests compare both paths.
"""

from __future__ import annotations

from .._jit import njit

from ._layout import B_B, B_COUL, B_ROTOR, B_TLIM, B_U, B_VISC, H_LAG, H_MODEL, HEAD, planar2


@njit(cache=True)
def rk4_planar2(P, x, h, mode, xn):
    """RK4 step for a planar two-joint arm under a digital law (stuck joints held at
    rest): the formulas of _command, _dynamics and _solve_free written out with
    scalars in one function (numba does not inline calls between jitted functions, and
    this is the plant's inner loop)."""
    model = int(P[H_MODEL])
    lag = P[H_LAG]
    oc, ov, ou, ob, ol = (HEAD + 2 * B_COUL, HEAD + 2 * B_VISC, HEAD + 2 * B_U,
                          HEAD + 2 * B_B, HEAD + 2 * B_TLIM)
    J1, J2, R, G1, G2 = P[5], P[6], P[7], P[8], P[9]
    rot0, rot1 = P[HEAD + 2 * B_ROTOR], P[HEAD + 2 * B_ROTOR + 1]
    u0, u1, b0, b1, l0, l1 = P[ou], P[ou + 1], P[ob], P[ob + 1], P[ol], P[ol + 1]
    v0, v1 = P[ov], P[ov + 1]
    f0, f1 = P[oc] * mode[0], P[oc + 1] * mode[1]
    stuck0 = mode[0] == 0 and P[oc] > 0.0
    stuck1 = mode[1] == 0 and P[oc + 1] > 0.0
    X0, X1, X2, X3, X4, X5 = x[0], x[1], x[2], x[3], x[4], x[5]
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    k0 = k1 = k2 = k3 = k4 = k5 = 0.0
    for stage in range(4):
        if stage == 0:
            c = 0.0
            w = 1.0
        elif stage == 3:
            c = h
            w = 1.0
        else:
            c = 0.5 * h
            w = 2.0
        q0, q1 = X0 + c * k0, X1 + c * k1
        qd0, qd1 = X2 + c * k2, X3 + c * k3
        ta0, ta1 = X4 + c * k4, X5 + c * k5
        t0 = min(max(u0 - b0 * qd0, -l0), l0)
        t1 = min(max(u1 - b1 * qd1, -l1), l1)
        m00, m01, m11, h0, h1 = planar2(model, J1, J2, R, G1, G2, q0, q1, qd0, qd1)
        m00 += rot0
        m11 += rot1
        if lag > 0.0:
            k4 = (t0 - ta0) / lag
            k5 = (t1 - ta1) / lag
        else:
            ta0, ta1 = t0, t1
            k4 = 0.0
            k5 = 0.0
        r0 = ta0 - h0 - v0 * qd0 - f0
        r1 = ta1 - h1 - v1 * qd1 - f1
        k0, k1 = qd0, qd1
        if stuck0 or stuck1:  # a stuck joint does not accelerate; the other moves alone
            k2 = 0.0 if stuck0 else r0 / m00
            k3 = 0.0 if stuck1 else r1 / m11
            if stuck0:
                k0 = 0.0
            if stuck1:
                k1 = 0.0
        else:
            det = m00 * m11 - m01 * m01
            k2 = (m11 * r0 - m01 * r1) / det
            k3 = (m00 * r1 - m01 * r0) / det
        a0 += w * k0
        a1 += w * k1
        a2 += w * k2
        a3 += w * k3
        a4 += w * k4
        a5 += w * k5
    hs = h / 6.0
    xn[0] = X0 + hs * a0
    xn[1] = X1 + hs * a1
    xn[2] = X2 + hs * a2
    xn[3] = X3 + hs * a3
    xn[4] = X4 + hs * a4
    xn[5] = X5 + hs * a5
    xn[6] = x[6]
    xn[7] = x[7]


@njit(cache=True)
def planar2_breakaway(P, x, mode):
    """Stick/slip decision for the stuck joints of a planar two-joint arm under a digital
    law (what :func:`_update_modes` does, with the formulas of :func:`_rk4_planar2`)."""
    oc, ov, ou, ob, ol = (HEAD + 2 * B_COUL, HEAD + 2 * B_VISC, HEAD + 2 * B_U,
                          HEAD + 2 * B_B, HEAD + 2 * B_TLIM)
    stuck0 = mode[0] == 0 and P[oc] > 0.0
    stuck1 = mode[1] == 0 and P[oc + 1] > 0.0
    if not (stuck0 or stuck1):
        return
    J1, J2, R, G1, G2 = P[5], P[6], P[7], P[8], P[9]
    q0, q1, qd0, qd1 = x[0], x[1], x[2], x[3]
    if P[H_LAG] > 0.0:
        ta0, ta1 = x[4], x[5]
    else:
        ta0 = min(max(P[ou] - P[ob] * qd0, -P[ol]), P[ol])
        ta1 = min(max(P[ou + 1] - P[ob + 1] * qd1, -P[ol + 1]), P[ol + 1])
    m00, m01, m11, h0, h1 = planar2(int(P[H_MODEL]), J1, J2, R, G1, G2, q0, q1, qd0, qd1)
    m00 += P[HEAD + 2 * B_ROTOR]
    m11 += P[HEAD + 2 * B_ROTOR + 1]
    r0 = ta0 - h0 - P[ov] * qd0 - P[oc] * mode[0]
    r1 = ta1 - h1 - P[ov + 1] * qd1 - P[oc + 1] * mode[1]
    # holding torque of a stuck joint: rhs minus the coupling to the free joint's motion
    if stuck0 and stuck1:
        hold0, hold1 = r0, r1
    elif stuck0:
        hold0, hold1 = r0 - m01 * r1 / m11, 0.0
    else:
        hold0, hold1 = 0.0, r1 - m01 * r0 / m00
    if stuck0:
        if hold0 > P[oc]:
            mode[0] = 1
        elif hold0 < -P[oc]:
            mode[0] = -1
    if stuck1:
        if hold1 > P[oc + 1]:
            mode[1] = 1
        elif hold1 < -P[oc + 1]:
            mode[1] = -1
