"""Cartesian tool paths in 3-D with orientation, for six- and seven-joint arms.

A :class:`ToolPath` is a :class:`~preshape.paths.JointPath` built from a 3-D tool-point
curve ``p(s)`` (:mod:`preshape.paths.curves`: ``Line``, ``ThreePointArc``, ``Polyline``,
``Spline``; ``s`` its arc length, m) and a tool orientation ``R(s)``
(:mod:`preshape.paths.orientation`: fixed, or slerped between key orientations). The robot must
give the tool frame's pose kinematics (:meth:`~preshape.robots.base.Robot.tool_pose`,
``tool_jacobian``, ``tool_jacobian_dot_qd``, ``tool_jacobian_dot``; e.g.
:class:`~preshape.robots.pinocchio_robot.PinocchioRobot` from URDF or MJCF).

Twists are ``v = [p'; omega]`` (tool-point velocity per unit path length and the
world-frame angular velocity, ``dR/ds = [omega]x R``), ``v' = [p''; alpha]``, and ``J``
is the 6 x n tool Jacobian with the same row order (world axes).

Six joints
----------
``q(s)`` solves the pose equations ``pose(q) = (p(s), R(s))``, on the branch reached by
continuation from ``q_start``: Newton from ``q_start`` at ``s = 0`` (``q_start`` fixes
the branch: elbow, shoulder, wrist), then from point to point along a reference table
(spacing at most :data:`REF_SPACING`, every break of the curve a node), each Newton
started from the Taylor prediction ``q + h q' + h²/2 q''`` and iterated to a pose error
(max-norm, m and rad) of at most :data:`IK_TOL`. (The table is solved in blocks of up to
16 nodes at once, each from the Taylor predictions of the last solved node, vectorized;
a block is accepted when the checks below pass for it as they would node by node, else
it is redone node by node.) Derivatives, exact (no finite differences)::

    q'  = J^-1 v,        q'' = J^-1 (v' - J'(q, q') q')

with ``J' q'`` the tool's classical acceleration at ``qdd = 0`` (``tool_jacobian_dot_qd``).

Seven (or more) joints: redundancy resolution
---------------------------------------------
``q(s)`` is *defined* as the solution of the ODE (minimum-norm joint speed plus a
null-space posture term, Liegeois 1977)::

    q' = f(q, s) = J^+ v + (I - J^+ J) w,    w = k (q_posture - q),    q(0) = q0

with ``J^+ = J^T (J J^T)^-1``, gain ``k = posture_gain`` (1/m, default
:data:`POSTURE_GAIN`: the null-space posture error decays by ``e`` over ``1/k`` metres of
path) and posture ``q_posture`` (default ``q0``, so the self-motion does not drift), and
``q0`` the minimum-norm Newton projection of ``q_start`` onto the start pose. Written as
``q' = w + J^T y``, ``(J J^T) y = v - J w``; its exact derivative is::

    q'' = w' + J'^T y + J^T y',    w' = -k q',
    (J J^T) y' = v' - J' w - J w' - (J' J^T + J J'^T) y

with ``J' = dJ/ds`` along ``q'`` (``tool_jacobian_dot``); it satisfies
``J q'' + J' q' = v'``. The reference table integrates the ODE by classical Runge-Kutta
(order 4) on the table's nodes, each node projected back onto its pose by minimum-norm
Newton (which changes ``q`` only across the self-motion, by about the integration error).

Evaluation at any ``s``
-----------------------
The reference table holds ``q``, ``q'`` and ``q''`` (both one-sided values at breaks) at
its nodes; the quintic Hermite interpolant between them (C2, error ``~ h^6 q^(6)``) is the
Newton start. At least one Newton step follows (minimum-norm for redundant arms), which
leaves every sample at rounding level by the same route (accepting a start whose error
is below :data:`IK_TOL` would leave that error as sample-to-sample noise in ``q(s)``),
more if needed to reach :data:`IK_TOL`; then the exact derivatives above. So ``q(s)`` is
continuous on the reference branch, and for redundant arms its self-motion is that of
the (interpolated) ODE solution. All of it is vectorized over the samples except the
robot's per-sample kinematics calls (three per sample for six joints: pose and Jacobian
twice, ``J' q'`` once). For a six-joint
:class:`~preshape.robots.pinocchio_robot.PinocchioRobot` (tool kinematics not overridden)
Newton and the rates instead run in one compiled pass per sample
(:meth:`~preshape.robots.rigid_body.RigidBodyDynamics.frame_inverse_kinematics`: the
same steps, equal to rounding; ``J' q'`` from the world joint axes of the last pass).

Cost (``benchmarks/bench_tool_path.py``, UR5e-like and Franka-like arms through
Pinocchio): a six-joint table takes about 0.05 ms per node (0.03 s for a 0.8 m path),
a seven-joint one about 0.4 ms per node (Runge-Kutta is node by node); ``evaluate`` on
10,000 points takes about 0.04 s on the six-joint arm (compiled route) and 0.12 s on the
seven-joint one, most of it in the per-sample Pinocchio calls.

Checks (when the path is built)
-------------------------------
At every node of the reference table (and every sub-step, below) a
:class:`~preshape.exceptions.PathError` names ``s``, the tool pose and the joint for:

* an unreachable pose: Newton does not reach :data:`IK_TOL` in :data:`MAX_NEWTON` steps;
* a singularity: the manipulability ``w = sqrt(det(Js Js^T))`` of the Jacobian with its
  linear rows divided by a length ``L`` (so ``w`` is dimensionless and does not change
  when the arm is scaled) is below ``singular_tol`` (default :data:`SINGULAR_TOL`). ``L``
  is ``length_scale``, default the root-mean-square lever arm of the joints at ``q0``,
  ``sqrt(sum_j |Jv_j|² / sum_j |Jw_j|²)`` (for revolute joints: the RMS distance of the
  tool point from the joint axes; it depends on ``q0``: pass ``length_scale`` for the
  same threshold on every path). On the UR5e-like arm of the tests ``L`` is 0.2-0.5 m
  (10th-90th percentile over random configurations) and, at ``L = 0.5`` m, ``w`` has a
  median of 0.11 over random configurations; in a well-conditioned pose
  ``w ≈ 0.83 |sin q5|`` near the wrist singularity and ``0.83 |sin q3|`` near the
  elbow's, so the default 1e-3 is within about 0.07 degree of them (the joint speeds
  ``q'`` grow like ``1/w``). The joint named is the largest component of the
  least-resolvable joint motion (the last right singular vector of ``Js``);
* a joint position limit (``robot.limits``);
* a branch flip: the solution at a node is farther than :data:`BRANCH_TOL` from its
  Taylor prediction, or (six joints) ``det J`` changes sign between neighbouring nodes
  (a singularity crossed between them). Before any error is raised the step is halved,
  up to :data:`MAX_SPLIT` times, so only a genuine jump is reported.
"""

