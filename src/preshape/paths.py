"""Paths: workspace curves and their joint-space images, parameterized by s.

A :class:`JointPath` is what the time-optimal solver consumes: ``q(s)``, ``q'(s)`` and
``q''(s)`` for ``s`` in ``[0, length]``, each of shape ``(n_samples, n_joints)``. For a
path built from a workspace curve, ``s`` is the arc length of the tool point (m) and the
derivatives come from the Jacobian (``q' = J^-1 p'``, ``q'' = J^-1 (p'' - J' q')``), not
from finite differences. For a joint-space spline ``s`` is the joint-space arc length
(rad) of the spline's control polygon, scaled to the curve.

Contents
--------
* workspace curves of a planar tool point, parameterized by arc length ``s`` (m), with
  exact derivatives: :class:`Line`, :class:`Arc`, :class:`Polyline` (segments joined by
  tangent circular blends), :class:`Spline` (C2 cubic spline, reparameterized by arc
  length), defined in :mod:`preshape.curves` and re-exported here;
* :class:`CartesianPath`: a workspace curve mapped to joint space by the robot's
  analytic inverse kinematics, one elbow branch kept;
* :class:`JointSpline`: a C2 spline through joint waypoints (arms without analytic IK);
* the paper's paths, :func:`dda_path`, :func:`dda_path_b`, :func:`adept_path`,
  :func:`adept_path_b`, each a :class:`CartesianPath` of the matching preset robot.

Singularity tolerance
---------------------
A :class:`CartesianPath` is checked on a fine sampling (spacing at most
:data:`CHECK_SPACING` m) when it is built: a point out of reach, a point where
``|det J| < singular_tol * l1 * l2`` (default :data:`SINGULAR_TOL`; for a planar arm
``|det J| / (l1 l2) = |sin(elbow angle)|``, so 1e-2 is an elbow within 0.57 degrees of
straight or folded), or a point outside the joint position limits raises
:class:`~preshape.exceptions.PathError` naming the point ``(x, y)`` and its arc length ``s``.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod

import numpy as np
from numba import njit

from .curves import (Arc, Curve, Line, Polyline, Spline, _ArcLengthTable, _as_s, _check_points,
                     interval)
from .exceptions import InputError, PathError
from .robots.planar import PlanarArm

#: Default relative singularity tolerance of :class:`CartesianPath`, ``|det J| / (l1 l2)``.
SINGULAR_TOL = 1e-2
#: Largest spacing (m) of the sampling on which a :class:`CartesianPath` is checked.
CHECK_SPACING = 1e-3


class JointPath(ABC):
    """A joint-space path ``q(s)``, ``s`` in ``[0, length]``.

    Attributes
    ----------
    n_joints : int
    length : float
        Upper end of ``s`` (m for workspace paths).
    robot : Robot or None
        The robot whose joints the path is expressed in (None for a pure joint path).
    """

    n_joints: int
    length: float
    robot = None

    @property
    def breaks(self) -> np.ndarray:
        """Interior path parameters where ``d²q/ds²`` may jump (e.g. the ends of a
        :class:`~preshape.curves.Polyline`'s blends), shape (n_breaks,); the time-optimal
        solver puts a grid point on each side of every one. Default: none."""
        return np.empty(0)

    @abstractmethod
    def evaluate(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at path parameters ``s`` (shape ``(n_samples,)``).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m for workspace paths).

        Returns
        -------
        q, dq, ddq : ndarray, shape (n_samples, n_joints)
            ``q(s)`` (rad), ``dq/ds`` and ``d²q/ds²`` (rad/m, rad/m² for workspace paths).
        """

    def tool_points(self, s) -> np.ndarray:
        """Tool-point positions along the path, shape ``(n_samples, task_dim)``, m.

        Default: forward kinematics of ``q(s)``; requires :attr:`robot`.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m for workspace paths).
        """
        if self.robot is None:
            raise NotImplementedError("this path has no robot to compute tool points")
        return self.robot.forward_kinematics(self.evaluate(np.asarray(s, dtype=float))[0])


# ------------------------------------------------------------------- helpers
def _solve2(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``J^-1 b`` for 2x2 matrices ``J`` (n, 2, 2) and vectors ``b`` (n, 2), by the explicit
    inverse (regular points only: a :class:`CartesianPath` keeps ``|det J|`` away from 0)."""
    j00, j01, j10, j11 = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    det = j00 * j11 - j01 * j10
    return np.stack([(j11 * b[:, 0] - j01 * b[:, 1]) / det,
                     (j00 * b[:, 1] - j10 * b[:, 0]) / det], axis=1)


# ------------------------------------------------------------------ joint paths
class CartesianPath(JointPath):
    """A workspace curve followed by the tool point of a planar arm.

    ``q(s)`` comes from the robot's analytic inverse kinematics, keeping one elbow
    branch and continuous joint angles; ``q' = J^-1 p'`` and
    ``q'' = J^-1 (p'' - J'(q, q') q')`` from ``robot.jacobian`` and
    ``robot.jacobian_dot_qd`` (exact, no finite differences). ``s`` is the tool's arc
    length, m.

    Parameters
    ----------
    robot : Robot
        A two-joint arm with ``task_dim == 2`` and analytic ``inverse_kinematics``.
    curve : Curve
        The workspace curve.
    q_start : array_like, shape (n_joints,), optional
        A configuration near the start: its elbow branch is kept and the joint angles
        are the 2π-representatives closest to it. Overrides ``elbow``.
    elbow : {1, -1}
        Elbow branch (sign of the sine of the elbow angle) when ``q_start`` is not given.
    singular_tol : float
        Relative singularity tolerance on ``|det J| / (l1 l2)`` (module docstring).

    Raises
    ------
    PathError
        A point of the curve is out of reach, singular or outside the joint limits
        (names the point and its arc length).
    """

    def __init__(self, robot, curve: Curve, *, q_start=None, elbow: int = 1,
                 singular_tol: float = SINGULAR_TOL):
        if getattr(robot, "task_dim", None) != 2 or robot.n_joints != 2:
            raise InputError(
                f"robot: CartesianPath needs a planar two-joint arm, got {robot.n_joints} "
                f"joints and task_dim {getattr(robot, 'task_dim', None)} (use JointSpline)")
        if elbow not in (1, -1):
            raise InputError(f"elbow: expected +1 or -1, got {elbow!r}")
        self.robot, self.curve = robot, curve
        self.n_joints = robot.n_joints
        self.length = float(curve.length)
        self.singular_tol = float(singular_tol)
        self._scale = float(robot.l1 * robot.l2) if hasattr(robot, "l1") else None
        self._ik_takes_elbow = "elbow" in inspect.signature(robot.inverse_kinematics).parameters
        if q_start is not None:
            q_start = np.asarray(q_start, dtype=float).reshape(robot.n_joints)
            elbow = self._elbow_of(q_start)
        self.elbow = elbow
        n = max(201, int(np.ceil(self.length / CHECK_SPACING)) + 1)
        s = np.linspace(0.0, self.length, n)
        p = curve.points(s)
        q = self._ik_checked(p, s)
        q = np.unwrap(q, axis=0)
        if q_start is not None:
            q = q + 2 * np.pi * np.round((q_start - q[0]) / (2 * np.pi))
        self._s_ref, self._q_ref = s, np.ascontiguousarray(q)
        # a PlanarArm with its own kinematics: the compiled evaluation (same results)
        self._fast = (isinstance(robot, PlanarArm)
                      and robot._fast_ok("inverse_kinematics", "jacobian", "jacobian_dot_qd"))
        self._check_regular(s, p, q)

    @property
    def breaks(self) -> np.ndarray:
        """The curve's interior joints (``curve.breaks``, e.g. a Polyline's blend ends),
        where the curvature, and so ``d²q/ds²``, may jump; shape (n_breaks,), m."""
        b = getattr(self.curve, "breaks", None)
        return np.empty(0) if b is None else np.asarray(b, dtype=float)[1:-1]

    def _elbow_of(self, q: np.ndarray) -> int:
        rel = q[1] if getattr(self.robot, "coords", "relative") == "relative" else q[1] - q[0]
        return 1 if np.sin(rel) >= 0 else -1

    def _ik(self, p: np.ndarray) -> np.ndarray:
        if self._ik_takes_elbow:
            return self.robot.inverse_kinematics(p, elbow=self.elbow)
        return self.robot.inverse_kinematics(p)

    def _ik_checked(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        if hasattr(self.robot, "l1"):
            l1, l2 = self.robot.l1, self.robot.l2
            r = np.linalg.norm(p, axis=1)
            bad = (r > l1 + l2) | (r < abs(l1 - l2))
            if bad.any():
                i = int(np.argmax(bad))
                raise PathError(
                    f"point ({p[i, 0]:.4g}, {p[i, 1]:.4g}) m at s = {s[i]:.4g} m is out of reach "
                    f"of {self.robot.name}: distance {r[i]:.4g} m from the base, reachable "
                    f"range [{abs(l1 - l2):.4g}, {l1 + l2:.4g}] m")
            return self._ik(p)
        try:
            return self._ik(p)
        except PathError:
            for i in range(p.shape[0]):
                try:
                    self._ik(p[i:i + 1])
                except PathError as err:
                    raise PathError(f"point ({p[i, 0]:.4g}, {p[i, 1]:.4g}) m at s = {s[i]:.4g} m "
                                    f"is out of reach of {self.robot.name} ({err})") from None
            raise

    def _check_regular(self, s, p, q) -> None:
        J = self.robot.jacobian(q)
        det = np.abs(np.linalg.det(J))
        scale = self._scale if self._scale is not None else \
            np.prod(np.linalg.norm(J, axis=1), axis=1)
        rel = det / scale
        if np.any(rel < self.singular_tol):
            i = int(np.argmax(rel < self.singular_tol))
            raise PathError(
                f"point ({p[i, 0]:.4g}, {p[i, 1]:.4g}) m at s = {s[i]:.4g} m is (near) a "
                f"kinematic singularity of {self.robot.name}: |det J|/(l1 l2) = {rel[i]:.3g}, "
                f"below the tolerance {self.singular_tol:g}")
        lim = self.robot.limits
        bad = (q < lim.q_min) | (q > lim.q_max)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise PathError(
                f"point ({p[i, 0]:.4g}, {p[i, 1]:.4g}) m at s = {s[i]:.4g} m needs joint {j + 1} "
                f"at {q[i, j]:.4g} rad, outside its limits "
                f"[{lim.q_min[j]:.4g}, {lim.q_max[j]:.4g}] rad")

    def evaluate(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at arc lengths ``s`` (shape ``(n_samples,)``, m).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m, arc length of the tool point).

        Returns
        -------
        q : ndarray, shape (n_samples, 2)
            Joint positions, rad.
        dq : ndarray, shape (n_samples, 2)
            ``dq/ds``, rad/m.
        ddq : ndarray, shape (n_samples, 2)
            ``d²q/ds²``, rad/m².
        """
        s = _as_s(s, self.length)
        p, dp, ddp = self.curve._derivatives(s)
        if getattr(self, "_fast", False):
            q, dq, ddq, ok = self.robot._path_kinematics(p, dp, ddp, s, self._s_ref, self._q_ref,
                                                         self.elbow)
            if ok:
                return q, dq, ddq
        q = self._ik(p)
        ref = np.stack([np.interp(s, self._s_ref, self._q_ref[:, j]) for j in range(2)], axis=1)
        q = q + 2 * np.pi * np.round((ref - q) / (2 * np.pi))
        J = self.robot.jacobian(q)
        dq = _solve2(J, dp)
        rhs = ddp - self.robot.jacobian_dot_qd(q, dq)
        ddq = _solve2(J, rhs)
        return q, dq, ddq

    def tool_points(self, s) -> np.ndarray:
        """Tool points ``p(s)`` of the curve, shape ``(n_samples, 2)``, m.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m, arc length of the tool point).
        """
        return self.curve.points(s)


class JointSpline(JointPath):
    """C2 cubic spline through joint waypoints, ``s`` ≈ joint-space arc length (rad).

    The spline is a :class:`scipy.interpolate.CubicSpline` (natural end conditions) in
    the chord-length parameter ``u`` of the waypoints (joint-space distance of the control
    polygon), scaled so that ``s`` runs from 0 to the spline's true joint-space arc
    length: ``s = u · L / U``. Derivatives are exact: ``q' = q_u U / L``,
    ``q'' = q_uu (U / L)²``.

    Parameters
    ----------
    waypoints : array_like, shape (n_waypoints, n_joints)
        Joint positions to pass through, rad (n_waypoints >= 2).
    robot : Robot, optional
        The robot (checked for joint count and position limits; gives tool points).

    Raises
    ------
    PathError
        The spline leaves a joint position limit of ``robot`` (names the joint and ``s``).
    """

    def __init__(self, waypoints, robot=None):
        from scipy.interpolate import CubicSpline

        wp = _check_points("JointSpline waypoints", waypoints)
        if robot is not None and wp.shape[1] != robot.n_joints:
            raise InputError(f"JointSpline waypoints: {wp.shape[1]} joints, robot "
                             f"{robot.name} has {robot.n_joints}")
        self.robot = robot
        self.waypoints = wp
        self.n_joints = wp.shape[1]
        knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
        self._cs = CubicSpline(knots, wp, bc_type="natural")
        # its cubic pieces for the compiled evaluation (the same polynomials as scipy's)
        self._x = np.ascontiguousarray(self._cs.x, dtype=float)
        self._c = np.ascontiguousarray(self._cs.c, dtype=float)
        d1 = self._cs.derivative(1)
        table = _ArcLengthTable(lambda u: np.linalg.norm(d1(u), axis=-1), knots, n_sub=4)
        self.length = table.length
        self._k = knots[-1] / self.length        # du/ds
        #: path parameter of each waypoint, shape (n_waypoints,)
        self.waypoint_s = knots / self._k
        if robot is not None:
            s = np.linspace(0.0, self.length, 2001)
            q = self.evaluate(s)[0]
            lim = robot.limits
            bad = (q < lim.q_min) | (q > lim.q_max)
            if bad.any():
                i, j = np.argwhere(bad)[0]
                raise PathError(
                    f"joint spline at s = {s[i]:.4g} rad puts joint {j + 1} at {q[i, j]:.4g} rad, "
                    f"outside its limits [{lim.q_min[j]:.4g}, {lim.q_max[j]:.4g}] rad")

    def evaluate(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at ``s`` (shape ``(n_samples,)``, rad of joint-space arc length).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (rad of joint-space arc length).

        Returns
        -------
        q, dq, ddq : ndarray, shape (n_samples, n_joints)
            ``q`` (rad), ``dq/ds`` (dimensionless), ``d²q/ds²`` (1/rad).
        """
        u = _as_s(s, self.length) * self._k
        return _ppoly3_kernel(u, self._x, self._c, self._k)


@njit(cache=True)
def _ppoly3_kernel(u, x, c, k):
    """``(q, q' k, q'' k²)`` of the cubic pieces ``c`` (4, n_intervals, n_joints) on the
    breakpoints ``x`` at ``u`` (n_samples,) (right-continuous intervals, the end ones
    extended, as :class:`scipy.interpolate.PPoly`), by Horner."""
    n = u.size
    nj = c.shape[2]
    q = np.empty((n, nj))
    dq = np.empty((n, nj))
    ddq = np.empty((n, nj))
    k2 = k * k
    for m in range(n):
        v = u[m]
        i = interval(x, v)
        w = v - x[i]
        for j in range(nj):
            c0 = c[0, i, j]
            c1 = c[1, i, j]
            c2 = c[2, i, j]
            c3 = c[3, i, j]
            q[m, j] = ((c0 * w + c1) * w + c2) * w + c3
            dq[m, j] = ((3.0 * c0 * w + 2.0 * c1) * w + c2) * k
            ddq[m, j] = (6.0 * c0 * w + 2.0 * c1) * k2
    return q, dq, ddq


# ------------------------------------------------------------------ paper paths
#: Points of :func:`dda_path` (m): an S across the DDA's workspace, 1.100 m long.
DDA_PATH_POINTS = ((0.214, -0.385), (0.548, -0.289), (0.500, 0.093), (0.739, 0.331))
#: Points of :func:`dda_path_b` (m): a second, mirrored S of the DDA for transfer tests.
DDA_PATH_B_POINTS = ((0.700, -0.350), (0.420, -0.150), (0.560, 0.200), (0.300, 0.450))
#: End points of :func:`adept_path` (m), from the paper (§5.6).
ADEPT_PATH_ENDS = ((0.25, -0.5), (0.5, 0.5))


def dda_path(robot=None) -> CartesianPath:
    """The DDA's nominal path, like the paper's Fig. 4 (1.1 m).

    A :class:`Spline` through :data:`DDA_PATH_POINTS` (horizontal plane, base at the
    origin), elbow branch ``+1``. Its time-optimal motion at ±10 N·m takes about 1.17 s
    with a peak tip speed of about 1.8 m/s (docs/robots.md).

    Parameters
    ----------
    robot : Robot, optional
        Default :func:`preshape.robots.presets.dda` (frictionless).
    """
    from .robots.presets import dda

    return CartesianPath(robot or dda(), Spline(DDA_PATH_POINTS), elbow=1)


def dda_path_b(robot=None) -> CartesianPath:
    """A second DDA path (an S through :data:`DDA_PATH_B_POINTS`), for transfer of gains.

    Parameters
    ----------
    robot : Robot, optional
        Default :func:`preshape.robots.presets.dda` (frictionless).
    """
    from .robots.presets import dda

    return CartesianPath(robot or dda(), Spline(DDA_PATH_B_POINTS), elbow=1)


def adept_path(robot=None) -> CartesianPath:
    """The AdeptOne path of the paper: a straight line from (0.25, -0.5) to (0.5, 0.5) m.

    Elbow branch ``+1``; 1.031 m long.

    Parameters
    ----------
    robot : Robot, optional
        Default :func:`preshape.robots.presets.adept_one` (frictionless).
    """
    from .robots.presets import adept_one

    return CartesianPath(robot or adept_one(), Line(*ADEPT_PATH_ENDS), elbow=1)


def adept_path_b(robot=None) -> CartesianPath:
    """A second AdeptOne path: the arc of radius 0.6 m about the base from -50° to +50°.

    Parameters
    ----------
    robot : Robot, optional
        Default :func:`preshape.robots.presets.adept_one` (frictionless).
    """
    from .robots.presets import adept_one

    return CartesianPath(robot or adept_one(), Arc((0.0, 0.0), 0.6, np.radians(-50.0),
                                                   np.radians(50.0)), elbow=1)


__all__ = ["ADEPT_PATH_ENDS", "Arc", "CHECK_SPACING", "CartesianPath", "Curve",
           "DDA_PATH_B_POINTS", "DDA_PATH_POINTS", "JointPath", "JointSpline", "Line",
           "Polyline", "SINGULAR_TOL", "Spline", "adept_path", "adept_path_b", "dda_path",
           "dda_path_b"]
