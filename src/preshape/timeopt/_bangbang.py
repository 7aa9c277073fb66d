"""The second-order solver behind :func:`preshape.timeopt.solve` (internal).

Grid design, probes, margins, fine solves, tightening, refinement and the verification
at the probes; the method and its accuracy are in the docstring of
:mod:`preshape.timeopt.solve`.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InfeasibleError, InputError, PreshapeWarning
from ..paths.base import JointPath
from ..robots.base import Robot
from ._grid import adapted_grid, with_breaks
from ._margins import sliding_max, stretch_margins
from ._messages import point_message, stage_message, where
from ._passes import cold_backward, cold_forward, plain_solve
from ._probe import (MAX_ADDED, MAX_LEVELS, SPEED_THETAS, ExactSpeeds, check, deviations,
                     midpoints, peak_round_kernel, speed_ratios, split, unresolved)
from ._problem import TOL, ConstraintSet, Problem, check_args, check_rest_ends, row_any, row_max
from ._reachability import BIG, backward_kernel, const_segments, forward_kernel, mvc_kernel
from ._refine import REFINE_MIN, refine
from .constraints import (Constraint, JointTorqueLimit, JointVelocityLimit,
                          keyword_limits, merged)
from .result import TimeOptimalResult
from ._segments import segment_accels, segment_times, speed_dips

__all__ = ["solve_bang_bang"]


class _Failure(InfeasibleError):
    """An infeasible step at grid point ``index`` (may be a too coarse grid or margin there)."""

    def __init__(self, message: str, index: int) -> None:
        super().__init__(message)
        self.index = int(index)


_SAFETY = 1.2  # factor on the in-segment error bound of a solution when a margin is set
_SAFETY_EST = 1.5  # the same for the first margin, estimated from the coarse solution
_MAX_SOLVES = 8
_COARSE = 8  # the coarse pass uses n_grid // _COARSE segments
_COARSE_WINDOW = 4  # fine points over which the coarse margin estimate is widened
_RESOLVE_WINDOW = 1  # the same for the margin of a re-solve
_SWING = 0.25  # a segment's acceleration swings when |u1 - u0| > this (|u0| + |u1|)
_LINEAR_MAX = 5e-3  # largest in-segment bound (relative) of a linear-acceleration segment
_COARSE_X_FACTOR = 1.05
_PRIOR_MAX = 1e-5  # largest a priori margin used (relative); beyond, from the solution
_REFINE = True  # re-solve with margins from the torque measured inside the segments
_TIGHTEN = True  # solve again with the accepted solution's own bound as the margin
_TIGHTEN_MIN = 1e-2  # ... when that lowers the margin somewhere by more than this (relative;
# a margin within 1 % of what the solution needs costs ~1e-7 of the duration on the
# benchmark arms, a solve costs a quarter of the time; a far too wide estimate, e.g. 0.9
# of the limit at a short blend, costs percents)
_TIGHTEN_ITER = 3  # solves at most to find a tighter margin that verifies
_GRADE_LEVELS = 0.5  # halvings of an end segment at rest (with viscous friction), per log2(N)
_MAX_LOCAL_REFINE = 24  # refinements around an infeasible point before it is reported
_LOCAL_HALF = 3  # segments on either side of it that are split
_LOCAL_MIN = 1e-6  # no segment there is split below this fraction of the path's length
_VERIFY_ITER = 8  # solves at most to make the probes' check hold
_VERIFY_TOL = 1e-9  # excess accepted at a probe, relative to the row's scale
_VERIFY_SAFETY = 1.5  # factor on a probe's excess added to the margins
_VERIFY_ABS = 1e-7  # added to it, relative to the row's scale
_SPEED_EXACT = 1e-2  # a segment's speeds within this of a limit are checked on the path itself
_SPEED_TRUST = 1e-10  # ... unless their interpolation is off by at most this (relative)
_PEAK_ROUNDS = 2  # parabola steps that locate a speed peak inside such a segment
_PEAK_D0 = 1.0 / 16.0  # half-width of their first bracket, relative to the segment


def solve_bang_bang(robot: Robot, path: JointPath, *, n_grid: int = 1000,
                    constraints: list[Constraint] | None = None, tau_min: ArrayLike | None = None,
                    tau_max: ArrayLike | None = None, qd_max: ArrayLike | None = None,
                    qdd_max: ArrayLike | None = None, tool_speed: float | None = None,
                    friction: bool = True, sd_start: float = 0.0, sd_end: float = 0.0,
                    grid: str = "adaptive") -> TimeOptimalResult:
    """:func:`~preshape.timeopt.solve` with second-order limits only (same parameters,
    result and errors; the method is in the docstring of :mod:`preshape.timeopt.solve`)."""
    t_start = time.perf_counter()
    check_args(robot, path, n_grid, sd_start, sd_end)
    if grid not in ("adaptive", "uniform"):
        raise InputError(f"grid: expected 'adaptive' or 'uniform', got {grid!r}")
    cons = _constraint_list(robot, constraints, tau_min, tau_max, qd_max, qdd_max, tool_speed)
    cset = ConstraintSet(robot, path, cons, friction, sd_start == 0.0)
    task = _Task(robot, path, cset, sd_start == 0.0, sd_end == 0.0, sd_start**2, sd_end**2)
    fine = _design_grid(task, int(n_grid), grid)
    _probe_and_resolve(task, fine)
    for attempt in range(_MAX_LOCAL_REFINE + 1):
        try:
            margin = _first_margin(task, fine)
            sol = _solve_until_verified(task, fine, margin)
            break
        except _Failure as fail:
            # infeasible on this grid: refine around the point (its margins and the
            # discretization shrink); raise only where the grid is already fine there
            if attempt == _MAX_LOCAL_REFINE or not _refine_around(task, fine, fail.index):
                raise InfeasibleError(str(fail)) from None
    sol = _tighten(task, fine, sol)
    if _REFINE and float(np.max(sol.margin / task.S)) > REFINE_MIN:
        tk = time.perf_counter()
        p = fine.p
        alt = refine(cset, fine.s, fine.H, *p.coefficients(), task.S, fine.vcap(), p.azero,
                     fine.cst, sol.margin, sol.x, sol.u0, sol.u1, task.x0, task.x_end, fine.brk)
        sol.t_kernel += time.perf_counter() - tk
        if alt is not None:
            sol.x, sol.u0, sol.u1, sol.refined, sol.margin = alt
            sol.solves += sol.refined
    sol = _verify_probes(task, fine, sol)
    return _result(task, fine, sol, grid, time.perf_counter() - t_start)


def _constraint_list(robot, constraints, tau_min, tau_max, qd_max, qdd_max, tool_speed) -> list:
    """The keywords' limits, replaced by same-class entries of ``constraints``, plus those."""
    given = list(constraints or ())
    for k, con in enumerate(given):
        if not isinstance(con, Constraint):
            raise InputError(f"constraints[{k}]: expected a preshape.timeopt.constraints.Constraint, "
                             f"got {type(con).__name__}")
    return merged(keyword_limits(robot, tau_min, tau_max, qd_max, qdd_max, tool_speed), given)


