"""The nominal torques and the desired motion on the controller grid ``t_k = t_0 + k T``.

:func:`grid_inputs` holds the nominal torque ``u_d`` on the grid (the exact interval
average for ``"zoh"``, samples for ``"foh"``), adds a friction model, and extends the
desired motion past its end with the rest torque (:func:`rest_torque`; see the conventions
of :mod:`preshape.preshaping.shape`).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..exceptions import InputError, PreshapeWarning
from ..trajectory import MAX_SAMPLES, Trajectory

#: Mean velocity (rad/s) below which the Coulomb friction sign is taken as zero.
REST_VELOCITY = 1e-9
#: A last nominal torque below this fraction of the largest one counts as zero (no gravity).
REST_TORQUE_TOL = 1e-6


# ===================================================================== grid
def grid_period(desired: Trajectory, controller, dt) -> float:
    if controller.dt is not None:
        if dt is not None and not np.isclose(dt, controller.dt, rtol=1e-9, atol=0.0):
            raise InputError(f"dt: {dt} s differs from controller.dt {controller.dt} s "
                             "(a digital controller fixes the grid)")
        return float(controller.dt)
    if dt is None:
        steps = np.diff(desired.t)
        if steps.size and np.allclose(steps, steps[0], rtol=1e-6, atol=0.0):
            return float(steps[0])
        raise InputError("dt: a continuous controller needs the reference sample period "
                         "(the desired trajectory is not uniformly sampled)")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt: expected a positive sample period in s, got {dt}")
    return float(dt)


def _pl_integral(tb: np.ndarray, ub: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Exact ``∫_{tb[0]}^{t} u`` of the piecewise-linear ``u`` through ``(tb, ub)``.

    ``tb`` (m,) nondecreasing (a repeated time is a jump), ``ub`` (m, n_joints); ``u``
    is held at ``ub[-1]`` after ``tb[-1]``. Returns shape (len(t), n_joints).
    """
    h = np.diff(tb)
    cum = np.vstack([np.zeros((1, ub.shape[1])),
                     np.cumsum(0.5 * h[:, None] * (ub[1:] + ub[:-1]), axis=0)])
    i = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, tb.size - 1)
    s = (t - tb[i])[:, None]
    out = cum[i] + ub[i] * s
    inner = i < tb.size - 1
    ii = i[inner]
    slope = (ub[ii + 1] - ub[ii]) / h[ii][:, None]
    out[inner] += 0.5 * slope * s[inner] ** 2
    return out


def _pl_value(tb: np.ndarray, ub: np.ndarray, t: np.ndarray, left: bool = False) -> np.ndarray:
    """Value of the same piecewise-linear function at ``t``: right limit, or left limit
    (``left=True``) where ``tb`` repeats (a jump). Shape (len(t), n_joints)."""
    if left:
        i = np.clip(np.searchsorted(tb, t, side="left") - 1, 0, tb.size - 1)
        i[t > tb[-1]] = tb.size - 1
    else:
        i = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, tb.size - 1)
    out = ub[i].copy()
    inner = i < tb.size - 1
    ii = i[inner]
    out[inner] += (ub[ii + 1] - ub[ii]) * ((t[inner] - tb[ii]) / (tb[ii + 1] - tb[ii]))[:, None]
    return out


def ends_at_rest(desired: Trajectory) -> bool:
    """The last sample has zero velocity (and zero acceleration where given).

    Parameters
    ----------
    desired : Trajectory
        ``qd`` (and ``qdd``) shape (n_samples, n_joints), rad/s (rad/s²).
    """
    scale = max(float(np.abs(desired.qd).max()), 1e-300)
    still = np.abs(desired.qd[-1]).max() <= 1e-9 * scale
    if desired.qdd is not None:
        still &= np.abs(desired.qdd[-1]).max() <= 1e-9 * max(float(np.abs(desired.qdd).max()), 1e-300)
    return bool(still)