from __future__ import annotations

import numpy as np
from .._ahead import ahead
from .._jit import njit
from numpy.typing import ArrayLike

from ..exceptions import InputError, PathError
from ..robots.base import Robot, as_samples
from ..rotations import quaternion_from_matrix, rotvec_from_matrix
from ._linalg import solve as batched_solve
from .base import JointPath
from .curves import Curve, as_path_parameters
from .orientation import FixedOrientation, Orientation, SlerpOrientation

__all__ = ["BRANCH_TOL", "IK_TOL", "MAX_NEWTON", "MAX_SPLIT", "POSTURE_GAIN", "REF_SPACING",
           "SINGULAR_TOL", "ToolPath"]

#: Newton tolerance on the pose error (max-norm of position error, m, and rotation
#: vector error, rad).
IK_TOL = 1e-12
#: Default threshold of the length-scaled manipulability ``sqrt(det(Js Js^T))``.
SINGULAR_TOL = 1e-3
#: Largest spacing of the reference table, m (also at most 1/200 of the path).
REF_SPACING = 1e-3
#: A solution farther than this (rad, max over joints) from its prediction is a jump.
BRANCH_TOL = 1e-2
#: Default null-space posture gain of redundant arms, 1/m.
POSTURE_GAIN = 1.0
#: Newton iterations before a pose counts as unreachable.
MAX_NEWTON = 25
#: Times a failing continuation step is halved before an error is raised.
MAX_SPLIT = 6
#: Largest Newton step, rad (max over joints): a trust region against wild jumps.
_MAX_STEP = 0.3
#: Nodes of the reference table solved at once (six joints).
_BLOCK = 16
#: Largest table spacing of a redundant arm's integration, relative to ``1 / posture_gain``.
_GAIN_SPACING = 0.05


