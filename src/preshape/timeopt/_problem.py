"""The problem on a grid: every constraint's rows and bounds per grid point (internal).

A :class:`ConstraintSet` evaluates its constraints (:mod:`preshape.timeopt.constraints`)
at path points into a :class:`Problem`: second-order rows ``L <= a u + b x + v sqrt(x)
<= U`` per point (``x = sd²``, ``u = sdd``; the constant terms and Coulomb friction moved
into the bounds, over both signs next to a sign change of the joint's ``q'``) and the cap
on ``x`` from the first-order (speed) rows. The solver's kernels
(:mod:`preshape.timeopt._reachability`) see only these arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from .._jit import njit

from .._ahead import ahead
from ..exceptions import InfeasibleError, InputError
from ..paths.base import JointPath
from ..robots.base import Robot
from ._messages import static_message, where
from ._reachability import BIG
from .constraints import Constraint, PathSamples, Rows, SpeedRows

#: Feasibility tolerance of the 1-D steps, relative to each row's scale.
TOL = 1e-10
#: Most grid segments of one solve (checked before anything is allocated).
MAX_GRID = 1_000_000


def check_args(robot, path, n_grid, sd_start, sd_end):
    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a preshape.robots.Robot, got {type(robot).__name__}")
    if not isinstance(path, JointPath):
        raise InputError(f"path: expected a preshape.paths.JointPath, got {type(path).__name__}")
    if path.n_joints != robot.n_joints:
        raise InputError(f"path: has {path.n_joints} joints, robot {robot.name} has "
                         f"{robot.n_joints}")
    if not (np.isfinite(path.length) and path.length > 0):
        raise InputError(f"path.length: must be a positive number, got {path.length}")
    if isinstance(n_grid, bool) or not isinstance(n_grid, (int, np.integer)) or n_grid < 2:
        raise InputError(f"n_grid: expected an integer >= 2, got {n_grid!r}")
    if n_grid > MAX_GRID:
        raise InputError(f"n_grid: {n_grid} segments, more than the {MAX_GRID:,} a solve may "
                         "have (preshape.timeopt._problem.MAX_GRID; its arrays grow with it)")
    for name, v in (("sd_start", sd_start), ("sd_end", sd_end)):
        if not (np.isfinite(v) and v >= 0):
            raise InputError(f"{name}: expected a path speed >= 0, got {v}")


def row_max(M: np.ndarray) -> np.ndarray:
    """``np.max(M, axis=1)`` of an (N, n) array (faster for few columns; NaN propagates)."""
    out = M[:, 0].copy()
    for j in range(1, M.shape[1]):
        np.maximum(out, M[:, j], out=out)
    return out


def row_any(M: np.ndarray) -> np.ndarray:
    """``M.any(axis=1)`` of an (N, n) bool array (faster for few columns)."""
    out = M[:, 0].copy()
    for j in range(1, M.shape[1]):
        np.logical_or(out, M[:, j], out=out)
    return out


@dataclass
class Problem:
    """The constraints' rows on a set of path points (see the module docstring)."""

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    v: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    coulomb: np.ndarray
    joint: np.ndarray
    dq: np.ndarray
    w: np.ndarray
    dw: np.ndarray                      # dw/ds of the speed rows (NaN: unknown)
    vmax: np.ndarray
    names: list[str]
    speed_names: list[str]
    static: list[bool]
    units: list[str]
    speed_units: list[str]
    rest0: bool
    stop: np.ndarray | None = None     # (n_points, n_joints): q'_j is zero there (a sign change)
    touch: np.ndarray | None = None
    _bounds: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.stop is None:
            self.stop = np.zeros(self.dq.shape, dtype=np.bool_)

    def update(self) -> None:
        """Recompute the bounds ``U0``, ``L0`` and the speed cap (after ``stop`` changed)."""
        self._bounds = None

    def _limits(self) -> tuple:
        # computed on first use: a problem that is only cut into parts (the grid points
        # and the middles, evaluated together) or joined never needs its own
        if self._bounds is None:
            self._bounds = limits_kernel(self.a, self.c, self.dq, self.stop, self.coulomb,
                                         self.joint, self.lo, self.hi, self.w, self.vmax,
                                         self.rest0, False)
        return self._bounds

    @property
    def U0(self) -> np.ndarray:
        """Upper bounds on ``a u + b x + v sqrt(x)`` per point and row, shape (n_points, m)."""
        return self._limits()[0]

    @property
    def L0(self) -> np.ndarray:
        """Lower bounds, shape (n_points, m)."""
        return self._limits()[1]

    @property
    def vcap(self) -> np.ndarray:
        """The speed rows' cap on ``x = sd²`` per point, shape (n_points,)."""
        return self._limits()[2]

    @property
    def azero(self) -> np.ndarray:
        """Per-row zero-inertia thresholds, shape (m,)."""
        return self._limits()[3]

    def subset(self, idx: np.ndarray | slice) -> Problem:
        """The problem on the points ``idx`` (no new evaluation; a slice gives views)."""
        assert self.stop is not None
        return Problem(self.s[idx], self.a[idx], self.b[idx], self.c[idx], self.v[idx],
                       self.lo[idx], self.hi[idx], self.coulomb, self.joint, self.dq[idx],
                       self.w[idx], self.dw[idx], self.vmax, self.names, self.speed_names, self.static,
                       self.units, self.speed_units, self.rest0, self.stop[idx])

    def join(self, other: Problem, order: np.ndarray) -> Problem:
        """This problem's points and ``other``'s, in the order ``order`` of their
        concatenation (no new evaluation; the bounds are recomputed for the new neighbours)."""
        def cat(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(np.concatenate([a, b])[order])

        assert self.stop is not None and other.stop is not None
        return Problem(cat(self.s, other.s), cat(self.a, other.a), cat(self.b, other.b),
                       cat(self.c, other.c), cat(self.v, other.v), cat(self.lo, other.lo),
                       cat(self.hi, other.hi), self.coulomb, self.joint, cat(self.dq, other.dq),
                       cat(self.w, other.w), cat(self.dw, other.dw), self.vmax, self.names,
                       self.speed_names, self.static, self.units, self.speed_units, self.rest0,
                       cat(self.stop, other.stop))

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                    np.ndarray]:
        """``(a, b, c, v, U0, L0)`` (the arrays every pass takes)."""
        return self.a, self.b, self.c, self.v, self.U0, self.L0