# ------------------------------------------------------------------ the steps
@dataclass
class _Task:
    """What is solved: robot, path, its constraint set, rest at the ends, the squared
    boundary speeds, and (set by :func:`_design_grid`) the rows' scales ``S``."""

    robot: Robot
    path: JointPath
    cset: ConstraintSet
    rest0: bool
    rest1: bool
    x0: float
    x_end: float
    S: np.ndarray = field(default_factory=lambda: np.zeros(0))   # set by _design_grid


@dataclass
class _Fine:
    """The fine grid ``s`` (segments ``H``, break segments ``brk``), its problem ``p``, the
    segments kept at a constant path acceleration ``cst``, and the coarse solution
    ``(sc, xc, co)`` it was designed from (None on grids of fewer than 16 segments or when
    the coarse pass failed)."""

    s: np.ndarray
    H: np.ndarray
    brk: np.ndarray
    p: Problem
    cst: np.ndarray
    coarse: tuple | None
    mid: Problem | None = None        # the problem at the segments' middles
    dev: tuple | None = None          # the coefficients' measured chord distances there
    capfac: np.ndarray | None = None  # factors (<= 1) on the speed cap, from the probes
    added: int = 0                    # points added by splitting unresolved segments
    last: _LastSolve | None = None    # the last fine solve on this grid, for a re-solve

    def vcap(self) -> np.ndarray:
        """The speed cap on ``x`` at the grid points (lowered where a probe needed it)."""
        return self.p.vcap if self.capfac is None else self.p.vcap * self.capfac


@dataclass
class _LastSolve:
    """What a re-solve on the same grid (``p``) reuses: the inputs of the last fine solve
    (bounds ``U``, ``L``, cap ``vcap``, constant-acceleration flags ``cst``), its velocity
    limit curve ``mvc``, the backward pass's sets ``lo``, ``hi``, bisections ``nb`` and
    rows ``GS``, ``MS``, and the motion ``x``."""

    p: Problem
    U: np.ndarray
    L: np.ndarray
    vcap: np.ndarray
    cst: np.ndarray
    mvc: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    nb: np.ndarray
    GS: np.ndarray
    MS: np.ndarray
    x: np.ndarray


@dataclass
class _Solution:
    """The fine solution (``x = sd²`` at the points, path accelerations ``u0, u1`` at the
    ends of every segment, its in-segment ``bound`` and the ``margin`` used) and counters."""

    x: np.ndarray
    u0: np.ndarray
    u1: np.ndarray
    bound: np.ndarray
    margin: np.ndarray
    solves: int = 0
    bisections: int = 0
    t_kernel: float = 0.0
    refined: int = 0
    probe_solves: int = 0