def _pose_text(s: float, p: np.ndarray, R: np.ndarray) -> str:
    qw = quaternion_from_matrix(R)
    return (f"s = {s:.6g} m (tool at ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) m, orientation "
            f"quaternion (w, x, y, z) = ({qw[0]:.4g}, {qw[1]:.4g}, {qw[2]:.4g}, {qw[3]:.4g}))")


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` for batches ``A`` (n, k, k), ``b`` (n, k) (compiled: :mod:`._linalg`)."""
    return batched_solve(A, b)


@ahead
@njit(cache=True)
def _hermite_kernel(sr, Q, dQ, ddQr, ddQl, s):  # pragma: no cover - compiled
    """Quintic Hermite interpolant at ``s`` of the table ``sr`` (nodes), ``Q``, ``dQ``
    (values, slopes), ``ddQr``, ``ddQl`` (right and left curvatures), shape (n, n_joints)."""
    n = s.size
    nj = Q.shape[1]
    out = np.empty((n, nj))
    last = sr.size - 2
    for i in range(n):
        k = min(max(np.searchsorted(sr, s[i], side="right") - 1, 0), last)
        h = sr[k + 1] - sr[k]
        t = (s[i] - sr[k]) / h
        t2 = t * t
        t3 = t2 * t
        h5 = t3 * (10.0 + t * (-15.0 + 6.0 * t))             # value at 1
        h1 = t + t3 * (-6.0 + t * (8.0 - 3.0 * t))            # slope at 0
        h2 = 0.5 * t2 + t3 * (-1.5 + t * (1.5 - 0.5 * t))     # curvature at 0
        h3 = t3 * (0.5 + t * (-1.0 + 0.5 * t))                # curvature at 1
        h4 = t3 * (-4.0 + t * (7.0 - 3.0 * t))                # slope at 1
        hh = h * h
        for j in range(nj):
            q0 = Q[k, j]
            out[i, j] = (q0 + h5 * (Q[k + 1, j] - q0) + h * (h1 * dQ[k, j] + h4 * dQ[k + 1, j])
                         + hh * (h2 * ddQr[k, j] + h3 * ddQl[k + 1, j]))
    return out


def _tree_kinematics(robot: Robot):
    """``(dynamics, frame)``: the compiled rigid-body dynamics and the frame whose
    kinematics are ``robot``'s tool pose kinematics, or None. For a
    :class:`~preshape.robots.pinocchio_robot.PinocchioRobot` that does not override them."""
    from ..robots.pinocchio_robot import PinocchioRobot
    from ..robots.rigid_body import RigidBodyDynamics

    if not isinstance(robot, PinocchioRobot):
        return None
    cls = type(robot)
    for name in ("tool_pose_jacobian", "tool_jacobian_dot_qd"):
        if getattr(cls, name) is not getattr(PinocchioRobot, name):
            return None
    dyn = getattr(robot, "dynamics", None)
    if not (isinstance(dyn, RigidBodyDynamics) and dyn.n_joints == 6):
        return None
    return dyn, int(robot.tool_frame_id)


class _Targets:
    """Tool pose and twists at path parameters (curve and orientation evaluated once)."""

    def __init__(self, path: ToolPath, s: np.ndarray):
        self.s = s
        self.p, dp, ddp = path.curve._derivatives(s)
        self.R, om, al = path.orientation._derivatives(s)
        self.v = np.concatenate([dp, om], axis=1)
        self.dv = np.concatenate([ddp, al], axis=1)

    def take(self, idx) -> _Targets:
        out = object.__new__(_Targets)
        out.s, out.p, out.R, out.v, out.dv = (self.s[idx], self.p[idx], self.R[idx], self.v[idx],
                                              self.dv[idx])
        return out


class ToolPath(JointPath):
    """A 3-D tool curve and orientation followed by a six- or seven-joint arm.

    ``s`` is the tool point's arc length, m. See the module docstring for how ``q(s)``,
    ``q'(s)`` and ``q''(s)`` are defined and computed, and for the checks.

    Parameters
    ----------
    robot : Robot
        An arm with at least six joints and tool-frame pose kinematics
        (``tool_pose``, ``tool_jacobian``, ``tool_jacobian_dot_qd``, ``tool_jacobian_dot``).
    curve : Curve
        The tool point's curve, 3-D (``curve.dim == 3``).
    orientation : Orientation or array_like, shape (3, 3) or (4,), optional
        The tool orientation along the path: an :class:`~preshape.paths.orientation.Orientation`
        (its ``s`` is the curve's arc length), or one rotation matrix / quaternion
        ``(w, x, y, z)`` held fixed. Default: the tool's orientation at ``q_start``, fixed.
    q_start : array_like, shape (n_joints,)
        A configuration at (or near) the start pose, rad: it fixes the IK branch (six
        joints) or, projected onto the start pose, the start of the redundancy
        resolution's ODE.
    singular_tol : float, optional
        Threshold of the length-scaled manipulability (module docstring), >= 0 (0: no
        singularity check). Default :data:`SINGULAR_TOL`.
    length_scale : float, optional
        Length ``L`` dividing the linear rows of ``J`` in the manipulability, m, > 0.
        Default: the RMS lever arm of the joints at the start (module docstring).
    posture : array_like, shape (n_joints,), optional
        Redundant arms: the null-space posture ``q_posture``, rad (default ``q0``, the
        start configuration).
    posture_gain : float, optional
        Redundant arms: the null-space gain ``k``, 1/m, >= 0 (default :data:`POSTURE_GAIN`).

    Attributes
    ----------
    q0 : ndarray, shape (n_joints,)
        ``q(0)``, rad.
    length_scale : float
        ``L``, m.
    manipulability : ndarray, shape (n_ref,)
        ``w`` at the reference nodes :attr:`s_ref`.

    Raises
    ------
    InputError
        Bad arguments (a planar curve, fewer than six joints, a robot without tool-frame
        pose kinematics, orientation keys outside the path).
    PathError
        An unreachable pose, a singularity, a joint position limit or a branch flip on the
        way (names ``s``, the tool pose and the joint).

    Examples
    --------
    >>> from preshape.paths.curves import Line                                    # doctest: +SKIP
    >>> path = ToolPath(robot, Line(p0, p1), q_start=q_home)                # doctest: +SKIP
    >>> q, dq, ddq = path.evaluate(np.linspace(0, path.length, 1000))      # doctest: +SKIP
    """

    robot: Robot

    def __init__(self, robot: Robot, curve: Curve, orientation: Orientation | None = None, *,
                 q_start: ArrayLike, singular_tol: float = SINGULAR_TOL,
                 length_scale: float | None = None, posture: ArrayLike | None = None,
                 posture_gain: float = POSTURE_GAIN) -> None:
        if not isinstance(curve, Curve):
            raise InputError(f"curve: expected a preshape.paths.curves.Curve, got {type(curve).__name__}")
        if curve.dim != 3:
            raise InputError(f"curve: ToolPath needs a 3-D curve, got a {curve.dim}-D one "
                             "(planar arms: use CartesianPath)")
        n = int(robot.n_joints)
        if n < 6:
            raise InputError(f"robot: ToolPath needs at least six joints for a tool pose, "
                             f"{robot.name} has {n} (use CartesianPath or JointSpline)")
        self.robot, self.curve = robot, curve
        self.n_joints = n
        self.length = float(curve.length)
        self.redundant = n > 6
        q_start = as_samples("q_start", q_start, n)
        if q_start.shape[0] != 1:
            raise InputError(f"q_start: expected shape ({n},), got {q_start.shape}")
        self.q_start = q_start[0].copy()
        try:
            T_start = robot.tool_pose(q_start)[0]
        except NotImplementedError as err:
            raise InputError(f"robot: ToolPath needs tool-frame pose kinematics ({err})") from None
        if orientation is None:
            orientation = FixedOrientation(T_start[:3, :3])
        elif not isinstance(orientation, Orientation):
            orientation = FixedOrientation(orientation)
        tol = 1e-9 * max(self.length, 1.0)
        if isinstance(orientation, SlerpOrientation):
            sk = orientation.s_keys
            if sk[0] < -tol or sk[-1] > self.length + tol:
                raise InputError(f"orientation: key path parameters {sk.tolist()} m leave the "
                                 f"path [0, {self.length:.9g}] m")
        kinks = np.asarray(orientation.kinks, dtype=float)
        inner = kinks[(kinks > tol) & (kinks < self.length - tol)]
        if inner.size:
            raise InputError(f"orientation: the tool's angular velocity jumps at s = {inner[0]:.6g} m "
                             "inside the path, and so would the joint speeds (put linear-timing keys "
                             "at the path's ends, or use timing='quintic')")
        self.orientation = orientation
        if not (np.isfinite(singular_tol) and singular_tol >= 0):
            raise InputError(f"singular_tol: must be a number >= 0, got {singular_tol}")
        self.singular_tol = float(singular_tol)
        if not (np.isfinite(posture_gain) and posture_gain >= 0):
            raise InputError(f"posture_gain: must be a number >= 0 (1/m), got {posture_gain}")
        self.posture_gain = float(posture_gain)
        if length_scale is not None and not (np.isfinite(length_scale) and length_scale > 0):
            raise InputError(f"length_scale: must be a positive length in m, got {length_scale}")
        self._posture_arg = None if posture is None else as_samples("posture", posture, n)[0]
        self._tree_kinematics = None if self.redundant else _tree_kinematics(robot)
        # the frame's kernel arguments (RigidBodyDynamics.frame_ik_args), on first use
        self._ik_args: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int,
                             np.ndarray, np.ndarray] | None = None
        self._build(length_scale)

    # ----------------------------------------------------------------- public
    @property
    def breaks(self) -> np.ndarray:
        """Interior path parameters where ``q''`` may jump (the curve's breaks, e.g. a
        Polyline's blend ends, and the orientation's), shape (n_breaks,), m."""
        return self._breaks.copy()

    @property
    def knots(self) -> np.ndarray:
        """The curve's interior knots (``curve.knots``), where ``d³q/ds³`` may jump;
        shape (n_knots,), m."""
        return np.asarray(self.curve.knots, dtype=float)

    def evaluate(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, dq, ddq)`` at arc lengths ``s`` (shape ``(n_samples,)``, m).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m, arc length of the tool point).

        Returns
        -------
        q : ndarray, shape (n_samples, n_joints)
            Joint positions, rad (pose error at most :data:`IK_TOL`).
        dq : ndarray, shape (n_samples, n_joints)
            ``dq/ds``, rad/m.
        ddq : ndarray, shape (n_samples, n_joints)
            ``d²q/ds²``, rad/m².

        Raises
        ------
        PathError
            Newton does not converge from the interpolated reference (not expected on a
            path that was built).
        """
        s = as_path_parameters(s, self.length)
        tg = _Targets(self, s)
        q0 = self._hermite(s)
        fast = self._compiled_evaluate(q0, tg)
        if fast is not None:
            q, dq, ddq, res = fast
            ok = res <= IK_TOL
        else:
            q, _, J, res, ok = self._newton(q0, tg, min_steps=1)
        jump = np.abs(q - q0).max(axis=1) > BRANCH_TOL if s.size else np.zeros(0, bool)
        if not ok.all() or jump.any():
            i = int(np.argmax(~ok | jump))
            raise PathError(f"the inverse kinematics of {self.robot.name} failed at "
                            f"{_pose_text(s[i], tg.p[i], tg.R[i])}: pose error {res[i]:.3g} "
                            f"after Newton from the reference table, change "
                            f"{np.abs(q[i] - q0[i]).max():.3g} rad")
        if fast is None:
            dq, ddq = self._rates(q, J, tg.v, tg.dv)
        return q, dq, ddq

    def _compiled_evaluate(self, q0: np.ndarray, tg: _Targets):
        """Newton from ``q0`` and the exact rates in one compiled pass per sample (six-joint
        arms whose tool kinematics are those of their compiled rigid-body tree, e.g.
        :class:`~preshape.robots.pinocchio_robot.PinocchioRobot`): ``(q, dq, ddq, res)``
        as :meth:`_newton` and :meth:`_rates` give them (to rounding), or None (then the
        vectorized route: other robots, or an exactly singular Jacobian)."""
        if self._tree_kinematics is None or q0.shape[0] == 0:
            return None
        args = self._ik_args
        if args is None:
            dyn, frame = self._tree_kinematics
            args = self._ik_args = dyn.frame_ik_args(frame)
        # without the checks (the arrays are this path's own, of the right shapes): on a
        # few samples they cost more than the kernel
        q, dq, ddq, res, singular = self._tree_kinematics[0].frame_ik_unchecked(
            args, q0, tg.p, tg.R, tg.v, tg.dv, 1, MAX_NEWTON, IK_TOL, _MAX_STEP)
        return None if singular >= 0 else (q, dq, ddq, res)

    def tool_points(self, s: ArrayLike) -> np.ndarray:
        """Tool points ``p(s)`` of the curve, shape ``(n_samples, 3)``, m.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m, arc length of the tool point).
        """
        return self.curve.points(s)

    def tool_poses(self, s: ArrayLike) -> np.ndarray:
        """Tool poses (tool to world) along the path, shape ``(n_samples, 4, 4)`` (m).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters in ``[0, length]`` (m, arc length of the tool point).
        """
        s = as_path_parameters(s, self.length)
        T = np.zeros((s.size, 4, 4))
        T[:, :3, :3] = self.orientation.rotations(s)
        T[:, :3, 3] = self.curve._derivatives(s)[0]
        T[:, 3, 3] = 1.0
        return T

    @property
    def s_ref(self) -> np.ndarray:
        """Path parameters of the reference table's nodes, shape (n_ref,), m."""
        return self._s_ref.copy()

    # ------------------------------------------------------------- kinematics
    @staticmethod
    def _pose_error(T: np.ndarray, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        """``[p - p(q); log(R R(q)^T)]``, shape (n, 6) (m, rad; world axes)."""
        ep = p - T[:, :3, 3]
        er = rotvec_from_matrix(R @ np.swapaxes(T[:, :3, :3], 1, 2))
        return np.concatenate([ep, er], axis=1)

    def _step_of(self, J: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Newton step ``J^-1 e`` (six joints) or ``J^+ e`` (minimum norm)."""
        if self.redundant:
            return np.einsum("nji,nj->ni", J, _solve(J @ np.swapaxes(J, 1, 2), e))
        return _solve(J, e)

    def _newton(self, q: np.ndarray, tg: _Targets, min_steps: int = 0,
                max_iter: int = MAX_NEWTON):
        """Newton on the pose error from ``q`` (n, n_joints), vectorized over samples.

        At least ``min_steps`` steps, then steps until the pose error is at most
        :data:`IK_TOL`. :meth:`evaluate` takes one step at least: from a start within
        ``e`` of the solution it leaves ``~ e²``, so every sample of the smooth Hermite
        start ends at rounding level by the same route (a start accepted as it is would
        leave its error, up to IK_TOL, as noise in ``q(s)`` from sample to sample).
        Returns ``q``, the tool poses, the Jacobians at ``q``, the pose error (max-norm)
        and whether it is at most :data:`IK_TOL`.
        """
        robot = self.robot
        q = np.array(q, dtype=float)
        n = q.shape[0]
        T = np.empty((n, 4, 4))
        J = np.empty((n, 6, self.n_joints))
        res = np.full(n, np.inf)
        todo = np.arange(n)
        for it in range(max_iter + 1):
            if todo.size == 0:
                break
            full = todo.size == n
            Tt, Jt = robot.tool_pose_jacobian(q if full else q[todo])
            e = self._pose_error(Tt, tg.p if full else tg.p[todo], tg.R if full else tg.R[todo])
            r = np.abs(e).max(axis=1)
            T[todo], J[todo], res[todo] = Tt, Jt, r
            more = (r > IK_TOL) | (it < min_steps)
            if not more.any() or it == max_iter:
                break
            Jm, em = Jt[more], e[more]
            try:
                dq = self._step_of(Jm, em)
            except np.linalg.LinAlgError:      # an exactly singular Jacobian
                dq = np.einsum("nij,nj->ni", np.linalg.pinv(Jm), em)
            big = np.abs(dq).max(axis=1)
            dq *= np.minimum(1.0, _MAX_STEP / np.maximum(big, 1e-300))[:, None]
            todo = todo[more]
            q[todo] += dq
        return q, T, J, res, res <= IK_TOL

    def _rates(self, q: np.ndarray, J: np.ndarray, v: np.ndarray, dv: np.ndarray):
        """Exact ``q'`` and ``q''`` at ``q`` with Jacobians ``J`` (module docstring)."""
        if not self.redundant:
            dq = _solve(J, v)
            ddq = _solve(J, dv - self.robot.tool_jacobian_dot_qd(q, dq))
            return dq, ddq
        w = self.posture_gain * (self.posture - q)
        Jt = np.swapaxes(J, 1, 2)
        A = J @ Jt
        y = _solve(A, v - np.einsum("nij,nj->ni", J, w))
        dq = w + np.einsum("nij,nj->ni", Jt, y)
        Jd = self.robot.tool_jacobian_dot(q, dq)
        dw = -self.posture_gain * dq
        Ad = Jd @ Jt
        Ad = Ad + np.swapaxes(Ad, 1, 2)
        rhs = (dv - np.einsum("nij,nj->ni", Jd, w) - np.einsum("nij,nj->ni", J, dw)
               - np.einsum("nij,nj->ni", Ad, y))
        dy = _solve(A, rhs)
        ddq = dw + np.einsum("nji,nj->ni", Jd, y) + np.einsum("nij,nj->ni", Jt, dy)
        return dq, ddq

    def _ode(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``f(q, s) = w + J^T y`` of the redundancy resolution (module docstring)."""
        J = self.robot.tool_jacobian(q)
        w = self.posture_gain * (self.posture - q)
        y = _solve(J @ np.swapaxes(J, 1, 2), v - np.einsum("nij,nj->ni", J, w))
        return w + np.einsum("nji,nj->ni", J, y)

    def _manipulability(self, J: np.ndarray) -> np.ndarray:
        Js = J.copy()
        Js[:, :3] /= self.length_scale
        return np.sqrt(np.maximum(np.linalg.det(Js @ np.swapaxes(Js, 1, 2)), 0.0))

    # ------------------------------------------------------------ evaluation
    def _hermite(self, s: np.ndarray) -> np.ndarray:
        """Quintic Hermite interpolant of the reference table (q, q', one-sided q'')."""
        return _hermite_kernel(self._s_ref, self._q_ref, self._dq_ref, self._ddq_right,
                               self._ddq_left, np.ascontiguousarray(s, dtype=float))

    # -------------------------------------------------------- reference table
    def _grid(self) -> np.ndarray:
        L = self.length
        brk = np.concatenate([np.asarray(getattr(self.curve, "breaks", ()), float),
                              np.asarray(self.orientation.breaks, float)])
        brk = np.unique(brk[(brk > 1e-9 * L) & (brk < L * (1 - 1e-9))])
        if brk.size:
            brk = brk[np.concatenate([[True], np.diff(brk) > 1e-9 * L])]
        self._breaks = brk
        h = min(REF_SPACING, L / 200)
        if self.redundant and self.posture_gain > 0:
            h = min(h, _GAIN_SPACING / self.posture_gain)
        edges = np.concatenate([[0.0], brk, [L]])
        nodes = [np.linspace(a, b, max(2, int(np.ceil((b - a) / h))) + 1)[:-1]
                 for a, b in zip(edges[:-1], edges[1:], strict=True)]
        return np.concatenate(nodes + [[L]])

    def _build(self, length_scale: float | None) -> None:
        s = self._grid()
        N = s.size
        tg = _Targets(self, s)
        # one-sided (left) twists' derivatives at the breaks and at the end
        at_break = np.isin(s, self._breaks)
        at_break[-1] = True
        left = np.nonzero(at_break)[0]
        dv_left = tg.dv.copy()
        if left.size:
            dv_left[left] = _Targets(self, np.nextafter(s[left], -np.inf)).dv
        # start: Newton from q_start (minimum-norm for redundant arms)
        q, T, J, res, ok = self._newton(self.q_start[None], tg.take([0]))
        if not ok[0]:
            self._raise_unreachable(tg.take([0]), res[0], q[0], "from q_start")
        self.q0 = q[0].copy()
        self.posture = self.q0.copy() if self._posture_arg is None else self._posture_arg
        if length_scale is None:
            Jv, Jw = J[0, :3], J[0, 3:]
            length_scale = float(np.sqrt(np.sum(Jv**2) / max(np.sum(Jw**2), 1e-300)))
        self.length_scale = float(length_scale)
        Q = np.empty((N, self.n_joints))
        dQ = np.empty_like(Q)
        ddQr = np.empty_like(Q)
        ddQl = np.empty_like(Q)
        w_ref = np.empty(N)
        Q[0] = q[0]
        dq, ddq = self._rates(q, J, tg.v[:1], tg.dv[:1])
        dQ[0], ddQr[0], ddQl[0] = dq[0], ddq[0], ddq[0]
        w_ref[0] = self._check_point(tg.take([0]), q[0], J[0])
        # stage twists of the redundant arms' Runge-Kutta steps (middles, left ends)
        if self.redundant:
            mid = _Targets(self, 0.5 * (s[:-1] + s[1:]))
            self._v_mid, self._v_end = mid.v, np.empty((N - 1, 6))
            self._v_end[:] = _Targets(self, np.nextafter(s[1:], -np.inf)).v
        state = (s[0], q[0], dq[0], ddq[0], np.linalg.det(J[0]) if not self.redundant else 1.0)
        i = 1
        while i < N:
            # six joints: a block of nodes at once (Newton from the Taylor predictions of
            # the last node, vectorized), up to the next break; the node-by-node
            # continuation below when a check of the block fails
            if not self.redundant:
                end = min(i + _BLOCK, N)
                brk_after = np.nonzero(at_break[i:end])[0]
                if brk_after.size:
                    end = i + int(brk_after[0]) + 1
                done = self._block(state, slice(i, end), tg, dv_left, at_break,
                                   (Q, dQ, ddQr, ddQl, w_ref))
                if done is not None:
                    state, i = done, end
                    continue
            qi, Ji, det = self._advance(state, s[i], tg.take([i]), i - 1, 0)
            dq, ddq = self._rates(qi[None], Ji[None], tg.v[i:i + 1], tg.dv[i:i + 1])
            Q[i], dQ[i], ddQr[i] = qi, dq[0], ddq[0]
            if at_break[i]:
                ddQl[i] = self._rates(qi[None], Ji[None], tg.v[i:i + 1], dv_left[i:i + 1])[1][0]
            else:
                ddQl[i] = ddq[0]
            w_ref[i] = self._check_point(tg.take([i]), qi, Ji)
            state = (s[i], qi, dq[0], ddq[0], det)
            i += 1
        self._s_ref, self._q_ref, self._dq_ref = s, Q, dQ
        self._ddq_right, self._ddq_left = ddQr, ddQl
        self.manipulability = w_ref

    def _block(self, state, blk: slice, tg: _Targets, dv_left, at_break, out):
        """Six joints: nodes ``blk`` of the table from ``state`` at once.

        Newton (vectorized) from the Taylor predictions of the last node; accepted if every
        node converges, is within :data:`BRANCH_TOL` of the Taylor prediction from its
        neighbour, and keeps the sign of ``det J``. Then the nodes are checked in order
        (the first singular or out-of-limits one raises, as node by node). Returns the
        new state, or None (nothing stored) to go node by node.
        """
        sa, qa, dqa, ddqa, deta = state
        s = tg.s[blk]
        h = (s - sa)[:, None]
        pred = qa + h * dqa + 0.5 * h * h * ddqa
        if not np.isfinite(pred).all() or np.abs(pred - qa).max() > _MAX_STEP:
            return None
        sub = tg.take(blk)
        q, _, J, _, ok = self._newton(pred, sub)
        if not ok.all():
            return None
        det = np.linalg.det(J)
        if np.any(np.sign(det) != np.sign(deta)):
            return None
        dq, ddq = self._rates(q, J, sub.v, sub.dv)
        prev_q, prev_dq, prev_ddq = np.r_[qa[None], q[:-1]], np.r_[dqa[None], dq[:-1]], \
            np.r_[ddqa[None], ddq[:-1]]
        hh = np.diff(np.r_[sa, s])[:, None]
        taylor = prev_q + hh * prev_dq + 0.5 * hh * hh * prev_ddq
        if np.abs(q - taylor).max() > BRANCH_TOL:
            return None
        w = self._manipulability(J)
        lim = self.robot.limits
        bad = (w < self.singular_tol) | ((q < lim.q_min) | (q > lim.q_max)).any(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            self._check_point(sub.take([k]), q[k], J[k])     # raises
        Q, dQ, ddQr, ddQl, w_ref = out
        Q[blk], dQ[blk], ddQr[blk], ddQl[blk], w_ref[blk] = q, dq, ddq, ddq, w
        last = blk.stop - 1
        if at_break[last]:
            ddQl[last] = self._rates(q[-1:], J[-1:], sub.v[-1:], dv_left[last:last + 1])[1][0]
        return (s[-1], q[-1], dq[-1], ddq[-1], det[-1])

    def _advance(self, state, sb: float, tgb: _Targets, k: int | None, depth: int):
        """Continue from ``state`` (s, q, q', q'' right, det J) to ``sb``; halve on failure.

        ``k``: the table interval (its Runge-Kutta stage twists are precomputed), or None
        for a sub-step. Returns ``(q, J, det J)`` at ``sb``.
        """
        sa, qa, dqa, ddqa, deta = state
        h = sb - sa
        pred = qa + h * dqa + 0.5 * h * h * ddqa
        if self.redundant:
            if k is not None:
                v_mid, v_end = self._v_mid[k], self._v_end[k]
            else:
                st = _Targets(self, np.array([0.5 * (sa + sb), np.nextafter(sb, sa)]))
                v_mid, v_end = st.v
            k2 = self._ode((qa + 0.5 * h * dqa)[None], v_mid[None])[0]
            k3 = self._ode((qa + 0.5 * h * k2)[None], v_mid[None])[0]
            k4 = self._ode((qa + h * k3)[None], v_end[None])[0]
            start = qa + h / 6.0 * (dqa + 2.0 * k2 + 2.0 * k3 + k4)
        else:
            # the Taylor prediction, unless the speeds say the joints race (near a
            # singularity): then Newton from the last solution
            step = np.abs(pred - qa).max()
            start = pred if np.isfinite(step) and step <= _MAX_STEP else qa
        q, _, J, res, ok = self._newton(start[None], tgb)
        q, J = q[0], J[0]
        det = np.linalg.det(J) if not self.redundant else 1.0
        jump = np.abs(q - pred).max() > BRANCH_TOL
        flip = (not self.redundant) and np.sign(det) != np.sign(deta)
        if ok[0] and not jump and not flip:
            return q, J, det
        if depth < MAX_SPLIT:
            sm = 0.5 * (sa + sb)
            tgm = _Targets(self, np.array([sm]))
            qm, Jm, detm = self._advance(state, sm, tgm, None, depth + 1)
            dqm, ddqm = self._rates(qm[None], Jm[None], tgm.v, tgm.dv)
            self._check_point(tgm, qm, Jm)
            return self._advance((sm, qm, dqm[0], ddqm[0], detm), sb, tgb, None, depth + 1)
        if not ok[0]:
            self._raise_unreachable(tgb, res[0], q, f"from s = {sa:.6g} m")
        j = int(np.argmax(np.abs(q - qa)))
        why = (f"det J changes sign from s = {sa:.6g} m (a singularity crossed between them)"
               if flip else f"it is {np.abs(q - pred).max():.3g} rad from the continuation's "
               f"prediction (tolerance {BRANCH_TOL:g} rad)")
        raise PathError(
            f"the inverse kinematics of {self.robot.name} flips branch at "
            f"{_pose_text(sb, tgb.p[0], tgb.R[0])}: joint {j + 1} goes from {qa[j]:.4g} to "
            f"{q[j]:.4g} rad, {why}")

    def _raise_unreachable(self, tg: _Targets, res: float, q: np.ndarray, start: str):
        w = ""
        if hasattr(self, "length_scale"):
            J = self.robot.tool_jacobian(q[None])
            j = self._singular_joint(J[0])
            w = (f"; manipulability there {self._manipulability(J)[0]:.3g}, the motion it "
                 f"resolves worst mostly that of joint {j + 1}")
        raise PathError(
            f"the tool pose at {_pose_text(tg.s[0], tg.p[0], tg.R[0])} is out of reach of "
            f"{self.robot.name}: Newton {start} stops at a pose error of {res:.3g} (m, rad) "
            f"after {MAX_NEWTON} steps, with joints 1-{self.n_joints} at "
            f"[{', '.join(f'{x:.4g}' for x in q)}] rad{w}")

    def _singular_joint(self, J: np.ndarray) -> int:
        """The largest component of the least-resolvable joint motion (last right singular
        vector of the length-scaled ``J``, 6 x n)."""
        Js = J.copy()
        Js[:3] /= self.length_scale
        return int(np.argmax(np.abs(np.linalg.svd(Js)[2][5])))

    def _check_point(self, tg: _Targets, q: np.ndarray, J: np.ndarray) -> float:
        """Singularity and joint-limit checks at one point; returns the manipulability."""
        w = float(self._manipulability(J[None])[0])
        if w < self.singular_tol:
            j = self._singular_joint(J)
            raise PathError(
                f"the tool pose at {_pose_text(tg.s[0], tg.p[0], tg.R[0])} is (near) a kinematic "
                f"singularity of {self.robot.name}: manipulability {w:.3g} (length scale "
                f"{self.length_scale:.3g} m) is below the tolerance {self.singular_tol:g}; the "
                f"motion it cannot resolve is mostly that of joint {j + 1} (at {q[j]:.4g} rad)")
        lim = self.robot.limits
        bad = (q < lim.q_min) | (q > lim.q_max)
        if bad.any():
            j = int(np.argmax(bad))
            raise PathError(
                f"the tool pose at {_pose_text(tg.s[0], tg.p[0], tg.R[0])} needs joint {j + 1} at "
                f"{q[j]:.4g} rad, outside its limits [{lim.q_min[j]:.4g}, {lim.q_max[j]:.4g}] rad")
        return w