class ConstraintSet:
    """The constraints of one solve, evaluated into :class:`Problem` objects.

    Parameters
    ----------
    robot : Robot
        The robot.
    path : JointPath
        The path.
    constraints : sequence of Constraint
        At least one second-order constraint (a path speed needs something to bound it).
    friction : bool
        Include the robot's friction in the torque rows.
    rest0 : bool
        The motion starts at rest (its first instant has ``qd = 0``: no Coulomb torque).
    """

    def __init__(self, robot: Robot, path: JointPath, constraints, friction: bool, rest0: bool):
        self.robot, self.path, self.friction, self.rest0 = robot, path, bool(friction), rest0
        self.constraints = list(constraints)
        for k, con in enumerate(self.constraints):
            if not isinstance(con, Constraint):
                raise InputError(f"constraints[{k}]: expected a preshape.timeopt.constraints."
                                 f"Constraint, got {type(con).__name__}")

    def evaluate(self, s: np.ndarray) -> Problem:
        """The rows at path points ``s`` (shape (n_points,)).

        Parameters
        ----------
        s : ndarray, shape (n_points,)
            Path parameters.
        """
        samples = PathSamples(self.robot, self.path, s)
        rows: list[Rows] = []
        speeds: list[SpeedRows] = []
        for con in self.constraints:
            out = con.rows(samples, self.friction)
            if isinstance(out, Rows):
                rows.append(out)
            elif isinstance(out, SpeedRows):
                speeds.append(out)
            else:
                raise InputError(f"{type(con).__name__}.rows: expected Rows or SpeedRows, got "
                                 f"{type(out).__name__}")
        if not rows:
            raise InputError("constraints: no second-order constraint (torque, acceleration or "
                             "SecondOrderConstraint) bounds the path acceleration")
        npts, n = samples.n_points, self.robot.n_joints
        def cat(key: str) -> np.ndarray:
            if len(rows) == 1:      # one constraint: its own array (copied if not contiguous)
                return np.ascontiguousarray(getattr(rows[0], key), dtype=float)
            return np.ascontiguousarray(np.concatenate([getattr(r, key) for r in rows], axis=1),
                                        dtype=float)

        def cat_dw() -> np.ndarray:
            parts = [sp.dw if sp.dw is not None and np.shape(sp.dw) == np.shape(sp.w) else
                     np.broadcast_to(np.nan if sp.dw is None else sp.dw, np.shape(sp.w))
                     for sp in speeds]
            return np.ascontiguousarray(parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1),
                                        dtype=float)

        prob = Problem(
            s=samples.s, a=cat("a"), b=cat("b"), c=cat("c"), v=cat("v"), lo=cat("lo"), hi=cat("hi"),
            coulomb=np.concatenate([r.coulomb for r in rows]).astype(float),
            joint=np.concatenate([r.joint for r in rows]).astype(np.int64),
            dq=np.ascontiguousarray(samples.dq),
            w=(np.ascontiguousarray(np.concatenate([sp.w for sp in speeds], axis=1), dtype=float)
               if speeds else np.zeros((npts, 0))),
            dw=cat_dw() if speeds else np.zeros((npts, 0)),
            vmax=(np.concatenate([sp.vmax for sp in speeds]).astype(float) if speeds else np.zeros(0)),
            names=[nm for r in rows for nm in r.names],
            speed_names=[nm for sp in speeds for nm in sp.names],
            static=[st for r in rows for st in r.static],
            units=[u for r in rows for u in r.unit], speed_units=[u for sp in speeds for u in sp.unit],
            rest0=self.rest0)
        # one reduction when all are finite (a NaN or inf makes the sum non-finite)
        if not (math.isfinite(prob.a.sum()) and math.isfinite(prob.b.sum())
                and math.isfinite(prob.c.sum()) and math.isfinite(prob.v.sum())):
            for name, arr in (("a", prob.a), ("b", prob.b), ("c", prob.c), ("v", prob.v)):
                if not np.isfinite(arr).all():
                    i, r = np.argwhere(~np.isfinite(arr))[0]
                    raise InputError(f"path: coefficient {name} of {prob.names[r]} is not finite at "
                                     f"{where(self.path, s[i])}")
        if prob.joint.size and prob.joint.max() >= n:
            raise InputError(f"constraint rows name joint {int(prob.joint.max()) + 1} of a "
                             f"{n}-joint robot")
        return prob

    def speeds(self, s: np.ndarray) -> np.ndarray:
        """The speed rows' ``w`` at path points ``s``, shape (n_points, k) (the path only:
        the robot's dynamics are not evaluated).

        Parameters
        ----------
        s : ndarray, shape (n_points,)
            Path parameters.
        """
        samples = PathSamples(self.robot, self.path, s)
        outs = [con.rows(samples, self.friction) for con in self.constraints if con.first_order]
        ws = [out.w for out in outs if isinstance(out, SpeedRows)]
        if len(ws) == 1:
            return np.asarray(ws[0], dtype=float)
        return np.concatenate(ws, axis=1) if ws else np.zeros((samples.n_points, 0))

    def scales(self, prob: Problem) -> np.ndarray:
        """Per-row scale: the larger finite bound magnitude along the path (else 1)."""
        lim = np.where(np.isfinite(prob.hi), np.abs(prob.hi), 0.0)
        lim = np.maximum(lim, np.where(np.isfinite(prob.lo), np.abs(prob.lo), 0.0))
        top = np.max(lim, axis=0) if lim.shape[0] else np.zeros(lim.shape[1])   # NaN propagates
        return np.where(top > 0, top, 1.0)


