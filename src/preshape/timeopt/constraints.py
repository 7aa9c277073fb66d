"""Limits along a path, as objects: each supplies rows to the time-optimal solver.

Every limit is one of two canonical forms at each path point ``s`` (toppra's idea; Pham &
Pham 2018), in the path speed ``sd``, ``x = sd²`` and the path acceleration ``u = sdd``:

* **second order** (:class:`Rows`), one row per limited quantity ``r``::

      lo_r(s) <= a_r(s) u + b_r(s) x + c_r(s) + fc_r sign(q'_j(s)) + v_r(s) sd <= hi_r(s)

  joint torques (:class:`JointTorqueLimit`: ``a = M q'``, ``b = M q'' + h(q, q')``,
  ``c = g``, Coulomb ``fc`` and viscous ``v = Fv q'`` friction), joint accelerations
  (:class:`JointAccelerationLimit`: ``qdd = q' u + q'' x``), and any user constraint of
  this form (:class:`SecondOrderConstraint`);
* **first order** (:class:`SpeedRows`), ``w_k(s) sd <= vmax_k`` with ``w_k >= 0``: joint
  speeds (:class:`JointVelocityLimit`: ``w = |q'_j|``) and the tool point's linear speed
  (:class:`ToolSpeedLimit`: ``w = |J q'|``).

The solver (:func:`preshape.timeopt.solve`) never needs to know which kind of limit a row
came from: a new limit is a new small class whose :meth:`Constraint.rows` fills one of the
two forms from a :class:`PathSamples`. Every row has a name (``"torque joint 2"``) that
error messages and :meth:`~preshape.timeopt.TimeOptimalResult.active_constraints` use, and
a scale (the larger finite bound magnitude) that relative tolerances refer to.

**Planning limits and hardware limits.** A robot's :attr:`~preshape.robots.Robot.limits`
are its hardware limits; ``fraction`` plans at a fraction of them, which leaves headroom
for the preshaping correction and for what the model does not know (see
:data:`DEFAULT_HEADROOM` and ``docs/scenario.md``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InputError, joint_name
from ..paths.base import JointPath
from ..robots.base import Robot, per_joint

__all__ = ["Constraint", "DEFAULT_HEADROOM", "JointAccelerationLimit", "JointTorqueLimit",
           "JointVelocityLimit", "PathSamples", "Rows", "SecondOrderConstraint", "SpeedRows",
           "ToolSpeedLimit"]

#: Planning fractions of the hardware limits that scenario files use by default
#: (``[plan] torque_fraction``, ``velocity_fraction``; :func:`~preshape.timeopt.solve`
#: itself plans at the limits it is given). Under feedback the applied torque overshoots
#: the nominal one a little at torque switches (0.2-0.9 % on the shipped simulated
#: examples planned at their full torque), and the preshaped reference's velocity
#: ``dy/dt = dx_d/dt + dz/dt`` exceeds the planned joint speed where the correction
#: changes (0.956 of the limit on ``pinocchio_serial3.toml`` planned at its full speed):
#: at 0.95 and 0.85 neither reaches the hardware limit (measurements in
#: ``docs/scenario.md``).
DEFAULT_HEADROOM = {"torque_fraction": 0.95, "velocity_fraction": 0.85}


class PathSamples:
    """The path and the robot at path points ``s``: what constraints build their rows from.

    Evaluated once per set of points and shared by every constraint: ``q``, ``dq``
    (``q'``), ``ddq`` (``q''``) from the path; the robot's path dynamics
    (:meth:`~preshape.robots.Robot.path_dynamics`) and the tool point's speed per unit of
    ``s`` are computed on first use.

    Parameters
    ----------
    robot : Robot
        The robot.
    path : JointPath
        The path.
    s : ndarray, shape (n_points,)
        Path parameters (m for workspace paths).

    Attributes
    ----------
    s : ndarray, shape (n_points,)
    q, dq, ddq : ndarray, shape (n_points, n_joints)
        ``q(s)`` (rad), ``q'(s)``, ``q''(s)``.
    """

    def __init__(self, robot: Robot, path: JointPath, s: ArrayLike) -> None:
        self.robot, self.path = robot, path
        self.s = np.asarray(s, dtype=float)
        q, dq, ddq = path.evaluate(self.s)
        self.q = np.asarray(q, dtype=float)
        self.dq = np.asarray(dq, dtype=float)
        self.ddq = np.asarray(ddq, dtype=float)
        self._dynamics: tuple | None = None

    @property
    def n_points(self) -> int:
        """Number of path points."""
        return self.s.size

    def dynamics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, c)`` of the robot along the path, each (n_points, n_joints), cached.

        ``a = M q'``, ``b = M q'' + h(q, q')``, ``c = g(q)`` (friction apart).
        """
        if self._dynamics is None:
            a, b, c = self.robot.path_dynamics(self.q, self.dq, self.ddq)
            self._dynamics = (np.asarray(a, float), np.asarray(b, float), np.asarray(c, float))
        return self._dynamics

    def tool_speed(self) -> tuple[np.ndarray, np.ndarray]:
        """The tool point's speed per unit path speed, ``w = |J(q) q'|``, and ``dw/ds``,
        each shape (n_points,).

        For a workspace path parameterized by the tool's arc length ``w`` is 1.
        ``dw/ds = v·(J q'' + J'(q, q') q') / w`` with ``v = J q'`` (0 where ``w`` is 0).
        """
        J = self.robot.jacobian(self.q)
        v = np.einsum("nij,nj->ni", J, self.dq)
        dv = np.einsum("nij,nj->ni", J, self.ddq) + self.robot.jacobian_dot_qd(self.q, self.dq)
        w = np.linalg.norm(v, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            dw = np.where(w > 0, np.einsum("ni,ni->n", v, dv) / w, 0.0)
        return w, dw


@dataclass
class Rows:
    """Second-order rows ``lo <= a u + b x + c + coulomb sign(q'_joint) + v sd <= hi``.

    Parameters
    ----------
    a, b, c, v : ndarray, shape (n_points, m)
        Coefficients of the path acceleration ``u`` (per unit of ``s``/s²), of ``x =
        sd²``, the constant term, and of ``sd`` (a viscous term), in the row's unit.
    lo, hi : ndarray, shape (n_points, m)
        Bounds (``-inf``/``inf``: none).
    names : list of str
        One name per row, e.g. ``"torque joint 1"``.
    coulomb : ndarray, shape (m,), optional
        Magnitude of a Coulomb term ``coulomb_r sign(q'_j)`` (default 0).
    joint : ndarray of int, shape (m,), optional
        The joint ``j`` whose ``q'`` sign the Coulomb term follows (-1: none).
    static : list of bool, optional
        Whether the row is a joint torque, whose constant term must be held at rest
        (messages say "needs ... to hold still").
    unit : list of str, optional
        Each row's unit, for messages (``"N·m"``).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    v: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    names: list[str]
    coulomb: np.ndarray = field(default_factory=lambda: np.zeros(0))
    joint: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    static: list[bool] = field(default_factory=list)
    unit: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:   # the defaults: no Coulomb term, not a joint torque
        m = len(self.names)
        if not np.size(self.coulomb):
            self.coulomb = np.zeros(m)
        if not np.size(self.joint):
            self.joint = np.full(m, -1, dtype=np.int64)
        if not self.static:
            self.static = [False] * m
        if not self.unit:
            self.unit = [""] * m


@dataclass
class SpeedRows:
    """First-order rows ``w sd <= vmax`` (``w >= 0``): ``x <= (vmax / w)²``.

    Parameters
    ----------
    w : ndarray, shape (n_points, k)
        Speed of the limited quantity per unit path speed (rad or m per unit of ``s``).
    vmax : ndarray, shape (k,)
        The speed limits (rad/s, m/s), > 0.
    names : list of str
        One name per row, e.g. ``"speed joint 1"``.
    unit : list of str, optional
        Units of ``vmax`` for messages.
    dw : ndarray, shape (n_points, k), optional
        ``dw/ds`` (NaN or omitted: unknown). With it the solver interpolates ``w`` inside
        a segment to fifth order and evaluates the path there only where that
        interpolation is not accurate enough; without it, wherever the speed is near its
        limit.
    """

    w: np.ndarray
    vmax: np.ndarray
    names: list[str]
    unit: list[str] = field(default_factory=list)
    dw: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not self.unit:
            self.unit = [""] * len(self.names)
        if self.dw is None:
            self.dw = np.full(np.shape(self.w), np.nan)


class Constraint(ABC):
    """A limit along the path (the extension point: subclass it for a new kind).

    Attributes
    ----------
    first_order : bool
        True for a limit whose :meth:`rows` are :class:`SpeedRows` (they are then
        evaluated without the robot's dynamics where only speeds are needed).
    """

    first_order: bool = False

    @abstractmethod
    def rows(self, samples: PathSamples, friction: bool) -> Rows | SpeedRows:
        """The constraint's rows at the samples' path points.

        Parameters
        ----------
        samples : PathSamples
            The path and robot at the points.
        friction : bool
            Whether friction is part of the dynamics (torque rows use it).

        Returns
        -------
        Rows or SpeedRows
        """


def _bounds(lo_name: str, hi_name: str, lo, hi, n: int, unit: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint ``(lo, hi)``; ``lo`` defaults to ``-hi``; ``lo < hi`` (errors name the fields)."""
    hi_ = per_joint(hi_name, hi, n)
    lo_ = -hi_ if lo is None else per_joint(lo_name, lo, n)
    for j in range(n):
        if not lo_[j] < hi_[j]:
            raise InputError(f"{lo_name} of {joint_name(j)} is {lo_[j]:g} {unit}, must be below "
                             f"{hi_name} {hi_[j]:g} {unit}")
    return lo_, hi_


def _shrink(lo: np.ndarray, hi: np.ndarray, f: float) -> tuple[np.ndarray, np.ndarray]:
    """``f`` times each bound where the range contains 0; else about its midpoint."""
    if f == 1.0:
        return lo, hi
    straddle = (lo <= 0) & (hi >= 0)
    mid = np.where(straddle, 0.0, 0.5 * (lo + hi))
    with np.errstate(invalid="ignore"):
        return (np.where(np.isfinite(lo), mid + f * (lo - mid), lo),
                np.where(np.isfinite(hi), mid + f * (hi - mid), hi))


def _per_point(bound: np.ndarray, npts: int) -> np.ndarray:
    """``bound`` (m,) repeated at ``npts`` points, shape (npts, m) (a new array: cheaper
    than ``np.broadcast_to`` and the copy that the problem makes of it)."""
    out = np.empty((npts, bound.shape[0]))
    out[:] = bound
    return out


def _fraction(value: float, what: str) -> float:
    f = float(value)
    if not (np.isfinite(f) and 0 < f <= 1):
        raise InputError(f"{what}: expected a fraction in (0, 1] of the hardware limit, got {value!r}")
    return f


class JointTorqueLimit(Constraint):
    """Joint torques within limits: ``tau_min <= M qdd + h + g + tau_f <= tau_max``.

    Parameters
    ----------
    tau_min, tau_max : float or array_like, shape (n_joints,), optional
        Hardware torque limits, N·m (default the robot's ``limits``; ``tau_min`` defaults
        to ``-tau_max`` when only ``tau_max`` is given). Asymmetric limits are allowed.
    fraction : float, optional
        Plan at this fraction of the limits, in (0, 1] (default 1): each bound times
        ``fraction`` where the range contains zero, else the range shrunk about its middle.
    """

    def __init__(self, tau_min: ArrayLike | None = None, tau_max: ArrayLike | None = None, *,
                 fraction: float = 1.0) -> None:
        self.tau_min, self.tau_max = tau_min, tau_max
        self.fraction = _fraction(fraction, "JointTorqueLimit.fraction")

    def limits(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        """The planning torque limits ``(lo, hi)``, each shape (n_joints,), N·m.

        Parameters
        ----------
        robot : Robot
            Gives the joint count and the default (hardware) limits.
        """
        n = robot.n_joints
        if self.tau_max is None and self.tau_min is None:
            lo, hi = robot.limits.tau_min, robot.limits.tau_max
        else:
            lo, hi = _bounds("tau_min", "tau_max", self.tau_min,
                             robot.limits.tau_max if self.tau_max is None else self.tau_max, n, "N·m")
        return _shrink(np.asarray(lo, float), np.asarray(hi, float), self.fraction)

    def rows(self, samples: PathSamples, friction: bool) -> Rows:
        robot = samples.robot
        a, b, c = samples.dynamics()
        lo, hi = self.limits(robot)
        n = robot.n_joints
        npts = samples.n_points
        fc = np.asarray(robot.friction.coulomb, float) if friction else np.zeros(n)
        v = robot.friction.viscous * samples.dq if friction else np.zeros_like(a)
        return Rows(a=a, b=b, c=c, v=v, lo=_per_point(lo, npts), hi=_per_point(hi, npts),
                    names=[f"torque {joint_name(j)}" for j in range(n)], coulomb=fc,
                    joint=np.arange(n, dtype=np.int64), static=[True] * n, unit=["N·m"] * n)


class JointAccelerationLimit(Constraint):
    """Joint accelerations within limits: ``qdd_min <= q' u + q'' x <= qdd_max``.

    Parameters
    ----------
    qdd_max : float or array_like, shape (n_joints,)
        Acceleration limits, rad/s² (m/s² for prismatic joints), > 0 (``inf``: none).
    qdd_min : float or array_like, shape (n_joints,), optional
        Lower limits (default ``-qdd_max``).
    """

    def __init__(self, qdd_max: ArrayLike, qdd_min: ArrayLike | None = None) -> None:
        self.qdd_max, self.qdd_min = qdd_max, qdd_min

    def rows(self, samples: PathSamples, friction: bool) -> Rows:
        n = samples.dq.shape[1]
        lo, hi = _bounds("qdd_min", "qdd_max", self.qdd_min, self.qdd_max, n, "rad/s²")
        npts = samples.n_points
        return Rows(a=samples.dq, b=samples.ddq, c=np.zeros((npts, n)), v=np.zeros((npts, n)),
                    lo=_per_point(lo, npts), hi=_per_point(hi, npts),
                    names=[f"acceleration {joint_name(j)}" for j in range(n)],
                    unit=["rad/s²"] * n)


class JointVelocityLimit(Constraint):
    """Joint speeds within limits: ``|q'_j| sd <= qd_max_j``, between grid points too.

    Parameters
    ----------
    qd_max : float or array_like, shape (n_joints,), optional
        Hardware speed limits, rad/s (default the robot's ``limits.qd_max``).
    fraction : float, optional
        Plan at this fraction of the limits, in (0, 1] (default 1).
    """

    first_order = True

    def __init__(self, qd_max: ArrayLike | None = None, *, fraction: float = 1.0) -> None:
        self.qd_max = qd_max
        self.fraction = _fraction(fraction, "JointVelocityLimit.fraction")

    def limits(self, robot: Robot) -> np.ndarray:
        """The planning speed limits, shape (n_joints,), rad/s.

        Parameters
        ----------
        robot : Robot
            Gives the joint count and the default (hardware) limits.
        """
        vmax = (robot.limits.qd_max if self.qd_max is None
                else per_joint("qd_max", self.qd_max, robot.n_joints, positive=True))
        return self.fraction * np.asarray(vmax, float)

    def rows(self, samples: PathSamples, friction: bool) -> SpeedRows:
        n = samples.dq.shape[1]
        return SpeedRows(w=np.abs(samples.dq), vmax=self.limits(samples.robot),
                         names=[f"speed {joint_name(j)}" for j in range(n)], unit=["rad/s"] * n,
                         dw=np.sign(samples.dq) * samples.ddq)


class ToolSpeedLimit(Constraint):
    """The tool point's linear speed within a limit: ``|J(q) q'| sd <= v_max``.

    Parameters
    ----------
    v_max : float
        Speed limit, m/s, > 0.
    """

    first_order = True

    def __init__(self, v_max: float) -> None:
        v = float(v_max)
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"tool speed limit: expected a speed > 0 in m/s, got {v_max!r}")
        self.v_max = v

    def rows(self, samples: PathSamples, friction: bool) -> SpeedRows:
        w, dw = samples.tool_speed()
        return SpeedRows(w=w[:, None], vmax=np.array([self.v_max]), names=["tool speed"],
                         unit=["m/s"], dw=dw[:, None])


class SecondOrderConstraint(Constraint):
    """A user's limit ``lo(s) <= a(s) sdd + b(s) sd² + c(s) + v(s) sd <= hi(s)``.

    Parameters
    ----------
    coefficients : callable
        ``coefficients(samples) -> (a, b, c)`` or ``(a, b, c, v)``, each of shape
        ``(n_points, m)`` (``samples`` is a :class:`PathSamples`: ``s``, ``q``, ``dq``,
        ``ddq``, and ``samples.dynamics()`` for the robot's own coefficients). ``v`` is a
        term linear in the path speed, e.g. viscous friction.
    lo, hi : float, array_like of shape (m,), or callable
        Bounds; a callable takes ``s`` (shape (n_points,)) and returns shape
        ``(n_points, m)``. ``-inf``/``inf``: none.
    names : sequence of str, optional
        One name per row (default ``"constraint 1"``...).

    Examples
    --------
    The torque of joint 1 plus half that of joint 2 within ±20 N·m::

        SecondOrderConstraint(lambda p: tuple(x[:, :1] + 0.5 * x[:, 1:2]
                                              for x in p.dynamics()), -20.0, 20.0)
    """

    def __init__(self, coefficients: Callable[[PathSamples], tuple], lo: ArrayLike | Callable,
                 hi: ArrayLike | Callable, names: Sequence[str] | None = None) -> None:
        if not callable(coefficients):
            raise InputError("SecondOrderConstraint.coefficients: expected a callable "
                             "coefficients(samples) -> (a, b, c[, v])")
        self.coefficients, self.lo, self.hi, self.names = coefficients, lo, hi, names

    def rows(self, samples: PathSamples, friction: bool) -> Rows:
        out = self.coefficients(samples)
        if not isinstance(out, tuple) or len(out) not in (3, 4):
            raise InputError("SecondOrderConstraint.coefficients: expected a tuple (a, b, c) or "
                             f"(a, b, c, v), got {type(out).__name__}")
        arrays = [np.asarray(x, dtype=float) for x in out]
        npts = samples.n_points
        a = arrays[0]
        if a.ndim != 2 or a.shape[0] != npts:
            raise InputError(f"SecondOrderConstraint.coefficients: a has shape {a.shape}, "
                             f"expected ({npts}, m)")
        m = a.shape[1]
        for name, x in zip("abcv", arrays, strict=False):
            if x.shape != (npts, m):
                raise InputError(f"SecondOrderConstraint.coefficients: {name} has shape {x.shape}, "
                                 f"expected ({npts}, {m})")
            if not np.isfinite(x).all():
                raise InputError(f"SecondOrderConstraint.coefficients: {name} is not finite")
        v = arrays[3] if len(arrays) == 4 else np.zeros((npts, m))
        lo, hi = (self._bound(bd, samples.s, m, what) for bd, what in ((self.lo, "lo"), (self.hi, "hi")))
        names = list(self.names) if self.names is not None else [f"constraint {r + 1}" for r in range(m)]
        if len(names) != m:
            raise InputError(f"SecondOrderConstraint.names: {len(names)} names for {m} rows")
        bad = np.argwhere(~(lo < hi))
        if bad.size:
            i, r = bad[0]
            raise InputError(f"{names[r]}: lower bound {lo[i, r]:g} is not below the upper bound "
                             f"{hi[i, r]:g} at s = {samples.s[i]:.4g}")
        return Rows(a=a, b=arrays[1], c=arrays[2], v=v, lo=lo, hi=hi, names=names)

    @staticmethod
    def _bound(bound, s: np.ndarray, m: int, what: str) -> np.ndarray:
        value = bound(s) if callable(bound) else bound
        arr = np.asarray(value, dtype=float)
        if arr.ndim <= 1:
            arr = np.broadcast_to(arr, (s.size, m)) if arr.size in (1, m) else arr
        if arr.shape != (s.size, m) or np.isnan(arr).any():
            raise InputError(f"SecondOrderConstraint.{what}: expected a number, {m} numbers or "
                             f"shape ({s.size}, {m}) without NaN, got shape {np.shape(value)}")
        return arr


def keyword_limits(robot: Robot, tau_min: ArrayLike | None, tau_max: ArrayLike | None,
                   qd_max: ArrayLike | None, qdd_max: ArrayLike | None,
                   tool_speed: float | None) -> list[Constraint]:
    """The second-order limits that :func:`~preshape.timeopt.solve`'s keywords stand for.

    Parameters
    ----------
    robot : Robot
        Its ``limits`` are used where a keyword is None (torque, joint speed).
    tau_min, tau_max : array_like, shape (n_joints,), optional
        Torque limits, N·m.
    qd_max, qdd_max : array_like, shape (n_joints,), optional
        Joint speed (rad/s) and acceleration (rad/s²) limits.
    tool_speed : float, optional
        The tool point's linear speed limit, m/s.

    Returns
    -------
    list of Constraint
        The torque limit; the speed limit where one joint has a finite one; the
        acceleration and tool-speed limits when given.
    """
    base: list[Constraint] = [JointTorqueLimit(tau_min, tau_max)]
    vmax = JointVelocityLimit(qd_max)
    if np.isfinite(vmax.limits(robot)).any():
        base.append(vmax)
    if qdd_max is not None:
        base.append(JointAccelerationLimit(qdd_max))
    if tool_speed is not None:
        base.append(ToolSpeedLimit(tool_speed))
    return base


def merged(base: Sequence, given: Sequence) -> list:
    """``base``'s limits each replaced by a ``given`` one of the same class, then ``given``.

    Parameters
    ----------
    base : sequence of constraints
        The keywords' limits (:func:`keyword_limits`).
    given : sequence of constraints
        The ``constraints=`` argument, validated by the caller.

    Returns
    -------
    list
    """
    kinds = {type(c) for c in given}
    return [c for c in base if type(c) not in kinds] + list(given)
