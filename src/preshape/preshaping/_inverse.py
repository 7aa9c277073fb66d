"""The inverse of each controller model: ``z = Gc^-1 u`` per joint, exact on the grid.

:func:`controller_polynomials` gives ``Gc`` of the linear part of a law (continuous ``s``
or digital ``z`` domain); :func:`check_invertible` refuses an improper or unstable inverse
(Shiller & Chang 1995, sec. 2: the inverse must be proper and stable); :func:`invert_joint`
filters the held nominal torque through it — continuous inverses discretized exactly for
the held input (:func:`hold_discretization`), digital laws inverted sample by sample.
Derivations in ``docs/preshaping.md``.
"""

from __future__ import annotations

import numpy as np
from .._jit import njit

from ..controllers.linear import PD, PID, DDACascade, PositionServo, TransferFunction
from ..exceptions import ControllerError, joint_name

#: Default tail: this many of the slowest time constants of the inverse filter ...
TAIL_TIME_CONSTANTS = 12.0
#: ... but at most this long, s.
TAIL_MAX = 5.0
#: Zeros with real part (continuous) or modulus - 1 (discrete) above -this are refused.
STABILITY_MARGIN = 1e-12


# ========================================================= controller models
def _trim_common_zero_roots(num: np.ndarray, den: np.ndarray):
    """Cancel common roots at 0 (common trailing zero coefficients)."""
    while num.size > 1 and den.size > 1 and num[-1] == 0 and den[-1] == 0:
        num, den = num[:-1], den[:-1]
    return num, den


def controller_polynomials(c, j: int, T: float):
    """Per joint: ``(num, den, domain, scale)`` of ``Gc`` for the linear part of the law.

    ``domain`` is ``"s"`` (continuous, or a digital velocity-mode law whose ``z`` comes
    from the continuous filter), ``"z"`` (a digital difference law), or None (the
    static position servo). ``scale`` converts the filter's output to rad (DDA counts).
    """
    scale = 1.0
    if isinstance(c, PositionServo):
        return None, None, None, scale
    if isinstance(c, TransferFunction):
        num, den = np.asarray(c.num[j], float), np.asarray(c.den[j], float)
        return num, den, ("s" if c.dt is None else "z"), scale
    if isinstance(c, DDACascade):
        kp, ki, kd = c.kp[j], 0.0, c.kv[j]
        scale = 1.0 / c.counts_per_rad
    elif isinstance(c, PD):
        kp, ki, kd = c.kp[j], 0.0, c.kv[j]
    else:  # PID
        kp, ki, kd = c.kp[j], c.ki[j], c.kd[j]
    if c.dt is None or c.derivative == "velocity" and kd > 0:
        num, den = np.array([kd, kp, ki]), np.array([1.0, 0.0])
        num, den = _trim_common_zero_roots(np.trim_zeros(num, "f"), den)
        return num, den, "s", scale
    num = np.array([kp + ki * T + kd / T, -(kp + 2 * kd / T), kd / T])
    den = np.array([1.0, -1.0, 0.0])
    if ki == 0:  # (z - 1) cancels: PD difference law
        num, den = np.array([kp + kd / T, -kd / T]), np.array([1.0, 0.0])
    num, den = _trim_common_zero_roots(num, den)
    return num, den, "z", scale


def check_invertible(p, c, j: int) -> None:
    num, den, domain, _ = p
    if domain is None:
        return
    what = f"controller {type(c).__name__} of {joint_name(j)}"
    nb, na = num.size - 1, den.size - 1
    if nb < na:
        raise ControllerError(
            f"{what}: inverse is improper (numerator degree {nb} < denominator degree {na}, "
            f"Gc strictly proper): it would differentiate the discontinuous nominal torque")
    if domain == "z" and nb > na:
        raise ControllerError(f"{what}: discrete Gc is not causal (numerator degree {nb} > "
                              f"denominator degree {na})")
    zeros = np.roots(num)
    bad = zeros.real > -STABILITY_MARGIN if domain == "s" else np.abs(zeros) > 1 - STABILITY_MARGIN
    if bad.any():
        where = "Re >= 0" if domain == "s" else "|z| >= 1"
        listed = ", ".join(f"{complex(v):.6g}" for v in zeros[bad])
        raise ControllerError(f"{what}: inverse is unstable: Gc has non-minimum-phase zeros "
                              f"({where}) at {listed}")


def slowest_time_constant(poly, T: float) -> float:
    """Slowest time constant of one joint's inverse filter (its poles: the law's zeros), s."""
    num, _, domain, _ = poly
    if domain is None or num.size < 2:
        return 0.0
    r = np.roots(num)
    if domain == "s":
        return float(np.max(-1.0 / r.real))
    m = np.abs(r)
    m = m[m > 0]
    return float(np.max(-T / np.log(m))) if m.size else 0.0


def auto_tail(polys, T: float) -> float:
    tau = max((slowest_time_constant(p, T) for p in polys), default=0.0)
    tail = min(TAIL_MAX, max(TAIL_TIME_CONSTANTS * tau, T))
    return float(np.ceil(tail / T - 1e-9) * T)


# ================================================================= inverses
@njit(cache=True)
def _lti_states_kernel(phi, g0, g1, u, du):  # pragma: no cover - compiled
    """States ``x_k`` of ``x_{k+1} = phi x_k + g0 u_k + g1 du_k``, ``x_0 = 0``; (n, ns)."""
    n = u.shape[0]
    m = phi.shape[0]
    x = np.zeros((n, m))
    for k in range(n - 1):
        for a in range(m):
            acc = g0[a] * u[k] + g1[a] * du[k]
            for b in range(m):
                acc += phi[a, b] * x[k, b]
            x[k + 1, a] = acc
    return x