def _design_grid(task: _Task, N: int, grid: str) -> _Fine:
    """Step 1: the coarse solve (uniform, no margin) and the fine grid designed from it.

    On a uniform grid the coarse problem is every 8th point of the fine one (the path is
    evaluated once); on the adaptive grid the coarse problem is evaluated apart and the
    fine points follow its torque drift (:func:`~preshape.timeopt._grid.adapted_grid`)."""
    path, cset = task.path, task.cset
    length = float(path.length)
    breaks = np.asarray(getattr(path, "breaks", ()), dtype=float)
    knots = np.asarray(getattr(path, "knots", ()), dtype=float)
    s: np.ndarray | None = None
    brk: np.ndarray | None = None
    if not (grid == "adaptive" and N >= 16):   # else the adaptive grid replaces it
        s, brk = with_breaks(np.linspace(0.0, length, N + 1), breaks, knots)
    fi = coarse = mid0 = None
    if N >= 16:
        if grid == "adaptive":
            sc = np.linspace(0.0, length, max(8, N // _COARSE) + 1)
            co = cset.evaluate(sc)
        else:
            assert s is not None
            fi, mid0 = _with_middles(cset, s)
            idx = np.unique(np.round(np.linspace(0, s.size - 1, max(8, N // _COARSE) + 1)).astype(int))
            sc = s[idx]
            co = fi.subset(idx)
        task.S = cset.scales(co)
        check_rest_ends(path, co, task.rest0, task.rest1)
        xc = plain_solve(co, sc, task.S, task.x0, task.x_end)
        coarse = None if xc is None else (sc, xc, co)
    if grid == "adaptive" and coarse is not None:
        s, brk = with_breaks(adapted_grid(coarse[0], coarse[1], coarse[2], task.S, N), breaks,
                             knots)
    elif s is None:                            # the coarse pass failed: a uniform grid
        s, brk = with_breaks(np.linspace(0.0, length, N + 1), breaks, knots)
    assert s is not None and brk is not None
    if _viscous(task, s):
        s, brk = with_breaks(_graded_ends(s, task.rest0, task.rest1, N), breaks, knots)
    mid = None
    if fi is None or fi.s.size != s.size or not np.array_equal(fi.s, s):
        fi, mid = _with_middles(cset, s)
    fi, brk = _coulomb_crossings(task, fi, brk)
    s = fi.s
    if task.S.size == 0:
        task.S = cset.scales(fi)
    check_rest_ends(path, fi, task.rest0, task.rest1)
    if not (np.isfinite(fi.U0).any() or np.isfinite(fi.L0).any() or np.any(fi.vcap < 0.999e12)):
        raise InputError("constraints: every limit is infinite; nothing bounds the path speed "
                         "(give finite torque, speed or acceleration limits)")
    cst = const_segments(fi.a, fi.azero)  # segments kept at a constant path acceleration
    cst &= ~brk                            # ... never a break segment: u jumps there
    return _Fine(s, np.diff(s), brk, fi, cst, coarse, mid=mid if mid is not None else mid0)


def _with_middles(cset: ConstraintSet, s: np.ndarray) -> tuple[Problem, Problem]:
    """The problem at the points ``s`` and at the middles of their segments, from one
    evaluation (the rows are pointwise; each part's bounds are computed on its own)."""
    n = s.size
    both = cset.evaluate(np.concatenate([s, midpoints(s)]))
    return both.subset(slice(0, n)), both.subset(slice(n, 2 * n - 1))


def _coulomb_crossings(task: _Task, prob: Problem, brk: np.ndarray) -> tuple[Problem, np.ndarray]:
    """A grid point at every sign change of ``q'_j`` of a joint with Coulomb friction.

    Where ``q'_j`` changes sign inside a segment, both its ends must hold for both signs
    of the Coulomb torque (an ``O(h)`` loss each, first-order convergence); with a point at
    the zero itself (found by two secant steps on the path) only that point does
    (``Problem.stop``)."""
    assert prob.stop is not None
    joints = np.unique(prob.joint[(prob.joint >= 0) & (prob.coulomb != 0)])
    if joints.size == 0:
        return prob, brk
    dq = prob.dq[:, joints]
    sgn = np.sign(dq)
    change = (sgn[:-1] * sgn[1:] < 0) & ~brk[:, None]
    seg, col = np.nonzero(change)
    if seg.size == 0:
        return prob, brk
    s = prob.s
    lo, hi = s[seg], s[seg + 1]
    flo, fhi = dq[seg, col], dq[seg + 1, col]
    for _ in range(2):                 # secant steps, keeping the bracket
        est = np.clip(lo - flo * (hi - lo) / (fhi - flo), lo, hi)
        order = np.argsort(est)                 # one batched evaluation per step
        f_sorted = task.cset.evaluate(est[order]).dq[np.arange(est.size), joints[col[order]]]
        f_est = np.empty_like(est)
        f_est[order] = f_sorted
        left = np.sign(f_est) == np.sign(flo)
        lo, flo = np.where(left, est, lo), np.where(left, f_est, flo)
        hi, fhi = np.where(left, hi, est), np.where(left, fhi, f_est)
    est = np.clip(lo - flo * (hi - lo) / (fhi - flo), lo, hi)
    tol = 1e-9 * float(task.path.length)
    near = np.abs(s[np.searchsorted(s, est).clip(0, s.size - 1)] - est) <= tol
    stop = prob.stop.copy()
    for e, c in zip(est[near], col[near], strict=True):      # already a grid point
        stop[int(np.argmin(np.abs(s - e))), joints[c]] = True
    prob.stop = stop
    new_s, new_c = est[~near], col[~near]
    if new_s.size == 0:
        prob.update()
        return prob, brk
    k = np.argsort(new_s)
    new_s, new_c = new_s[k], new_c[k]
    add = task.cset.evaluate(new_s)
    add.stop = np.zeros_like(add.dq, dtype=np.bool_)
    add.stop[np.arange(new_s.size), joints[new_c]] = True
    order = np.argsort(np.concatenate([s, new_s]), kind="stable")
    merged = prob.join(add, order)
    # a crossing sits inside an ordinary segment, never a break one
    return merged, _keep_breaks(brk, s, merged.s)


def _keep_breaks(brk: np.ndarray, s_old: np.ndarray, s_new: np.ndarray) -> np.ndarray:
    """The break mask on a grid with points added inside non-break segments."""
    out = np.zeros(s_new.size - 1, dtype=bool)
    for i in np.flatnonzero(brk):
        k = int(np.searchsorted(s_new, s_old[i]))
        out[k] = True
    return out


def _viscous(task: _Task, s: np.ndarray) -> bool:
    """Whether the rows have a term in ``sd`` (viscous friction) and an end is at rest."""
    return (task.rest0 or task.rest1) and task.cset.friction and bool(
        np.any(task.robot.friction.viscous != 0))


def _graded_ends(s: np.ndarray, rest0: bool, rest1: bool, N: int) -> np.ndarray:
    """The grid with the first and last segment graded geometrically toward an end at rest.

    With viscous friction ``sd²`` leaves rest as ``2 u s + c s^(3/2)``, which a quadratic
    on the first segment misses by ``O(h)`` in time (first-order convergence); halving
    that segment :data:`_GRADE_LEVELS` times (about ``log2(N)`` more points) makes the
    error of the graded stretch ``O(h²)`` again."""
    levels = max(2, int(np.ceil(_GRADE_LEVELS * np.log2(max(N, 2)))))
    extra = []
    if rest0:
        extra.append(s[1] * 2.0 ** -np.arange(1, levels + 1))
    if rest1:
        extra.append(s[-1] - (s[-1] - s[-2]) * 2.0 ** -np.arange(1, levels + 1))
    return np.unique(np.concatenate([s, *extra])) if extra else s


def _first_margin(task: _Task, fine: _Fine) -> np.ndarray:
    """Step 2: the first in-segment margin, so that few fine solves suffice.

    From the coarse solution (widened over a few points); without one, an a priori bound
    where it is small."""
    s, H, brk, p = fine.s, fine.H, fine.brk, fine.p
    a, b, c, v, U0, L0 = p.coefficients()
    N = H.size
    if fine.coarse is None:
        mvc0 = mvc_kernel(a, b, v, U0, L0, task.S, p.vcap, p.azero, TOL)
        if (mvc0 < 0).any():
            i = int(np.argmax(mvc0 < 0))
            raise InfeasibleError(point_message(task.path, p, U0, L0, i))
        xcap0 = np.minimum(mvc0, p.vcap)
        prior = stretch_margins(mvc0, H, H, xcap0, H, a, b, c, v, U0, L0, p.azero, _SAFETY_EST,
                                True, brk, fine.dev)
        return np.where(prior <= _PRIOR_MAX * task.S, prior, 0.0)
    sc, xc, co = fine.coarse
    x_est = np.minimum(np.interp(s, sc, xc) * _COARSE_X_FACTOR, p.vcap)
    # path accelerations: the coarse one (constant per coarse segment), varying inside
    # a fine segment by its share h/h_coarse of the changes between coarse segments.
    # (Segments are not held at a constant acceleration here: near a switch of the coarse
    # solution that would lose O(h) per segment on a stretch that does not shrink with
    # the grid, first-order convergence; the segments of the fine solution that swing
    # between its limits are found after its first solve, see _solve_until_verified.)
    uc = np.diff(xc) / (2 * np.diff(sc))
    ucp = np.concatenate([uc[:1], uc, uc[-1:]])
    jump = np.abs(np.diff(ucp)) * (uc.size / N)
    spread = np.maximum(jump[:-1], jump[1:])
    j = np.minimum(np.maximum(np.searchsorted(sc, 0.5 * (s[:-1] + s[1:])) - 1, 0), uc.size - 1)
    spread = np.where(fine.cst, 0.0, spread[j])
    u_mid = np.diff(x_est) / (2 * H)
    est = stretch_margins(x_est, u_mid - 0.5 * spread, u_mid + 0.5 * spread, p.vcap, H,
                          a, b, c, v, U0, L0, p.azero, _SAFETY_EST, False, brk, fine.dev)
    return sliding_max(est, _COARSE_WINDOW)


def _one_solve(task: _Task, fine: _Fine, margin: np.ndarray):
    """One fine solve with ``margin``: ``(x, u0, u1, bound, n_bisect)``, or raises
    :class:`InfeasibleError` naming where and why."""
    path, s, H, brk, p = task.path, fine.s, fine.H, fine.brk, fine.p
    a, b, c, v, U0, L0 = p.coefficients()
    vcap, azero, cst, S = fine.vcap(), p.azero, fine.cst, task.S
    x0, x_end, N = task.x0, task.x_end, H.size
    U = U0 - margin
    L = L0 + margin
    # a re-solve on the same grid recomputes only what its changed inputs reach (the
    # velocity limit curve is pointwise, the passes are recurrences): the same numbers
    prev, fine.last = (fine.last if fine.last is not None and fine.last.p is p else None), None
    if prev is None:
        mvc = mvc_kernel(a, b, v, U, L, S, vcap, azero, TOL)
        redo = np.ones(N, dtype=np.bool_)
    else:
        pts = row_any(U != prev.U) | row_any(L != prev.L) | (vcap != prev.vcap)
        mvc = prev.mvc.copy()
        k = np.flatnonzero(pts)
        if k.size:
            mvc[k] = mvc_kernel(a[k], b[k], v[k], U[k], L[k], S, vcap[k], azero, TOL)
        redo = pts[:-1] | pts[1:] | (cst != prev.cst)
    if (mvc < 0).any():
        i = int(np.argmax(mvc < 0))
        raise _Failure(point_message(path, p, U, L, i), i)
    xcap = np.minimum(mvc, vcap)
    if x_end > xcap[N] * (1 + 1e-9):
        raise _Failure(f"sd_end: path speed {np.sqrt(x_end):.4g} is above the velocity "
                       f"limit curve {np.sqrt(xcap[N]):.4g} at {where(path, s[N])}", N)
    if prev is None:
        lo, hi, fail, nbis, nb, GS, MS = cold_backward(a, b, v, U, L, S, azero, cst, xcap,
                                                       min(x_end, xcap[N]), H, TOL)
    else:
        lo, hi, fail, nbis, nb, GS, MS = backward_kernel(
            a, b, v, U, L, S, azero, cst, xcap, min(x_end, xcap[N]), H, TOL, redo, prev.lo,
            prev.hi, prev.nb, prev.GS, prev.MS)
    if fail >= 0:
        raise _Failure(stage_message(path, p, fail), fail)
    if not (lo[0] * (1 - 1e-9) - 1e-12 <= x0 <= hi[0] * (1 + 1e-9) + 1e-12):
        over = [i for i in range(s.size) if any(
            st and max(p.c[i, r] - p.hi[i, r], p.lo[i, r] - p.c[i, r]) > 0
            for r, st in enumerate(p.static))]
        if x0 < lo[0] and over:
            # only momentum could carry a joint over a stretch where it cannot
            # hold still, and not enough of it can be gained from sd_start
            raise _Failure(stage_message(path, p, over[0]), over[0])
        raise _Failure(
            f"sd_start: path speed {np.sqrt(x0):.4g} is outside the speeds "
            f"[{np.sqrt(lo[0]):.4g}, {np.sqrt(hi[0]):.4g}] from which the end can be "
            f"reached at {where(path, s[0])}", 0)
    x_start = min(max(x0, lo[0]), hi[0])
    if prev is None:
        x, fail = cold_forward(a, b, v, U, L, S, azero, cst, lo, hi, x_start, H, TOL, GS, MS)
    else:
        x, fail = forward_kernel(a, b, v, U, L, S, azero, cst, lo, hi, x_start, H, TOL, GS, MS,
                                 redo, prev.lo, prev.hi, prev.x)
    if fail >= 0:
        raise _Failure(stage_message(path, p, fail), fail)
    fine.last = _LastSolve(p, U, L, vcap.copy(), cst.copy(), mvc, lo, hi, nb, GS, MS, x)
    u0, u1 = segment_accels(a, b, v, U, L, azero, cst, x, H)
    bound = stretch_margins(x, u0, u1, xcap, H, a, b, c, v, U0, L0, azero, 1.0, False, brk,
                            fine.dev)
    return x, u0, u1, bound + 1e-12 * S, nbis


def _solve_until_verified(task: _Task, fine: _Fine, margin: np.ndarray, *,
                          max_solves: int = _MAX_SOLVES, estimated: bool = True) -> _Solution:
    """Step 3: solve until the solution's in-segment bound is within the margin used.

    Segments short of their margin whose linear acceleration swings (switches, stretches
    along the velocity limit curve) or would need a wide margin keep a constant one; an
    estimated margin (``estimated``: not from a fine solution) that makes the problem
    infeasible is dropped once. After ``max_solves`` solves the last one is returned (a
    warning when that is the main pass, its bound may exceed its margin)."""
    S, H, N = task.S, fine.H, fine.H.size
    solves = 0
    t_kernel = 0.0
    while True:
        solves += 1
        tk = time.perf_counter()
        try:
            x, u0, u1, bound, nbis = _one_solve(task, fine, margin)
        except InfeasibleError:
            # an estimated margin can be too wide where the problem is nearly infeasible:
            # start again without one (the solutions then set it)
            if estimated and margin.any():
                estimated = False
                margin = np.zeros_like(margin)
                continue
            raise
        finally:
            t_kernel += time.perf_counter() - tk
        estimated = False
        short = row_any(bound > margin * (1 + 1e-9))
        wide = ~fine.cst & speed_dips(x, u0, u1, H)  # the path speed nearly stops inside
        if short.any():
            rel = row_max(bound / S)
            swing = np.abs(u1 - u0) > _SWING * (np.abs(u0) + np.abs(u1))
            wide |= (~fine.cst & (short[:-1] | short[1:])
                     & (swing | (np.maximum(rel[:-1], rel[1:]) > _LINEAR_MAX)))
        if wide.any() and solves < max_solves:
            fine.cst |= wide & ~fine.brk
            pts = np.zeros(N + 1, bool)
            pts[:-1] |= wide
            pts[1:] |= wide
            keep = np.where(pts[:, None], 0.0, bound)
            margin = np.maximum(margin, sliding_max(_SAFETY * keep, _RESOLVE_WINDOW))
            continue
        if not short.any():
            break
        if solves >= max_solves:
            if max_solves < _MAX_SOLVES:
                break
            warnings.warn(f"timeopt: in-segment margin did not settle after {solves} solves "
                          f"(largest shortfall {np.max((bound - margin) / S):.3g} of the limit)",
                          PreshapeWarning, stacklevel=3)
            break
        # widened over a few points: switching points move as the margin changes
        margin = np.maximum(margin, sliding_max(_SAFETY * bound, _RESOLVE_WINDOW))
    return _Solution(x, u0, u1, bound, margin, solves=solves, bisections=int(nbis),
                     t_kernel=t_kernel)


def _tighten(task: _Task, fine: _Fine, sol: _Solution) -> _Solution:
    """Step 4: the accepted margin comes from an estimate (or an earlier solve) and can be
    well above what this solution needs: solve again from ``_SAFETY`` times its own bound
    (step 3 with at most :data:`_TIGHTEN_ITER` solves) and keep that solution if it
    verifies and is faster."""
    verified = bool((sol.bound <= sol.margin * (1 + 1e-9)).all())
    tight = _SAFETY * sol.bound
    excess = float(np.max(row_max((sol.margin - tight) / task.S)))
    if not (verified and _TIGHTEN and excess > _TIGHTEN_MIN):
        return sol
    try:
        alt = _solve_until_verified(task, fine, tight, max_solves=_TIGHTEN_ITER, estimated=False)
    except InfeasibleError:
        return sol
    alt.solves += sol.solves
    alt.bisections += sol.bisections
    alt.t_kernel += sol.t_kernel
    if not (alt.bound <= alt.margin * (1 + 1e-9)).all():
        sol.solves, sol.bisections, sol.t_kernel = alt.solves, alt.bisections, alt.t_kernel
        return sol
    return alt


def _probe_and_resolve(task: _Task, fine: _Fine) -> None:
    """Step 1b: the problem at every segment's middle; split unresolved segments.

    A segment whose middle is far from what the neighbouring slopes predict (a feature
    of the path narrower than the grid) is split at its middle, which becomes a grid point;
    the halves are probed in turn (:mod:`preshape.timeopt._probe`)."""
    n_base = fine.H.size
    m_s = midpoints(fine.s)
    if fine.mid is None or not np.array_equal(fine.mid.s, m_s):
        # evaluated with the grid, unless the grid changed since (Coulomb crossings)
        prev = fine.mid
        old = None if prev is None else np.isin(m_s, prev.s)
        if prev is None or old is None or not old.any():
            fine.mid = task.cset.evaluate(m_s)
        else:
            fresh = task.cset.evaluate(m_s[~old])
            keep = prev.subset(np.flatnonzero(np.isin(prev.s, m_s[old])))
            order = np.argsort(np.concatenate([keep.s, fresh.s]), kind="stable")
            fine.mid = keep.join(fresh, order) if fresh.s.size else keep
    dev = None
    for _ in range(MAX_LEVELS):
        x_est, u_est = _motion_sizes(task, fine)
        dev = deviations(fine.p, fine.mid, fine.brk)
        bad = unresolved(fine.p, fine.mid, fine.H, fine.brk, x_est, u_est, task.S, dev)
        if not bad.any() or fine.added >= MAX_ADDED * n_base:
            break
        _split_and_probe(task, fine, bad)
        dev = None                      # the grid changed
    fine.dev = deviations(fine.p, fine.mid, fine.brk) if dev is None else dev
    fine.capfac = _chord_caps(fine)


def _chord_caps(fine: _Fine) -> np.ndarray:
    """Factors (<= 1) on the speed cap at the grid points so that a motion along the cap
    with a constant path acceleration per segment (a chord of ``sd²``) keeps every speed
    row within its limit inside the segment too: what a speed-limited stretch of the
    solution does, so the first solve usually verifies."""
    p = fine.p
    f = np.ones(fine.s.size)
    if p.w.shape[1] == 0:
        return f
    assert fine.mid is not None
    x = p.vcap
    ok = (x[:-1] < 0.5 * BIG) & (x[1:] < 0.5 * BIG) & ~fine.brk
    if not ok.any():
        return f
    xs = np.where(np.concatenate([ok, [False]]) | np.concatenate([[False], ok]), x, 0.0)
    u = np.diff(xs) / (2 * fine.H)
    ratio, _, _ = speed_ratios(fine.mid, p, xs, u, u, fine.H, with_err=False)
    r = np.where(ok, ratio.max(axis=1), 1.0)
    seg = np.where(r > 1.0, (1.0 - 1e-9) / r**2, 1.0)
    f[:-1] = np.minimum(f[:-1], seg)
    f[1:] = np.minimum(f[1:], seg)
    return f


def _refine_around(task: _Task, fine: _Fine, index: int) -> bool:
    """Split the segments within :data:`_LOCAL_HALF` of grid point ``index`` (probing
    the halves); False when they are already shorter than :data:`_LOCAL_MIN` of the
    path's length (the failure is real)."""
    lo_, hi_ = max(0, index - _LOCAL_HALF), min(fine.H.size, index + _LOCAL_HALF)
    which = np.zeros(fine.H.size, dtype=bool)
    which[lo_:hi_] = fine.H[lo_:hi_] > _LOCAL_MIN * float(task.path.length)
    which &= ~fine.brk
    if not which.any():
        return False
    _split_and_probe(task, fine, which)
    assert fine.mid is not None          # set by _probe_and_resolve
    fine.dev = deviations(fine.p, fine.mid, fine.brk)
    fine.capfac = np.ones(fine.s.size)
    return True


def _split_and_probe(task: _Task, fine: _Fine, which: np.ndarray) -> None:
    """Split segments ``which`` at their (probed) middles and probe the new halves."""
    assert fine.mid is not None
    grid, brk = split(fine.p, fine.mid, fine.brk, which)
    s_new = grid.s
    m_new = midpoints(s_new)
    old = np.isin(m_new, fine.mid.s)
    fresh = task.cset.evaluate(m_new[~old])
    keep = fine.mid.subset(np.flatnonzero(np.isin(fine.mid.s, m_new[old])))
    order = np.argsort(np.concatenate([keep.s, fresh.s]), kind="stable")
    fine.mid = keep.join(fresh, order)
    fine.added += int(np.count_nonzero(which))
    fine.s, fine.H, fine.brk, fine.p = s_new, np.diff(s_new), brk, grid
    fine.cst = const_segments(grid.a, grid.azero) & ~brk


def _motion_sizes(task: _Task, fine: _Fine) -> tuple[np.ndarray, np.ndarray]:
    """Rough sizes of ``sd²`` (N+1,) and ``|sdd|`` (N,) on the fine grid: from the coarse
    solution, else the velocity limit curve and the largest acceleration at rest."""
    p = fine.p
    if fine.coarse is not None:
        sc, xc, _ = fine.coarse
        x = np.interp(fine.s, sc, xc)
        u = np.full(fine.H.size, float(np.max(np.abs(np.diff(xc) / (2 * np.diff(sc))))))
        return x, u
    x = np.minimum(mvc_kernel(p.a, p.b, p.v, p.U0, p.L0, task.S, p.vcap, p.azero, TOL), p.vcap)
    with np.errstate(divide="ignore", invalid="ignore"):
        ub = np.max(np.where(np.abs(p.a) > 0, np.maximum(np.abs(np.where(np.isfinite(p.U0), p.U0, 0)),
                                                        np.abs(np.where(np.isfinite(p.L0), p.L0, 0)))
                             / np.abs(p.a), 0.0))
    return np.maximum(x, 0.0), np.full(fine.H.size, float(ub))


def _exact_speeds(task: _Task, fine: _Fine, sol: _Solution,
                  exact: ExactSpeeds) -> np.ndarray | None:
    """For the segments whose speed is within :data:`_SPEED_EXACT` of a limit and whose
    interpolated speed rows may be off by more than :data:`_SPEED_TRUST` (relative): the
    path's own speed rows at :data:`SPEED_THETAS` (kept across solves) and at this
    solution's estimated peak (in ``exact``). Returns the speed ratios of the solution
    with the path's own rows at the samples but without the peaks (for
    :func:`~preshape.timeopt._probe.check`), None without speed rows."""
    if fine.p.w.shape[1] == 0:
        return None
    assert fine.mid is not None
    exact.peak[:] = False
    ratio, theta, err = speed_ratios(fine.mid, fine.p, sol.x, sol.u0, sol.u1, fine.H, exact)
    near = (row_max(ratio) > 1.0 - _SPEED_EXACT) & ~fine.brk & (err > _SPEED_TRUST)
    new = np.flatnonzero(near & ~exact.have)
    pre = None
    if new.size:
        # the samples, and in the same evaluation of the path the first bracket of the peak
        # search around the interpolated peak (used when the samples confirm that peak)
        th = np.asarray(SPEED_THETAS)
        t_est = theta[new]
        br = np.stack([t_est, np.maximum(t_est - _PEAK_D0, 0.0), np.minimum(t_est + _PEAK_D0, 1.0)],
                      axis=1)
        at = np.concatenate([np.broadcast_to(th, (new.size, th.size)), br], axis=1)
        si = (fine.s[new][:, None] + at * fine.H[new][:, None]).ravel()
        w_all = task.cset.speeds(si).reshape(new.size, at.shape[1], -1)
        exact.w[new] = w_all[:, :th.size]
        exact.have[new] = True
        pre = (new, br, w_all[:, th.size:])
    near |= exact.have & (row_max(ratio) > 1.0 - _SPEED_EXACT)
    if new.size:
        # the ratios and peaks of those segments move with the path's own values (the
        # others are unchanged: each segment is computed alone)
        r_new, t_new, _ = speed_ratios(fine.mid, fine.p, sol.x, sol.u0, sol.u1, fine.H, exact,
                                       segments=new, with_err=False)
        ratio[new] = r_new[new]
        theta[new] = t_new[new]
    if not near.any():
        return ratio
    idx = np.flatnonzero(near)
    th, w = _refined_peaks(task, fine, sol, idx, theta[idx], pre)
    exact.w_peak[idx] = w
    exact.theta[idx] = th
    exact.peak[idx] = True
    return ratio


def _refined_peaks(task: _Task, fine: _Fine, sol: _Solution, idx: np.ndarray,
                   theta: np.ndarray, pre: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Where the largest speed ratio of segments ``idx`` peaks, to about 1e-9: from the
    estimate ``theta`` (fractions of the segments), :data:`_PEAK_ROUNDS` vertices of the
    parabola through the path's own speed rows at a centre and the centre ``± d`` (``d``
    from :data:`_PEAK_D0` of the segment, halved each round; the first centre is
    ``theta``, the next the last vertex), the three points of a round in one evaluation
    of the path, the last vertex in one more. ``pre = (segments, brackets, w)``: first
    brackets (n, 3) already evaluated (speed rows (n, 3, k)), around an earlier estimate
    of the peak; a segment of ``idx`` among them starts from its bracket when that
    estimate is within ``d / 4`` of ``theta``. Returns the best point found per segment
    and its speed rows, shapes (n,) and (n, k)."""
    H, s0, vmax = fine.H[idx], fine.s[idx], fine.p.vmax
    n = idx.size
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.isfinite(vmax) & (vmax > 0), 1.0 / vmax, 0.0)
    x0, u0 = sol.x[idx], sol.u0[idx]
    kap = (sol.u1[idx] - u0) / H
    best_th = theta.copy()
    best_w = np.zeros((n, vmax.size))
    best_r = np.full(n, -np.inf)
    row = np.full(n, -1, dtype=np.int64)
    centre = theta.copy()
    d = _PEAK_D0
    for k in range(_PEAK_ROUNDS + 1):
        last = k == _PEAK_ROUNDS
        th = (centre[:, None] if last else
              np.stack([centre, np.maximum(centre - d, 0.0), np.minimum(centre + d, 1.0)],
                       axis=1))
        todo = None
        w = None
        if k == 0 and pre is not None:
            seg, br, wb = pre
            j = np.minimum(np.searchsorted(seg, idx), seg.size - 1)
            use = (seg[j] == idx) & (np.abs(br[j, 0] - theta) <= 0.25 * d)
            if use.all():
                centre, th, w = br[j, 0].copy(), br[j], wb[j]
            elif use.any():
                centre[use] = br[j[use], 0]
                th[use] = br[j[use]]
                w = np.empty((n, th.shape[1], vmax.size))
                w[use] = wb[j[use]]
                todo = ~use
        if w is None:
            w = task.cset.speeds((s0[:, None] + th * H[:, None]).ravel()).reshape(n, th.shape[1], -1)
        elif todo is not None:
            w[todo] = task.cset.speeds((s0[todo][:, None] + th[todo] * H[todo][:, None]).ravel()
                                       ).reshape(int(np.count_nonzero(todo)), th.shape[1], -1)
        peak_round_kernel(np.ascontiguousarray(th), np.ascontiguousarray(w), x0, u0, kap, H, inv,
                          centre, best_th, best_w, best_r, row, d, last)
        d *= 0.5
    return best_th, best_w


def _verify_probes(task: _Task, fine: _Fine, sol: _Solution) -> _Solution:
    """Step 6: the exact rows at the segments' middles on the solution's own motion.

    Where one exceeds its bound, the margins at that segment's ends grow by its excess
    (times :data:`_VERIFY_SAFETY`), and a speed row's cap by its ratio; solved again until
    the check holds. A solution that cannot be verified is an error, never returned."""
    S = task.S
    assert fine.mid is not None          # set by _probe_and_resolve
    exact = ExactSpeeds(fine.H.size, fine.p.w.shape[1])   # the path's own speeds, near limits
    for _ in range(_VERIFY_ITER):
        ratio = _exact_speeds(task, fine, sol, exact)
        up, dn, speed = check(fine.mid, fine.p, sol.x, sol.u0, sol.u1, fine.H, fine.brk, S,
                              exact, ratio)
        bad = (up > _VERIFY_TOL * S) | (dn > _VERIFY_TOL * S)
        fast = speed > 1.0 + 1e-9
        if not bad.any() and not fast.any():
            return sol
        add = np.where(bad, _VERIFY_SAFETY * np.maximum(up, dn) + _VERIFY_ABS * S, 0.0)
        pts = np.zeros_like(sol.margin)
        pts[:-1] = add
        pts[1:] = np.maximum(pts[1:], add)
        sol.margin = np.maximum(sol.margin, pts)
        if fast.any():
            # a speed limit exceeded inside a segment: its path speed bulges between its
            # ends (a constant acceleration makes sd² linear there) or the limited
            # quantity peaks inside (the caps at its ends come down by the ratio)
            seg = fast.any(axis=1)
            bulge = seg & (sol.u0 > 0) & (sol.u1 < 0)   # sd² peaks inside the segment
            fine.cst |= bulge & ~fine.brk
            f = np.where(seg, np.min(1.0 / speed**2, axis=1) * (1.0 - 1e-6), 1.0)
            assert fine.capfac is not None
            # the cap at both ends comes below the solution's own sd² there by the ratio
            with np.errstate(divide="ignore", invalid="ignore"):
                to = np.where(fine.p.vcap > 0, sol.x / fine.p.vcap, 1.0)
            fine.capfac[:-1] = np.where(seg, np.minimum(fine.capfac[:-1], to[:-1] * f),
                                        fine.capfac[:-1])
            fine.capfac[1:] = np.where(seg, np.minimum(fine.capfac[1:], to[1:] * f),
                                       fine.capfac[1:])
        tk = time.perf_counter()
        sol.x, sol.u0, sol.u1, bound, nbis = _one_solve(task, fine, sol.margin)
        sol.t_kernel += time.perf_counter() - tk
        sol.bound = bound
        sol.solves += 1
        sol.probe_solves += 1
        sol.bisections += nbis
        # the in-segment bound of the new solution may need a wider margin too
        sol.margin = np.maximum(sol.margin, np.where(bound > sol.margin, _SAFETY * bound, 0.0))
    ratio = _exact_speeds(task, fine, sol, exact)
    up, dn, speed = check(fine.mid, fine.p, sol.x, sol.u0, sol.u1, fine.H, fine.brk, S, exact,
                          ratio)
    if (up > _VERIFY_TOL * S).any() or (dn > _VERIFY_TOL * S).any() or (speed > 1.0 + 1e-9).any():
        raise InfeasibleError(
            f"the time-optimal solution could not be verified within the limits after "
            f"{_VERIFY_ITER} solves (largest excess {float(np.max(np.maximum(up, dn) / S)):.3g} "
            "of a limit at a segment's middle); use a finer n_grid")
    return sol


def _result(task: _Task, fine: _Fine, sol: _Solution, grid: str, elapsed: float) -> TimeOptimalResult:
    """Step 5: segment durations (closed form) and the result with its statistics."""
    path, s, brk = task.path, fine.s, fine.brk
    sd = np.sqrt(np.maximum(sol.x, 0.0))
    ssum = sd[:-1] + sd[1:]
    T = segment_times(sol.x, sol.u0, sol.u1, fine.H)
    for bad in (ssum <= 0, T < 0):
        if bad.any():
            i = int(np.argmax(bad))
            raise InfeasibleError(f"path cannot be traversed: path speed drops to zero between "
                                  f"{where(path, s[i])} and s = {s[i + 1]:.4g}")
    t = np.concatenate([[0.0], np.cumsum(T)])
    torque = next((c for c in task.cset.constraints if isinstance(c, JointTorqueLimit)), None)
    speed = next((c for c in task.cset.constraints if isinstance(c, JointVelocityLimit)), None)
    n = task.robot.n_joints
    tmin, tmax = torque.limits(task.robot) if torque is not None else (np.full(n, -np.inf),
                                                                       np.full(n, np.inf))
    vmax = speed.limits(task.robot) if speed is not None else np.full(n, np.inf)
    stats = {
        "solves": sol.solves,
        "grid": grid if fine.coarse is not None else "uniform",
        "bisections": int(sol.bisections),
        "margin_rel": float(np.max(sol.margin / task.S)),
        "solve_time_s": elapsed,
        "kernel_time_s": sol.t_kernel,
        "method": "reachability (path acceleration linear per segment, exact non-convex "
                  "1-D steps)",
        "segments_const_accel": int(np.count_nonzero(fine.cst)),
        "refine_solves": int(sol.refined),
        "probe_solves": int(sol.probe_solves),
        "points_added": int(fine.added),
        "constraints": [type(c).__name__ for c in task.cset.constraints],
    }
    return TimeOptimalResult(s=s, sd=sd, sdd=sol.u0, t=t, duration=float(t[-1]), robot=task.robot,
                             path=path, tau_min=tmin, tau_max=tmax, qd_max=vmax,
                             friction=bool(task.cset.friction), stats=stats, sdd_end=sol.u1,
                             break_segments=brk if brk.any() else None,
                             constraints=task.cset.constraints)