def rest_torque(desired: Trajectory, robot=None) -> np.ndarray:
    """The torque that holds the robot at rest at the end of ``desired``, shape (n_joints,), N·m.

    With a robot, its gravity at the last point. Without: the last nominal torque of a
    trajectory that ends at rest (:func:`ends_at_rest`: that torque holds the robot), and
    zero otherwise. When such a trajectory's last nominal torque is not zero (to
    :data:`REST_TORQUE_TOL` of the largest; a time-optimal motion sampled up to its last
    instant of deceleration, a trajectory cut before its end) the rest torque is gravity or
    nothing, which only the robot knows: zero is right for an arm without gravity, while an
    arm under gravity would sag by ``g / kp`` after the motion. That case is a
    :class:`~preshape.exceptions.PreshapeWarning` that says so.

    Parameters
    ----------
    desired : Trajectory
        ``q``, ``qd`` (``qdd``) and ``tau`` shape (n_samples, n_joints), rad, rad/s,
        rad/s², N·m.
    robot : Robot, optional
        Gives ``gravity(q)``.
    """
    nj = desired.n_joints
    if robot is not None:
        return np.asarray(robot.gravity(desired.q[-1]), dtype=float).reshape(nj)
    tau = desired.tau
    if tau is None:
        raise InputError("desired.tau: the desired trajectory has no nominal torques (the rest "
                         "torque without a robot is the last one)")
    last = tau[-1].astype(float)
    if ends_at_rest(desired):
        return last
    scale = float(np.abs(tau).max())
    if np.abs(last).max() > REST_TORQUE_TOL * scale:
        j = int(np.argmax(np.abs(last)))
        qdd = "" if desired.qdd is None else f", acceleration {desired.qdd[-1, j]:.4g} rad/s²"
        warnings.warn(
            f"desired: the last sample (t = {desired.t[-1]:.6g} s) is not at rest (joint {j + 1}: "
            f"velocity {desired.qd[-1, j]:.4g} rad/s{qdd}) and its nominal torque is "
            f"{last[j]:.4g} N·m; the rest torque after the end is taken as zero (no gravity). "
            "For an arm under gravity give the robot (robot= in Python, --scenario on the "
            "command line: its gravity holds the arm; without it the "
            "arm sags after the motion), or end the trajectory at rest "
            "(TimeOptimalResult.trajectory does)", PreshapeWarning, stacklevel=4)
    return np.zeros(nj)


def hermite_integral(desired: Trajectory, t: np.ndarray) -> np.ndarray:
    """``∫_{t_0}^{t} q dt`` of the cubic Hermite interpolant of ``desired`` (its ``q`` with ``qd``
    as slopes), held at the last sample after the end; shape (len(t), n_joints), rad·s."""
    tb, x, v = desired.t, desired.q, desired.qd
    if tb.size == 1:
        return x[0] * (t - tb[0])[:, None]
    h = np.diff(tb)[:, None]
    full = 0.5 * h * (x[1:] + x[:-1]) + h**2 / 12.0 * (v[:-1] - v[1:])
    cum = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(full, axis=0)])
    i = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, tb.size - 2)
    H = h[i]
    s = np.clip((t - tb[i])[:, None] / H, 0.0, 1.0)
    s2, s3, s4 = s**2, s**3, s**4
    part = H * ((s - s3 + s4 / 2) * x[i] + H * (s2 / 2 - 2 * s3 / 3 + s4 / 4) * v[i]
                + (s3 - s4 / 2) * x[i + 1] + H * (s4 / 4 - s3 / 3) * v[i + 1])
    out = cum[i] + part
    after = t > tb[-1]
    out[after] = cum[-1] + x[-1] * (t[after] - tb[-1])[:, None]
    return out