def hold_discretization(A: np.ndarray, B: np.ndarray, T: float):
    """Exact discretization of ``x' = A x + B u`` for held inputs (Van Loan).

    With ``u(t_k + s) = u_k + (s / T) du_k`` on ``[0, T)`` (``du_k = 0``: zero-order
    hold; ``du_k = u_{k+1} - u_k``: first-order hold)::

        x_{k+1} = Phi x_k + Gamma0 u_k + Gamma1 du_k

    Parameters
    ----------
    A : ndarray, shape (ns, ns)
    B : ndarray, shape (ns, m)
    T : float
        Sample period, s.

    Returns
    -------
    Phi : ndarray, shape (ns, ns)
    Gamma0, Gamma1 : ndarray, shape (ns, m)
    """
    from scipy.linalg import expm   # lazy, as scipy.signal below: ~1 s to import

    ns, m = B.shape
    M = np.zeros((ns + 2 * m, ns + 2 * m))
    M[:ns, :ns] = A * T
    M[:ns, ns:ns + m] = B * T
    M[ns:ns + m, ns + m:] = np.eye(m)
    E = expm(M)
    return E[:ns, :ns], E[:ns, ns:ns + m], E[:ns, ns + m:]


def _continuous_inverse(num, den, u, du, T):
    """``z = (den/num) u`` exactly for the held input, and ``z'`` (right derivative)."""
    from scipy.signal import tf2ss

    A, B, C, D = tf2ss(den, num)
    d = float(D[0, 0])
    if A.size == 0:
        return d * u, d * du / T
    phi, g0, g1 = hold_discretization(A, B, T)
    x = _lti_states_kernel(phi, g0[:, 0].copy(), g1[:, 0].copy(), u, du)
    c = C[0]
    z = x @ c + d * u
    zd = (x @ A.T + np.outer(u, B[:, 0])) @ c + d * du / T
    return z, zd


def _difference_inverse(num, den, u):
    """Inverse of a digital PD/PID difference law from rest (``e_{-1} = 0``, zero integral)."""
    from scipy.signal import lfilter

    return lfilter(den, num, u)


def _backward_difference(z, T):
    return np.diff(z, axis=0, prepend=0.0) / T


def _servo_inverse(c: PositionServo, inp: dict, j: int):
    """``(z, zd, note)`` of a position servo: the law solved for ``y_k`` with ``q = x_d``.

    Per ``c.feedback`` (:class:`~preshape.controllers.PositionServo`), the velocity the law
    sees on exact tracking: ``xd(t_k)`` (sampled), the mean velocity of the period before
    ``t_k`` (backward; at rest before the run) or of the period after it (forward,
    continuous); the continuous law also sees the period's mean position ``xbar``.
    """
    kp, kv, T = c.kp[j], c.kv[j], inp["T"]
    u = inp["u"][:, j]
    if c.feedback == "sampled":
        z = (u + kv * inp["xd"][:, j]) / kp
        if inp["xdd"] is None:
            return z, _backward_difference(z, T), "backward difference (desired has no qdd)"
        return z, (inp["du"][:, j] / T + kv * inp["xdd"][:, j]) / kp, "exact (filter state equation)"
    xm = inp["xm"][:, j]
    v = np.r_[0.0, xm[:-1]] if c.feedback == "backward" else xm
    z = (u + kv * v) / kp
    if c.feedback == "continuous":
        z = z + inp["xbar"][:, j] - inp["x"][:, j]
    elif c.feedback == "forward_state":   # the position term reads q_{k+1} = x_k + T xm_k
        z = z + T * xm
    zd = np.gradient(z, T) if z.size > 1 else np.zeros_like(z)
    return z, zd, f"central difference (the {c.feedback} servo law has no state)"


def invert_joint(c, p, inp: dict, j: int):
    """``(z, zd, note)`` of joint ``j``: correction (rad) and its rate (rad/s)."""
    num, den, domain, scale = p
    T, u, du = inp["T"], inp["u"][:, j], inp["du"][:, j]
    exact = "exact (filter state equation)"
    if isinstance(c, PositionServo):
        return _servo_inverse(c, inp, j)
    if isinstance(c, DDACascade):
        g = c.kt[j] * c.kva[j] * c.kdc[j]
        kb = c.kt[j] * c.kva[j] * c.kfb[j]
        xm = inp["xm"][:, j]
        v = (u + kb * xm) / g  # eq. 36, velocity-loop input, V
        dv = (du + kb * np.r_[np.diff(xm), 0.0]) / g if inp["hold"] == "foh" else du / g
        u, du = v, dv
    if isinstance(c, TransferFunction) and domain == "z":
        from scipy.signal import lfilter

        z = lfilter(den, num, u)
        return z, _backward_difference(z, T), "backward difference (discrete law)"
    if domain == "z":
        z = _difference_inverse(num, den, u)
        return (scale * z, scale * _backward_difference(z, T),
                "backward difference (the controller's own derivative)")
    z, zd = _continuous_inverse(num, den, u, du, T)
    if c.dt is not None:  # digital velocity-mode law: zd from the law itself
        kp, kd = (c.kp[j], c.kd[j]) if isinstance(c, PID) else (c.kp[j], c.kv[j])
        integral = c.ki[j] * T * np.cumsum(z) if isinstance(c, PID) else 0.0
        zd = (u - kp * z - integral) / kd
        return scale * z, scale * zd, "from the velocity-mode law (exact at the samples)"
    return scale * z, scale * zd, exact
