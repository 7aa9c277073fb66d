"""Third-order limits along a path: joint torque rate and joint jerk.

Along a path ``q(s)`` with path speed ``sd``, path acceleration ``u = sdd`` and its time
derivative ``du/dt = sd u'`` (``u'`` = ``du/ds``), both limited quantities are, at every
path point, of one canonical form (:class:`RateRows`)::

    lo_r <= A_r (du/dt) + sd (B_r u + C_r x + D_r) + E_r x + F_r u <= hi_r,   x = sd²

* joint jerk (:class:`JointJerkLimit`), ``d³q/dt³ = q' du/dt + sd (3 q'' u + q''' x)``:
  ``A = q'``, ``B = 3 q''``, ``C = q'''``, ``D = E = F = 0``;
* joint torque rate (:class:`JointTorqueRateLimit`), the time derivative of the torque
  ``tau = a u + b x + c + Fv q' sd`` of :mod:`preshape.timeopt.constraints`:
  ``A = a``, ``B = a' + 2 b``, ``C = b'``, ``D = c'``, ``E = Fv q''``, ``F = Fv q'``
  (``'`` = ``d/ds``). The Coulomb term ``Fc sign(q'_j)`` is constant between the joint's
  reversals and jumps by ``2 Fc`` at each; no motion that keeps moving along the path can
  ramp it, so its jumps are not part of the rate (the limit bounds the rate of the rest of
  the torque, which is what the drive must produce smoothly);
* the speed of a position servo's reference (:class:`ServoReferenceSpeedLimit`), ``qd +
  (dtau/dt + kv qdd) / kp``: the torque rate's rows over ``kp`` plus ``q' sd`` and
  ``kv (q'' x + q' u) / kp``.

The derivatives along the path that the path does not give (``q'''`` and ``a', b', c'``)
come from :func:`stretch_derivative`: a five-point (fourth-order) finite difference with
the weights of Fornberg (1988) for non-uniform points, of the exact ``q''`` and of the
exact coefficients at the solver's own sample points, never across a spline knot (where
``q'''`` jumps) or a path end. ``tests/test_smooth.py`` checks the resulting jerk and
torque rate against central differences in time of the exactly sampled motion.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InputError, joint_name
from ..paths.base import JointPath
from ..robots.base import Robot, per_joint

__all__ = ["JointJerkLimit", "JointTorqueRateLimit", "RateRows", "ServoReferenceSpeedLimit",
           "ThirdOrderConstraint", "ThirdOrderSamples", "stretch_derivative"]


def stretch_derivative(s: np.ndarray, f: np.ndarray, stretch: np.ndarray) -> np.ndarray:
    """``df/ds`` at points ``s`` from the values ``f``, within stretches, fourth order.

    Each point's derivative uses five consecutive points of its own stretch (centred
    where the stretch allows, one-sided at its ends), weighted by the exact derivative of
    their Lagrange interpolant (Fornberg's weights for non-uniform points).

    Parameters
    ----------
    s : ndarray, shape (n_points,)
        Path parameters, increasing within each stretch.
    f : ndarray, shape (n_points, m)
        Values at the points.
    stretch : ndarray of int, shape (n_points,)
        Stretch label of each point, non-decreasing; points of one stretch are contiguous
        and a stretch has at least 5 points.

    Returns
    -------
    ndarray, shape (n_points, m)
    """
    n = s.size
    starts = np.flatnonzero(np.r_[True, stretch[1:] != stretch[:-1]])
    ends = np.r_[starts[1:], n]
    if np.any(ends - starts < 5):
        raise InputError("stretch_derivative: every stretch needs at least 5 points")
    first = np.repeat(starts, ends - starts)
    last = np.repeat(ends, ends - starts)
    idx = np.arange(n)
    w0 = np.clip(idx - 2, first, last - 5)
    win = w0[:, None] + np.arange(5)[None, :]            # (n, 5) point indices
    sw = s[win] - s[:, None]                             # offsets of the window's points
    # derivative at 0 of the Lagrange basis: l_k'(0) = sum_{m != k} prod_{l != k, m} (-s_l)
    #                                               / prod_{l != k} (s_k - s_l)
    wts = np.zeros((n, 5))
    for k in range(5):
        others = [m for m in range(5) if m != k]
        den = np.prod([sw[:, k] - sw[:, m] for m in others], axis=0)
        num = np.zeros(n)
        for m in others:
            term = np.ones(n)
            for ll in others:
                if ll != m:
                    term = term * (-sw[:, ll])
            num += term
        wts[:, k] = num / den
    return np.einsum("nk,nkm->nm", wts, f[win])


class ThirdOrderSamples:
    """The path, the robot and the derivatives along the path at the solver's points.

    Parameters
    ----------
    robot : Robot
    path : JointPath
    s : ndarray, shape (n_points,)
        Path parameters, grouped in stretches (see :func:`stretch_derivative`).
    q, dq, ddq : ndarray, shape (n_points, n_joints)
        ``q(s)``, ``q'``, ``q''`` (exact, from the path).
    stretch : ndarray of int, shape (n_points,)
        Stretch labels (a new stretch at every spline knot).
    dynamics : tuple of ndarray, optional
        ``(a, b, c)`` at the points (:meth:`Robot.path_dynamics`), if already known.

    Attributes
    ----------
    dddq : ndarray, shape (n_points, n_joints)
        ``q'''`` (fourth-order difference of the exact ``q''`` within each stretch).
    """

    def __init__(self, robot: Robot, path: JointPath, s: np.ndarray, q: np.ndarray,
                 dq: np.ndarray, ddq: np.ndarray, stretch: np.ndarray,
                 dynamics: tuple | None = None) -> None:
        self.robot, self.path = robot, path
        self.s, self.q, self.dq, self.ddq = s, q, dq, ddq
        self.stretch = stretch
        self._dynamics = dynamics
        self._rates: tuple | None = None
        self.dddq = stretch_derivative(s, ddq, stretch)

    @property
    def n_points(self) -> int:
        """Number of points."""
        return self.s.size

    def dynamics(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, c)`` of the robot along the path, each (n_points, n_joints), cached."""
        if self._dynamics is None:
            a, b, c = self.robot.path_dynamics(self.q, self.dq, self.ddq)
            self._dynamics = (np.asarray(a, float), np.asarray(b, float), np.asarray(c, float))
        return self._dynamics

    def dynamics_rates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a', b', c')`` (``d/ds``), each (n_points, n_joints), cached."""
        if self._rates is None:
            a, b, c = self.dynamics()
            both = stretch_derivative(self.s, np.hstack([a, b, c]), self.stretch)
            n = a.shape[1]
            self._rates = (both[:, :n], both[:, n:2 * n], both[:, 2 * n:])
        return self._rates


@dataclass
class RateRows:
    """Third-order rows ``lo <= A du/dt + sd (B u + C x + D) + E x + F u <= hi``.

    Parameters
    ----------
    A, B, C, D, E, F : ndarray, shape (n_points, m)
        Coefficients (module docstring), in the row's unit per unit of the path quantity.
    lo, hi : ndarray, shape (m,)
        Bounds (``-inf``/``inf``: none), in the row's unit (N·m/s, rad/s³).
    names : list of str
        One name per row, e.g. ``"torque rate joint 1"``.
    unit : list of str, optional
        Each row's unit, for messages.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    F: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    names: list[str]
    unit: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.unit:
            self.unit = [""] * len(self.names)


class ThirdOrderConstraint(ABC):
    """A limit on a third-order quantity along the path (subclass it for a new kind).

    Solved by :func:`preshape.timeopt.solve_smooth` together with the second-order
    limits of :mod:`preshape.timeopt.constraints`.
    """

    @abstractmethod
    def rows(self, samples: ThirdOrderSamples, friction: bool) -> RateRows:
        """The constraint's rows at the samples' path points.

        Parameters
        ----------
        samples : ThirdOrderSamples
            The path, the robot and the derivatives along the path.
        friction : bool
            Whether friction is part of the dynamics.

        Returns
        -------
        RateRows
        """

    @abstractmethod
    def limits(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        """The bounds ``(lo, hi)``, each shape (n_joints,).

        Parameters
        ----------
        robot : Robot
            Gives the joint count.
        """


def _rate_bounds(lo_name: str, hi_name: str, lo, hi, n: int, unit: str
                 ) -> tuple[np.ndarray, np.ndarray]:
    hi_ = per_joint(hi_name, hi, n, positive=True)
    lo_ = -hi_ if lo is None else per_joint(lo_name, lo, n)
    for j in range(n):
        if not lo_[j] < 0.0:
            raise InputError(f"{lo_name} of {joint_name(j)} is {lo_[j]:g} {unit}, must be "
                             "below 0 (a motion from rest and back needs both signs)")
    return lo_, hi_


class JointTorqueRateLimit(ThirdOrderConstraint):
    """Joint torque rates within limits: ``rate_min <= d tau / dt <= rate_max``.

    The torque is the one of :class:`~preshape.timeopt.constraints.JointTorqueLimit`
    (rigid body, gravity, viscous friction); the jumps of its Coulomb term at a joint's
    reversals are not part of the rate (module docstring).

    Parameters
    ----------
    rate_max : float or array_like, shape (n_joints,)
        Limits, N·m/s, > 0 (``inf``: none).
    rate_min : float or array_like, shape (n_joints,), optional
        Lower limits, N·m/s, < 0 (default ``-rate_max``).
    """

    def __init__(self, rate_max: ArrayLike, rate_min: ArrayLike | None = None) -> None:
        self.rate_max, self.rate_min = rate_max, rate_min

    def limits(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        return _rate_bounds("rate_min", "rate_max", self.rate_min, self.rate_max,
                            robot.n_joints, "N·m/s")

    def rows(self, samples: ThirdOrderSamples, friction: bool) -> RateRows:
        robot = samples.robot
        n = robot.n_joints
        a, b, _ = samples.dynamics()
        da, db, dc = samples.dynamics_rates()
        fv = np.asarray(robot.friction.viscous, float) if friction else np.zeros(n)
        lo, hi = self.limits(robot)
        return RateRows(A=a, B=da + 2.0 * b, C=db, D=dc, E=fv * samples.ddq, F=fv * samples.dq,
                        lo=lo, hi=hi, names=[f"torque rate {joint_name(j)}" for j in range(n)],
                        unit=["N·m/s"] * n)


class JointJerkLimit(ThirdOrderConstraint):
    """Joint jerks within limits: ``jerk_min <= d³q/dt³ <= jerk_max``.

    Parameters
    ----------
    jerk_max : float or array_like, shape (n_joints,)
        Limits, rad/s³ (m/s³ for prismatic joints), > 0 (``inf``: none).
    jerk_min : float or array_like, shape (n_joints,), optional
        Lower limits, < 0 (default ``-jerk_max``).
    """

    def __init__(self, jerk_max: ArrayLike, jerk_min: ArrayLike | None = None) -> None:
        self.jerk_max, self.jerk_min = jerk_max, jerk_min

    def limits(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        return _rate_bounds("jerk_min", "jerk_max", self.jerk_min, self.jerk_max,
                            robot.n_joints, "rad/s³")

    def rows(self, samples: ThirdOrderSamples, friction: bool) -> RateRows:
        n = samples.dq.shape[1]
        lo, hi = self.limits(samples.robot)
        z = np.zeros_like(samples.dq)
        return RateRows(A=samples.dq, B=3.0 * samples.ddq, C=samples.dddq, D=z, E=z, F=z,
                        lo=lo, hi=hi, names=[f"jerk {joint_name(j)}" for j in range(n)],
                        unit=["rad/s³"] * n)


class ServoReferenceSpeedLimit(ThirdOrderConstraint):
    """The speed of the reference a position servo needs, within the joints' speed limits.

    A servo ``u = kp (y - q) - kv qd`` applies the torque ``u`` only while its reference
    leads the motion: ``y = q + (u + kv qd) / kp``, so the reference's speed is ``dy/dt =
    qd + (du/dt + kv qdd) / kp`` (Shiller & Chang 1995, eq. 9 for this controller): the
    torque's rate and the joint acceleration, each over the servo's gains, add to the
    joint speed. This limit keeps ``|dy/dt| <= fraction qd_max`` along the motion, with
    ``u`` the torque of :class:`JointTorqueRateLimit` (rigid body, gravity, viscous
    friction; a Coulomb term's jumps at a joint's reversals step the reference by ``2 Fc /
    kp``, not part of the rate). A preshaped reference (:func:`preshape.preshaping.preshape`
    with this servo) then stays within the speed limits, up to the servo's sampling.

    Parameters
    ----------
    kp : float or array_like, shape (n_joints,)
        Position gains, N·m/rad, > 0.
    kv : float or array_like, shape (n_joints,)
        Velocity gains, N·m·s/rad, >= 0.
    qd_max : float or array_like, shape (n_joints,), optional
        Speed limits of the reference, rad/s (default the robot's ``limits.qd_max``).
    fraction : float
        Fraction of ``qd_max`` allowed, in (0, 1].

    Examples
    --------
    >>> con = ServoReferenceSpeedLimit(kp=[2000.0] * 6, kv=[400.0] * 6, fraction=0.95)  # doctest: +SKIP
    >>> res = solve(robot, path, constraints=[con])                                    # doctest: +SKIP
    """

    def __init__(self, kp: ArrayLike, kv: ArrayLike, qd_max: ArrayLike | None = None,
                 fraction: float = 1.0) -> None:
        if not (np.isfinite(fraction) and 0 < fraction <= 1):
            raise InputError(f"fraction: expected a fraction in (0, 1] of qd_max, got {fraction!r}")
        self.kp, self.kv, self.qd_max, self.fraction = kp, kv, qd_max, float(fraction)

    def _gains(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        kp = per_joint("kp", self.kp, n, positive=True)
        kv = per_joint("kv", self.kv, n)
        for j in range(n):
            if not (np.isfinite(kp[j]) and np.isfinite(kv[j]) and kv[j] >= 0):
                raise InputError(f"kv of {joint_name(j)} is {kv[j]:g} N·m·s/rad, must be a number >= 0"
                                 if np.isfinite(kp[j]) else
                                 f"kp of {joint_name(j)} is {kp[j]:g} N·m/rad, must be finite")
        return kp, kv

    def limits(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        n = robot.n_joints
        vmax = (np.asarray(robot.limits.qd_max, float) if self.qd_max is None
                else per_joint("qd_max", self.qd_max, n, positive=True))
        hi = self.fraction * vmax
        return -hi, hi

    def rows(self, samples: ThirdOrderSamples, friction: bool) -> RateRows:
        robot = samples.robot
        n = robot.n_joints
        kp, kv = self._gains(n)
        a, b, _ = samples.dynamics()
        da, db, dc = samples.dynamics_rates()
        fv = np.asarray(robot.friction.viscous, float) if friction else np.zeros(n)
        lo, hi = self.limits(robot)
        # dy/dt = q' sd + (dtau/dt + kv (q'' x + q' u)) / kp, dtau/dt as JointTorqueRateLimit's
        return RateRows(A=a / kp, B=(da + 2.0 * b) / kp, C=db / kp, D=dc / kp + samples.dq,
                        E=(fv + kv) * samples.ddq / kp, F=(fv + kv) * samples.dq / kp, lo=lo, hi=hi,
                        names=[f"servo reference speed {joint_name(j)}" for j in range(n)],
                        unit=["rad/s"] * n)