def check_rest_ends(path, prob: Problem, rest0: bool, rest1: bool) -> None:
    """A motion from or to rest needs every joint held still at that end."""
    for i, rest in ((0, rest0), (prob.s.size - 1, rest1)):
        msg = static_message(path, prob, i) if rest else None
        if msg:
            raise InfeasibleError(msg)


@ahead
@njit(cache=True)
def limits_kernel(a, c, dq, stop, coulomb, joint, lo, hi, w, vmax, rest0, rest1):
    """Bounds on ``a u + b x + v sqrt(x)`` per row, the speed cap on x, and the rows'
    zero-inertia thresholds: ``1e-12`` times each row's largest ``|a|`` (below it ``a_r``
    counts as zero).

    Row ``r``'s Coulomb term ``coulomb_r sign(q'_j)`` (``j = joint[r]``, -1: none) is taken
    over both signs at a point where ``q'_j`` is zero (``stop[i, j]``: the solver puts a
    grid point at every sign change it finds) and at both ends of a segment inside which
    the sign changes (including 0 at an end at rest). Returns ``(U, L, vcap, azero)``.
    """
    N1, m = c.shape
    U = np.empty((N1, m))
    L = np.empty((N1, m))
    vcap = np.full(N1, BIG)
    top = np.zeros(m)
    for i in range(N1):
        for r in range(m):
            t = abs(a[i, r])
            if t > top[r] or np.isnan(t):
                top[r] = t
        for r in range(m):
            j = joint[r]
            smin = 0.0
            smax = 0.0
            if j >= 0 and coulomb[r] != 0.0 and stop[i, j]:
                smin = -1.0
                smax = 1.0
            elif j >= 0 and coulomb[r] != 0.0:
                sg = np.sign(dq[i, j])
                smin = sg
                smax = sg
                if i > 0 and not stop[i - 1, j]:
                    sp = np.sign(dq[i - 1, j])
                    smin = min(smin, sp)
                    smax = max(smax, sp)
                if i < N1 - 1 and not stop[i + 1, j]:
                    sn = np.sign(dq[i + 1, j])
                    smin = min(smin, sn)
                    smax = max(smax, sn)
                if (i == 0 and rest0) or (i == N1 - 1 and rest1):
                    smin = min(smin, 0.0)
                    smax = max(smax, 0.0)
            U[i, r] = hi[i, r] - c[i, r] - coulomb[r] * smax
            L[i, r] = lo[i, r] - c[i, r] - coulomb[r] * smin
        for k in range(w.shape[1]):
            d = w[i, k]
            if d > 0.0 and np.isfinite(vmax[k]):
                x = (vmax[k] / d) ** 2
                if x < vcap[i]:
                    vcap[i] = x
    azero = np.empty(m)
    for r in range(m):
        t = top[r]
        azero[r] = 1e-12 * (t if (t > 1e-300 or np.isnan(t)) else 1e-300)
    return U, L, vcap, azero
