"""A C2 cubic spline through joint waypoints, for arms without analytic inverse kinematics."""

from __future__ import annotations

import numpy as np
from .._ahead import ahead
from .._jit import njit
from numpy.typing import ArrayLike

from ..exceptions import InputError, PathError
from ..robots.base import Robot
from .base import JointPath
from .curves import ArcLengthTable, as_path_parameters, check_points, interval

class JointSpline(JointPath):
    """C2 cubic spline through joint waypoints, ``s`` ≈ joint-space arc length (rad).

    The spline is the cubic spline of ``scipy.interpolate.CubicSpline`` with natural end
    conditions (:func:`preshape.paths._cubic.natural_cubic`) in the chord-length parameter
    ``u`` of the waypoints (joint-space distance of the control polygon), scaled so that
    ``s`` runs from 0 to the spline's true joint-space arc length: ``s = u · L / U``.
    Derivatives are exact: ``q' = q_u U / L``, ``q'' = q_uu (U / L)²``.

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

    def __init__(self, waypoints: ArrayLike, robot: Robot | None = None) -> None:
        from ._cubic import natural_cubic

        wp = check_points("JointSpline waypoints", waypoints)
        if robot is not None and wp.shape[1] != robot.n_joints:
            raise InputError(f"JointSpline waypoints: {wp.shape[1]} joints, robot "
                             f"{robot.name} has {robot.n_joints}")
        self.robot = robot
        self.waypoints = wp
        self.n_joints = wp.shape[1]
        knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wp, axis=0), axis=1))])
        self._cs = natural_cubic(knots, wp)
        # its cubic pieces for the compiled evaluation
        self._x = np.ascontiguousarray(self._cs.x, dtype=float)
        self._c = np.ascontiguousarray(self._cs.c, dtype=float)
        d1 = self._cs.derivative(1)
        table = ArcLengthTable(lambda u: np.linalg.norm(d1(u), axis=-1), knots, n_sub=4)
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

    @property
    def knots(self) -> np.ndarray:
        """The interior waypoints' path parameters (``waypoint_s[1:-1]``), where
        ``d³q/ds³`` jumps; shape (n_knots,), rad."""
        return self.waypoint_s[1:-1].copy()

    def evaluate(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
        u = as_path_parameters(s, self.length) * self._k
        return _ppoly3_kernel(u, self._x, self._c, self._k)


@ahead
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
