"""The packed parameter layout shared by the simulated plant's compiled kernels.

Parameters travel to the kernels of :mod:`~preshape.plants.kernels` packed in one float64
vector ``P`` (:func:`pack`): a header of :data:`HEAD` values (robot model, joint count,
controller law, current lag, period, the planar arm's five lumped parameters), then
:data:`NBLOCK` per-joint blocks of ``n`` values each (rotor inertia, Coulomb and viscous
friction, torque limit, scratch), then :data:`NG` gain values per joint. :func:`planar2`
is the planar arm's dynamics, shared by the general and the planar fast kernels.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

#: Controller laws (``law``) of the kernels.
LAW_PD, LAW_SERVO, LAW_PID, LAW_DDA, LAW_INDUSTRIAL, LAW_DTF, LAW_CONT = 0, 1, 2, 3, 4, 5, 10

#: Gain columns per joint.
NG = 8

# Packed parameter vector P (float64): header, then per-joint blocks of n values each.
H_MODEL, H_N, H_LAW, H_LAG, H_DT = 0, 1, 2, 3, 4
H_RP = 5  # J1, J2, R, G1, G2
HEAD = 10
(B_ROTOR, B_COUL, B_VISC, B_TLIM, B_U, B_B, B_Y0, B_Y1, B_YD0, B_YD1) = range(10)
NBLOCK = 10


def packed_size(n: int) -> int:
    """Length of the packed parameter vector for ``n`` joints."""
    return HEAD + NBLOCK * n + NG * n


@njit(cache=True)
def block_offset(n, block):
    return HEAD + block * n


@njit(cache=True, inline="always")
def planar2(model, J1, J2, R, G1, G2, q0, q1, qd0, qd1):
    """``(m00, m01, m11, h0, h1)`` of a planar two-joint arm, rotors not included.

    ``model`` 0: serial 2R (relative angles), 1: parallelogram (absolute angles); the
    formulas of :mod:`preshape.robots.planar`. ``h`` includes gravity.
    """
    if model == 0:
        cs = np.cos(q1)
        sn = R * np.sin(q1)
        m00 = J1 + J2 + 2.0 * R * cs
        m01 = J2 + R * cs
        h0 = -sn * (2.0 * qd0 * qd1 + qd1 * qd1)
        h1 = sn * qd0 * qd0
        if G1 != 0.0 or G2 != 0.0:
            c12 = np.cos(q0 + q1)
            h0 += G1 * np.cos(q0) + G2 * c12
            h1 += G2 * c12
    else:
        cs = np.cos(q1 - q0)
        sn = R * np.sin(q1 - q0)
        m00 = J1
        m01 = R * cs
        h0 = -sn * qd1 * qd1
        h1 = sn * qd0 * qd0
        if G1 != 0.0 or G2 != 0.0:
            h0 += G1 * np.cos(q0)
            h1 += G2 * np.cos(q1)
    return m00, m01, J2, h0, h1


def pack(model, rp, n, law, lag, dt, rotor, coul, visc, taulim, gains) -> np.ndarray:
    """Packed parameter vector ``P`` of :func:`simulate_batch` (plain numpy)."""
    P = np.zeros(packed_size(n))
    P[H_MODEL], P[H_N], P[H_LAW], P[H_LAG], P[H_DT] = model, n, law, lag, dt
    P[H_RP:H_RP + 5] = rp
    for block, arr in ((B_ROTOR, rotor), (B_COUL, coul), (B_VISC, visc), (B_TLIM, taulim)):
        P[HEAD + block * n:HEAD + (block + 1) * n] = arr
    P[HEAD + NBLOCK * n:] = np.asarray(gains, dtype=float).reshape(-1)
    return P

