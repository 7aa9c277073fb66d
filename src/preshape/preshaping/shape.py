"""Preshaping: the reference ``y = x_d + z`` that makes a known controller track ``x_d``.

Shiller & Chang 1995, sec. 2 and 4: per joint, the correction is the nominal torque filtered through
the inverse of the feedback controller, ``Z(s) = Gc(s)^-1 U_d(s)`` (eq. 9). This module
computes it for every controller model of :mod:`preshape.controllers`, as the *exact*
inverse of the law the simulated plants run (see that module's timing semantics).

Conventions (derivations in ``docs/preshaping.md``):

* The continuous nominal torque ``u_d(t)`` is the piecewise-linear interpolant of
  ``desired.tau`` (what :meth:`Trajectory.sample` returns). After the desired trajectory
  ends, the robot rests at its final point and ``u_d`` is the rest torque
  (:func:`rest_torque`: gravity of ``robot`` at the final point; without a robot, the
  last nominal torque when the last sample is at rest — zero velocity and acceleration,
  so that torque holds the robot — and zero otherwise, with a
  :class:`~preshape.exceptions.PreshapeWarning` when that last torque is not zero: the
  rest torque of a trajectory that stops decelerating is gravity or nothing, which only
  the robot knows).
* The reference lives on the controller grid ``t_k = t_0 + k T`` (``T = controller.dt``,
  or the ``dt`` argument for continuous controllers) and extends ``tail`` seconds past
  the end of ``desired`` so that ``z`` settles to its rest value (plants hold the last
  reference sample).
* ``hold="zoh"``: the torque is held at ``u_k``, the *exact interval average* of
  ``u_d`` over ``[t_k, t_k+1)``. Digital controllers hold their torque, so this is the
  only hold they accept. ``hold="foh"`` (continuous controllers only): ``u`` is
  piecewise linear through the samples ``u_d(t_k)``.
* Continuous linear inverses are discretized exactly for that input (matrix
  exponential of the augmented system); nothing is differentiated numerically. The
  reference velocity is ``dy/dt = xd_d + z'`` with ``z'`` from the filter's state
  equation (right derivative at ``t_k``).
* Digital laws are inverted sample by sample, including the controllers' start-up
  convention ``e_{-1} = 0`` (zero filter state before the run), assuming exact tracking
  ``q_k = x_d(t_k)``, ``qd_k = xd_d(t_k)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..controllers.base import MAX_CURRENT_LAG, MAX_DELAY, MAX_TRANSPORT_DELAY, LinearController
from ..controllers.linear import PD, PID, DDACascade, PositionServo, TransferFunction
from ..exceptions import InputError
from ..robots.base import Friction, JointLimits, Robot
from ..trajectory import Trajectory
from ._grid import advanced, ahead, ends_at_rest, grid_inputs, grid_period, rest_torque, through_lag
from ._inverse import auto_tail, check_invertible, controller_polynomials, invert_joint
from ._safety import check_limits, check_settled, safety_report
from .reference import Reference

if TYPE_CHECKING:
    from ..timeopt.result import TimeOptimalResult

__all__ = ["HOLDS", "check_current_lag", "check_delay", "check_transport_delay", "ends_at_rest",
           "preshape", "rest_torque"]

#: How the nominal torque is held on the grid (module docstring).
HOLDS = ("zoh", "foh")


# ======================================================================= API
def preshape(desired: Trajectory | TimeOptimalResult, controller: LinearController, *,
             dt: float | None = None, hold: str = "zoh",
             friction: Friction | None = None, robot: Robot | None = None,
             limits: JointLimits | None = None,
             accept_range: ArrayLike | None = None, allow_out_of_limits: bool = False,
             tail: float | None = None, oversample: int = 10, delay: int = 0,
             current_lag: float | None = None, transport_delay: float = 0.0) -> Reference:
    """Preshape a desired trajectory for a controller model (Shiller & Chang 1995, eq. 9, 31-36).

    Parameters
    ----------
    desired : Trajectory or TimeOptimalResult
        ``x_d``: ``t`` shape (m,), s; ``q``, ``qd`` (and ``qdd``) shape (m, n_joints),
        rad, rad/s, rad/s²; ``tau`` shape (m, n_joints), N·m, the nominal torques
        ``u_d`` (required). Sample it finely (e.g. a tenth of the controller period)
        for accurate interval averages across torque switches: a switch is smeared over
        one sample interval of ``desired``. Anything with a ``trajectory(dt)`` method
        (a :class:`~preshape.timeopt.TimeOptimalResult`) is sampled at
        ``T / oversample``.
    controller : PD, PositionServo, PID, DDACascade or TransferFunction
        The controller model to invert (:mod:`preshape.controllers`).
    dt : float, optional
        Grid period, s, for continuous controllers (default: the desired trajectory's
        sample period if uniform). A digital controller's ``dt`` is used otherwise.
    hold : {"zoh", "foh"}
        How the nominal torque is held on the grid (module docstring).
    friction : Friction, optional
        Friction model added to the nominal torques: ``u_d + Fc sign(xd_d) + Fv xd_d``
        (the paper's Example 4, eq. 35). With ``"zoh"`` the viscous term uses the exact
        interval-mean velocity and the Coulomb sign that of the interval's displacement.
    robot : Robot, optional
        Gives the joint limits to check and the rest torque (gravity) after the end.
        Needed for an arm under gravity whose desired trajectory does not end at rest
        (module docstring; without it a :class:`PreshapeWarning` says so).
    limits : JointLimits, optional
        Limits to check (default ``robot.limits``): ``y`` within ``[q_min, q_max]``
        (rad), ``|dy/dt| <= qd_max`` (rad/s).
    accept_range : array_like, shape (n_joints, 2), optional
        Per joint ``(min, max)`` reference the controller accepts, rad.
    allow_out_of_limits : bool
        Return a reference that leaves the limits (the report lists the violations)
        instead of raising :class:`LimitError`.
    tail : float, optional
        Time the reference extends past ``desired``, s (default: twelve of the slowest
        time constants of the inverse filter, at most :data:`TAIL_MAX`, at least ``T``;
        ``2 T`` for a ``"backward"`` servo, whose last sample must see the robot at rest).
    oversample : int
        Samples per grid period taken from a ``desired`` given as a result object.
    delay : int
        The digital controller's computation delay, in its samples: the law's output
        computed at ``t_k`` is applied from ``t_{k+delay}`` (a host loop that reads the
        encoder, computes and writes the D/A in one period has ``delay = 1``; the plant
        side is :class:`~preshape.plants.Unmodeled` ``delay``). The inverse then asks the
        law at ``t_k`` for the output needed at ``t_{k+delay}``: the nominal torque (and a
        cascade's velocity term) of that later sample, the held last one past the end.
        Exact for the delay it is given; the first ``delay`` samples of the motion are
        out of the reference's reach. PD, PID, DDACascade and discrete TransferFunction
        only.
    current_lag : float, optional
        The drive's current loop as a first-order lag between the commanded and the
        applied torque, time constant in s (the plant side is
        :class:`~preshape.plants.Unmodeled` ``current_lag``). The inverse then asks the law
        for the lag's inverse ``u_d + T_c u_d'`` instead of ``u_d`` (friction included): its
        interval mean ``u_k + T_c (u_d(t_{k+1}) - u_d(t_k)) / T`` for ``"zoh"`` (exact in
        the mean over each period; a held command cannot follow the ramp inside it), the
        ramp itself for ``"foh"``. The command stays near ``u_d`` for a
        torque-rate-limited plan (:func:`~preshape.timeopt.solve_smooth`: at most ``T_c``
        times the rate away); a bang-bang switch becomes a one-period pulse of ``T_c / T``
        times the step, which a torque-limited drive clips. Composes with ``delay`` (the
        lag is inverted first, then the command is asked for ``delay`` samples early).
    transport_delay : float
        The robot interface's delay on the reference, s: it applies each sample that much
        late (streamed setpoints interpolated one update behind: the update period; the
        plant side is :class:`~preshape.controllers.IndustrialController`
        ``setpoint_delay``). The reference is then sent that much early, ``y(t_k + L)`` at
        ``t_k``, the last sample held; ``z``, ``u`` and the report stay on the controller's
        own time. A whole number of grid periods, at most :data:`MAX_TRANSPORT_DELAY`. Where
        the controller model is a PD standing in for an unknown one, this is the part of
        the unknown controller a PD cannot represent (Shiller & Chang 1995, sec. 5.6: the
        AdeptOne's 16 ms setpoints).

    Returns
    -------
    Reference

    Raises
    ------
    InputError
        ``desired`` has no ``tau``, or inconsistent arguments.
    ControllerError
        The controller's inverse is improper or unstable (the message says which, for
        which joint, with the offending zeros).
    LimitError
        The reference leaves a limit and ``allow_out_of_limits`` is false.

    Warns
    -----
    PreshapeWarning
        Without ``robot``, ``desired`` ends neither at rest nor with zero torque (the rest
        torque is taken as zero: :func:`rest_torque`); the correction has not settled at
        the end of the tail.

    Examples
    --------
    >>> import numpy as np
    >>> from preshape.controllers import PD
    >>> t = np.arange(0, 0.201, 0.001)
    >>> still = np.zeros((t.size, 1))
    >>> d = Trajectory(t, still, still, still, tau=np.ones_like(still))  # 1 N·m held at rest
    >>> ref = preshape(d, PD(kp=[100.0], kv=[10.0], dt=0.001))
    >>> round(float(ref.z[-1, 0]), 4)  # tends to u/kp = 0.01 rad
    0.01
    """

    desired = _as_trajectory(desired, controller, dt, oversample)
    nj = _check_arguments(desired, controller, hold, friction)
    check_delay(delay, controller)
    check_current_lag(current_lag)
    check_transport_delay(transport_delay)
    T = grid_period(desired, controller, dt)
    polys = [controller_polynomials(controller, j, T) for j in range(nj)]
    for j, p in enumerate(polys):
        check_invertible(p, controller, j)
    if tail is None:
        tail = auto_tail(polys, T)
        if getattr(controller, "feedback", "") == "backward":
            tail = max(tail, 2 * T)   # the last sample's backward velocity is at rest
    elif not (np.isfinite(tail) and tail >= 0):
        raise InputError(f"tail: expected a duration >= 0 s, got {tail}")
    inp = grid_inputs(desired, T, hold, tail, friction, robot, lagged=bool(current_lag))
    law_inputs = ahead(through_lag(inp, current_lag), int(delay))
    z = np.empty_like(inp["x"])
    zd = np.empty_like(z)
    how = []
    for j in range(nj):
        z[:, j], zd[:, j], note = invert_joint(controller, polys[j], law_inputs, j)
        how.append(note)
    y = inp["x"] + z
    yd = inp["xd"] + zd
    t = inp["t"]
    ahead_periods = check_transport_delay(transport_delay, T)
    if ahead_periods:
        y, yd = advanced(y, ahead_periods), advanced(yd, ahead_periods)
    meta = {"kind": "preshaped reference", "controller": type(controller).__name__,
            "dt": T, "hold": hold, "t_desired_end": float(desired.t[-1]),
            **({"delay": int(delay)} if delay else {}),
            **({"current_lag": float(current_lag)} if current_lag else {}),
            **({"transport_delay": float(transport_delay)} if ahead_periods else {}),
            # the robot rests at x_d(0) under the reference x_d(0) before the run: the
            # inverses start from zero state (e_{-1} = 0, controllers.linear). Under gravity
            # the rest reference would need its own correction, which is not modelled here.
            "q0": [float(v) for v in desired.q[0]],
            "y_pre": [float(v) for v in desired.q[0]]}
    traj = Trajectory(t, y, yd, meta=meta)
    xd_traj = Trajectory(t, inp["x"], inp["xd"], inp["xdd"], inp["u"],
                         meta={"kind": "desired on the reference grid", "dt": T})
    report = safety_report(t, z, zd, T, hold, tail, desired, how)
    lim = limits if limits is not None else getattr(robot, "limits", None)
    check_limits(report, t, y, yd, lim, accept_range, nj, allow_out_of_limits)
    check_settled(report, polys, z, zd, T, t)  # a warning, not a refusal
    return Reference(traj, z, report, controller, xd_traj, inp["u"])


def _as_trajectory(desired, controller, dt, oversample) -> Trajectory:
    """``desired`` as a Trajectory: a result object is sampled at ``T / oversample``."""
    if not isinstance(desired, Trajectory) and callable(getattr(desired, "trajectory", None)):
        if int(oversample) != oversample or oversample < 1:
            raise InputError(f"oversample: expected a whole number >= 1, got {oversample}")
        period = controller.dt if getattr(controller, "dt", None) is not None else dt
        if period is None:
            raise InputError("dt: a continuous controller needs the reference sample period")
        desired = desired.trajectory(float(period) / int(oversample))
    if not isinstance(desired, Trajectory):
        raise InputError(f"desired: expected a Trajectory, got {type(desired).__name__}")
    return desired


def check_delay(delay: int, controller: LinearController) -> None:
    """Refuse a computation delay the inverse cannot model for ``controller``.

    Parameters
    ----------
    delay : int
        Samples (``preshape(..., delay=)``).
    controller : PD, PositionServo, PID, DDACascade or TransferFunction
        The controller model.

    Raises
    ------
    InputError
        ``delay`` is not a whole number in ``[0, MAX_DELAY]``, or is given for a
        continuous law or a PositionServo.
    """
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise InputError(f"delay: expected a whole number of controller samples >= 0, got {delay!r}")
    if delay and (controller.dt is None or isinstance(controller, PositionServo)):
        kind = "a continuous controller" if controller.dt is None else "a PositionServo"
        raise InputError(f"delay: {delay} samples given for {kind}; a computation delay is "
                         "modelled for the digital PD, PID, DDACascade and TransferFunction laws")
    if delay > MAX_DELAY:
        raise InputError(f"delay: {delay} samples, more than {MAX_DELAY} (MAX_DELAY)")


def check_current_lag(current_lag: float | None) -> None:
    """Refuse a current-loop lag the inverse cannot model.

    Parameters
    ----------
    current_lag : float or None
        Time constant, s (``preshape(..., current_lag=)``); None for none.

    Raises
    ------
    InputError
        ``current_lag`` is not a number in ``(0, MAX_CURRENT_LAG]``.
    """
    if current_lag is None:
        return
    if isinstance(current_lag, bool) or not isinstance(current_lag, (int, float, np.integer, np.floating)) \
            or not (np.isfinite(current_lag) and 0 < current_lag <= MAX_CURRENT_LAG):
        raise InputError(f"current_lag: expected a time constant in (0, {MAX_CURRENT_LAG:g}] s "
                         f"(MAX_CURRENT_LAG), got {current_lag!r:.60}")


def check_transport_delay(transport_delay: float, T: float | None = None) -> int:
    """Refuse a transport delay the reference cannot be sent ahead of; its grid periods.

    Parameters
    ----------
    transport_delay : float
        s (``preshape(..., transport_delay=)``).
    T : float, optional
        The reference's grid period, s: the delay must be a whole number of them (not
        checked without it).

    Returns
    -------
    int
        The delay in grid periods (0 without ``T``).

    Raises
    ------
    InputError
        ``transport_delay`` is not a number in ``[0, MAX_TRANSPORT_DELAY]``, or not a whole
        number of periods.
    """
    L = transport_delay
    if isinstance(L, bool) or not isinstance(L, (int, float, np.integer, np.floating)) \
            or not (np.isfinite(L) and 0 <= L <= MAX_TRANSPORT_DELAY):
        raise InputError(f"transport_delay: expected a duration in [0, {MAX_TRANSPORT_DELAY:g}] s "
                         f"(MAX_TRANSPORT_DELAY), got {L!r:.60}")
    if T is None or not L:
        return 0
    m = round(float(L) / T)
    if abs(m * T - L) > 1e-9 * max(float(L), T):
        raise InputError(f"transport_delay: {float(L):g} s is not a whole number of the reference's "
                         f"{T:g} s periods")
    return int(m)


def _check_arguments(desired: Trajectory, controller, hold: str, friction) -> int:
    """Validate the controller, hold and friction against ``desired``; its joint count."""
    if desired.tau is None:
        raise InputError("desired.tau: the desired trajectory has no nominal torques; "
                         "preshaping filters them through the controller inverse")
    if not isinstance(controller, (PD, PositionServo, PID, DDACascade, TransferFunction)):
        raise InputError(f"controller: expected a preshape.controllers model, got "
                         f"{type(controller).__name__}")
    nj = desired.n_joints
    if controller.n_joints != nj:
        raise InputError(f"controller has {controller.n_joints} joints, desired has {nj}")
    if hold not in HOLDS:
        raise InputError(f"hold: expected 'zoh' or 'foh', got {hold!r}")
    if controller.dt is not None and hold == "foh":
        raise InputError(f"hold: 'foh' is for continuous controllers; this controller holds its "
                         f"torque over its period {controller.dt} s, use 'zoh'")
    if friction is not None and not isinstance(friction, Friction):
        raise InputError(f"friction: expected a preshape.robots.Friction, got "
                         f"{type(friction).__name__}")
    if friction is not None and np.size(friction.coulomb) != nj:
        raise InputError(f"friction has {np.size(friction.coulomb)} joints, desired has {nj}")
    return nj