def grid_inputs(desired: Trajectory, T: float, hold: str, tail: float, friction, robot,
                lagged: bool = False) -> dict:
    """Everything the inverses need on the grid ``t_k = t_0 + k T`` (arrays (n, n_joints)).

    ``xbar`` (``"zoh"`` only) is the interval mean of ``x_d`` over ``[t_k, t_k + T)``, for
    laws whose feedback acts continuously on a held reference; ``step`` (``"zoh"`` with
    ``lagged``, else None) the change of the applied torque over each period, for
    :func:`through_lag`.
    """
    t0, t_end = float(desired.t[0]), float(desired.t[-1])
    span = (t_end + tail - t0) / T
    if not span < MAX_SAMPLES:         # checked before the grid is allocated
        raise InputError(f"desired: {t_end - t0:.6g} s plus a {tail:.6g} s tail at the controller "
                         f"period {T:g} s would be {span:.4g} reference samples, more than the "
                         f"{MAX_SAMPLES:,} a trajectory may have (preshape.trajectory.MAX_SAMPLES)")
    n = int(np.floor(span + 1e-9)) + 1
    t = t0 + T * np.arange(n)
    nj = desired.n_joints
    tau = desired.tau
    if tau is None:                 # preshape() has checked it; this says so to the types
        raise InputError("desired.tau: the desired trajectory has no nominal torques; "
                         "preshaping filters them through the controller inverse")
    rest = rest_torque(desired, robot).reshape(1, nj)
    tb = np.r_[desired.t, t_end]
    ub = np.vstack([tau, rest])
    on = desired.sample(t)
    x, xd = on.q, on.qd
    xdd = on.qdd
    if xdd is not None:
        xdd = xdd.copy()
        xdd[t > t_end] = 0.0
    xd = xd.copy()
    xd[t > t_end] = 0.0
    if hold == "zoh":
        tt = np.r_[t, t[-1] + T]
        u = np.diff(_pl_integral(tb, ub, tt), axis=0) / T
        xm = np.vstack([np.diff(x, axis=0) / T, np.zeros((1, nj))])  # exact interval means
        xbar = np.diff(hermite_integral(desired, tt), axis=0) / T
        du = np.zeros_like(u)
    else:
        u = _pl_value(tb, ub, t)  # right limits u_k+; the ramp ends at the left limit
        xm = xd
        xbar = None
        du = np.vstack([_pl_value(tb, ub, t[1:], left=True) - u[:-1], np.zeros((1, nj))])
    if friction is not None:
        sgn = np.where(np.abs(xm) > REST_VELOCITY, np.sign(xm), 0.0)
        fr = friction.coulomb * sgn + friction.viscous * xm
        u = u + fr
        if hold == "foh":
            du = du + np.vstack([np.diff(fr, axis=0), np.zeros((1, nj))])
    step = None
    if hold == "zoh" and lagged:   # the change of the applied torque over each period
        tt = np.r_[t, t[-1] + T]
        pts = _pl_value(tb, ub, tt)
        if friction is not None:
            v = np.zeros((tt.size, nj))
            inside = tt <= t_end
            v[inside] = desired.sample(tt[inside]).qd
            sgn = np.where(np.abs(v) > REST_VELOCITY, np.sign(v), 0.0)
            pts = pts + friction.coulomb * sgn + friction.viscous * v
        step = np.diff(pts, axis=0)
    return {"t": t, "T": T, "hold": hold, "u": u, "du": du, "x": x, "xd": xd, "xm": xm,
            "xdd": xdd, "xbar": xbar, "step": step}


def through_lag(inp: dict, lag: float | None) -> dict:
    """The inverse's inputs for a drive whose torque lags the command by ``lag`` (s).

    A first-order current loop ``T_c tau_a' = tau_c - tau_a`` applies ``u_d`` when it is
    commanded ``tau_c = u_d + T_c u_d'``. Over a period, ``∫ tau_a = ∫ tau_c - T_c
    (tau_a(t_{k+1}) - tau_a(t_k))``, so the law is asked for that command's interval mean
    ``u_k + T_c (u_d(t_{k+1}) - u_d(t_k)) / T`` (``"zoh"``: right in the mean over each
    period, a held command cannot follow the ramp inside it) or for the command itself
    (``"foh"``: ``u + T_c u'``, the ramp ``du`` kept, its right limit raised by ``T_c du
    / T``). Finite for a torque-rate-limited plan; a torque step (a bang-bang switch)
    becomes a pulse of ``T_c / T`` times the step for one period. ``lag`` None or 0
    returns ``inp`` itself.
    """
    if not lag:
        return inp
    out = dict(inp)
    T = inp["T"]
    change = inp["du"] if inp["hold"] == "foh" else inp["step"]
    out["u"] = inp["u"] + float(lag) * change / T
    return out


def ahead(inp: dict, delay: int) -> dict:
    """The inverse's inputs for a law whose output is applied ``delay`` samples late.

    The law at ``t_k`` must produce what the robot needs at ``t_{k+delay}``: the nominal
    torque ``u``, its ramp ``du`` and the interval-mean velocity ``xm`` (a cascade's
    velocity loop acts on the applied sample) are taken ``delay`` samples later, the last
    one held past the end of the grid (the rest torque after the tail). ``delay = 0``
    returns ``inp`` itself.
    """
    if not delay:
        return inp
    out = dict(inp)
    for key in ("u", "du", "xm"):
        out[key] = advanced(inp[key], delay)
    return out


def advanced(v: np.ndarray, m: int) -> np.ndarray:
    """``v`` (n, n_joints) advanced by ``m`` samples, the last one held past the end."""
    return np.concatenate([v[m:], np.repeat(v[-1:], min(m, len(v)), axis=0)])[:len(v)]
