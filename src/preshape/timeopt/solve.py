"""Time-optimal parameterization along a path, with exact nominal torques.

Problem (Shiller & Chang 1995, sec. 1 and 5.2; Shiller & Lu 1992, Bobrow 1985): given a joint path ``q(s)``,
``s`` in ``[0, length]``, find the path speed ``sd(s) >= 0`` of minimum duration such that
for every joint ``j``::

    tau_min_j <= a_j(s) sdd + b_j(s) sd² + c_j(s) + Fc_j sign(q'_j) + Fv_j q'_j sd <= tau_max_j
    |q'_j(s)| sd <= qd_max_j

with ``a = M q'``, ``b = M q'' + h(q, q')`` (``h`` is quadratic in ``qd``), ``c = g(q)``.
The viscous term is linear in ``sd = sqrt(x)``, ``x = sd²``: the feasible set in
``(x, sdd)`` is not convex, which toppra's LP formulation cannot represent. The limits
are constraint objects (:mod:`preshape.timeopt.constraints`): every second-order one
(torque, joint acceleration, a user's :class:`~preshape.timeopt.constraints.SecondOrderConstraint`)
gives rows of the first form, every first-order one (joint speed, tool speed) rows
``w(s) sd <= vmax``; the kernels below see only rows.

The steps of :func:`solve`: (1) the grid, designed from a coarse solve; (1b) probes at
every segment's middle, splitting segments whose dynamics change faster than the grid;
(2) a first margin; (3) fine solves until the in-segment bound holds, refining the grid
locally where a solve fails; (4) a tightening solve; (5) on coarse grids a re-solve with
measured margins; (6) the check at the probes on the solution's own motion, solving again
until it holds. A solution that cannot be verified raises; it is never returned. (These steps are in
:mod:`preshape.timeopt._bangbang`; with a torque-rate or jerk limit :func:`solve` hands
over to :mod:`preshape.timeopt.smooth`, whose docstring gives its method.)

Method (reachability analysis, Pham & Pham 2018, with exact non-convex 1-D steps)
-------------------------------------------------------------------------------
* Grid ``s_0 = 0 < s_1 < ... < s_N = length`` (segment lengths ``h_i``, ``N = n_grid``).
  On each segment the path acceleration is *linear in s*, ``u0_i`` at its start and
  ``u1_i`` at its end, so ``x = sd²`` is quadratic in ``s`` and
  ``x_{i+1} = x_i + h_i (u0_i + u1_i)``. Both ends satisfy the constraints with their own
  acceleration, so on a saturated arc *both* ends of a segment are at the limit (with a
  constant acceleration, toppra's "Interpolation" scheme, only one end can be: the
  torque drifts along the segment, an ``O(h)`` loss of duration, 0.95e-3 on the DDA at
  N = 1000). Such ``u0, u1`` exist iff each end's interval of accelerations is not empty
  and ``(x_{i+1} - x_i)/h`` lies in the sum of the two intervals; among them the one
  closest to a constant acceleration is used. The torque just before and just after
  every grid point is within the limits (no spikes at switching points).
* Where a linear acceleration would swing from one limit to the other inside a segment,
  which needs a wide margin, the segment keeps a constant one (``u0 = u1``, the
  Interpolation scheme): within the coarse segments next to a switch of the coarse
  solution or to a point where it touches the velocity limit curve (where the interval
  of accelerations shrinks to a point), next to zero-inertia points, and, found after a
  solve, segments short of their margin whose acceleration swings or whose bound exceeds
  5e-3 of the limit. Their number is ``segments_const_accel`` in
  :meth:`TimeOptimalResult.to_dict`.
* Time along a segment: ``s'' = u0 + kappa (s - s_i)``, ``kappa = (u1 - u0)/h``, a
  linear ODE solved in closed form (Stumpff functions, no inversion of ``t(s)``); the
  segment durations solve ``s(T) = s_{i+1}`` (safeguarded Newton from the slower end).
  Sampling is exact, so the nominal torques ``a u + b x + c + friction`` are those of
  the sampled motion (to rounding).
* Backward pass: controllable sets ``K_i = [lo_i, hi_i]`` (speeds from which the end is
  reachable). Forward pass: from ``x_0 = sd_start²`` the largest ``x_{i+1}`` in
  ``K_{i+1}`` reachable from ``x_i``, which is the bang-bang solution. Each step is a 1-D
  problem in ``z = sqrt(x)`` whose constraints (per pair of joints: rows
  ``alpha x + beta y + gamma sqrt(x) + delta sqrt(y) + eps <= 0``) are quadratics in
  ``z``; the extreme feasible ``z`` is found exactly among the roots
  (:mod:`preshape.timeopt._reachability`), so the non-convexity due to viscous friction is
  handled exactly. At the tips of the velocity limit curve (a smaller ``x_{i+1}`` allows
  a larger ``x_i``) the largest ``x_i`` is found in closed form with the ``sqrt`` terms
  frozen (a few fixed-point steps, exact without viscous friction), confirmed by the
  exact test and taken 1e-9 (relative) inside; bisection is the fallback. ``K_i`` is
  represented as an interval.
* Discretization error bound (the margin). Between grid points the torque is
  ``a(s) u(s) + b(s) x(s) + c(s) + v(s) sqrt(x(s))``; its distance from the chord between
  the two (enforced) end values is at most
  ``e_a |u|_max + |Δa Δu|/4 + e_b (x_max + D) + |Δb Δx|/4 + |b|_max D + e_c
  + e_v (sd_max + D_r) + |Δv Δsd|/4 + |v|_max ((Δsd)²/(4 (sd_i + sd_{i+1})) + D_r)``,
  with ``D = |u1 - u0| h/4`` (the distance of the quadratic ``x`` from its chord),
  ``D_r = min(sqrt(D), D / sd_min)`` (its effect on ``sqrt(x)``), and
  ``e_f = h/4 (|Δf'_i| + |Δf'_{i+1}|)`` bounding the distance of ``f`` from its chord
  from the changes of its slope at the two ends of the segment (valid for a smooth
  ``f``, ``h² |f''|/2``, and for a kink anywhere in the segment, such as the knots of a
  workspace spline). On a smooth arc ``Δu = O(h)``, so the bound is ``O(h²)``; it is
  ``O(h)`` only at switches (where a segment keeps a constant acceleration) and at
  kinks. The limits at both ends are tightened by this margin, and a solution is
  accepted only when its own bound is within the margin used (else it is solved again
  with 1.2 times its bound). The first margin comes from a coarse solution on
  ``n_grid // 8`` segments (constant accelerations; 1.5 times its bound, widened over 4
  points), so one fine solve usually suffices (if that estimate makes the problem
  infeasible, it is solved again without one). Where the estimate exceeds 1.2 times the
  accepted solution's own bound by more than 1e-2 of the limit somewhere (e.g. 0.9 of
  the limit at a short blend, which cost 4.5 % of the duration), step 3 runs again from
  that tighter margin (3 solves at most), kept if it verifies (a margin within 1 % of
  what the solution needs costs about 1e-7 of the duration on the benchmark arms). The
  margin is ``margin_rel`` in :meth:`TimeOptimalResult.to_dict` (its maximum; it is
  large only at switches, near rest with viscous friction and at kinks).
* Resulting accuracy (relative duration error against the same solver on a 20x finer
  grid, margins included): DDA at N = 1000, 1.0e-4 without friction and 3.5e-4 with it
  (adaptive grid; 1.1e-5 and 3.3e-4 on a uniform grid), against 1.03e-3 and 1.20e-3 with
  a constant acceleration per segment. Order of convergence on the DDA (N = 1000 to 8000
  against 40000): 2.3 with its viscous friction alone (the rest segments are graded, see
  below), 1.5 with its Coulomb friction alone or both.
* A-posteriori refinement (coarse grids: when the largest margin exceeds 1e-2 of the
  limit). The bound's terms grow with h and it is loose there (at N = 100 it made the
  DDA 0.47 % slower than toppra on the same grid). The accepted solution's torque is
  evaluated at 8 interior points of every segment, exactly (the segment's own motion:
  ``x`` quadratic, ``sdd`` linear in ``s``; Coulomb left out, its sign changes being
  handled at the grid points), and its largest excess over and under the chord of the
  end values sets separate upper and lower margins per point: 1.5 times the excess plus
  1e-6 of the limit, never above the bound's margin. The problem is solved again with
  them and the solution kept only when its own measured excess is within them (else
  the margins are raised to its 1.5 times and it is solved again, 3 solves at most;
  without a verified one the bound's solution stays). DDA at N = 100: 1.1854 s against
  1.1921 s with the bound and toppra's 1.1865 s (toppra violating its limits by
  1.2e-3; this one by none at 1 and 10 kHz); ``refine_solves`` in
  :meth:`TimeOptimalResult.to_dict`.
* Grid: the default adaptive grid (``grid="adaptive"``) puts the points with density
  ``∝ sqrt(rho)``, ``rho = max_j |dtau_j/ds| / (|limit_j| sd)`` from the coarse solution,
  mixed with a uniform density: the torque drift that the constant-acceleration
  segments pay for and the linear ones follow only to second order.
* Coulomb friction: every sign change of ``q'_j`` (found by two secant steps on the path)
  becomes a grid point, where the row holds for both signs (``Problem.stop``); so the
  jump of the friction torque is at a grid point, never inside a segment. The first
  instant of a motion from rest has ``qd = 0`` (no Coulomb torque in the robot model):
  the start constraint also holds without it. The final instant of a motion to rest is
  sampled at rest (gravity torque only).
* Viscous friction near rest: its ``sqrt(x)`` term makes the first and last segments of
  a rest-to-rest motion lose ``O(h)``; they are graded (halved ``0.5 log2 N`` times), which
  restores second order.
* Spline knots (``path.knots``, where ``d³q/ds³`` jumps): the torque has a kink there
  that no in-segment estimate sees (it made a moving-end spline 2.7e-3 over its limit at
  N = 100); the nearest grid point moves onto every knot.
* Zero-inertia points (``a_j(s) = 0``) give constraints on ``x`` alone; they are handled
  by the same root-finding (no division by ``a_j``; next to them the segments keep a
  constant acceleration, which the unconstrained end would otherwise let swing).
* Curvature jumps (``path.breaks``, e.g. a Polyline's blend ends, where ``q''`` and so
  ``b`` jump): a segment of ``2e-7 · length`` is put across each break, its ends
  evaluated on either side; the in-segment margins are computed on each smooth stretch
  apart, and that segment gets none (the path acceleration jumps there, like the torque;
  samples inside it are taken at its nearer end; it is never held at a constant
  acceleration). Each smooth stretch gets at least 8 segments (a short blend gets
  evenly spaced points), which the chord bound needs. Without this, a segment straddling
  the jump needs a margin of the whole jump, beyond the limits on a tight blend. On
  random blended polylines (60 cases, a stress test): no violation at any grid size;
  N = 1000 within 0.30 % of N = 20000 (median 0.034 %), N = 3000 within 0.044 %.
* Probes (:mod:`preshape.timeopt._probe`): the rows are evaluated at every segment's
  middle as well. A middle far from what the neighbouring slopes predict (a feature of
  the path narrower than the grid, e.g. a near reversal) splits the segment there, and
  the halves are probed in turn (16 levels, 4N points at most); the measured distances
  of the middles from the chords enter the margin bound. After the solve the exact rows
  at the middles, on the solution's own motion, must hold to 1e-9 of the limit; where
  one does not, the margins at that segment's ends grow by 1.5 times its excess and the
  problem is solved again (8 times at most, then :class:`InfeasibleError` saying so).
* Speed limits between grid points: inside a segment ``sd²`` is the solution's exact
  quadratic and ``w`` the quintic through ``w`` and ``dw/ds`` at the ends and the middle
  (the quartic without the middle slope estimates its error); the largest ``w sd /
  vmax`` is found at 9 samples and refined by parabola steps. Where that interpolation
  may be off by more than 1e-10 within 1 % of a limit, the path's own rows are evaluated
  there (7 points and the refined peak). The caps at the grid points are lowered before
  the first solve so that a chord of the cap curve stays within the limits, and again by
  any excess the check finds.
* Infeasibility: a solve that fails at a grid point refines the grid around it (the 6
  nearest segments halved, 24 times at most, never below 1e-6 of the length); only where
  the grid is already that fine is :class:`InfeasibleError` raised, naming the joint, the
  torque needed, its limit and the point (:mod:`preshape.timeopt._messages`). On the
  hard-path suite of ``benchmarks/hard_paths.py`` (63 seeded feasible cases at N = 50,
  100, 1000) no solve is falsely infeasible.
"""

from __future__ import annotations

from typing import cast

from numpy.typing import ArrayLike

from ..exceptions import InputError
from ..paths.base import JointPath
from ..robots.base import Robot
from ._bangbang import solve_bang_bang
from .constraints import Constraint
from .result import TimeOptimalResult
from .third_order import ThirdOrderConstraint

__all__ = ["solve"]


def solve(robot: Robot, path: JointPath, *, n_grid: int = 1000,
          constraints: list[Constraint | ThirdOrderConstraint] | None = None,
          tau_min: ArrayLike | None = None, tau_max: ArrayLike | None = None,
          qd_max: ArrayLike | None = None, qdd_max: ArrayLike | None = None,
          tool_speed: float | None = None, torque_rate: ArrayLike | None = None,
          jerk: ArrayLike | None = None, friction: bool = True, sd_start: float = 0.0,
          sd_end: float = 0.0, grid: str = "adaptive") -> TimeOptimalResult:
    """Minimum-time parameterization of ``path`` under the robot's limits.

    Parameters
    ----------
    robot : Robot
        Dynamics, friction and default limits.
    path : JointPath
        The path ``q(s)``, ``s`` in ``[0, path.length]``.
    n_grid : int
        Number of grid segments ``N`` (>= 2); the grid gets two more points per
        ``path.breaks`` entry (a ``2e-7 · length`` segment across each).
    constraints : list of Constraint or ThirdOrderConstraint, optional
        Limits (:mod:`preshape.timeopt.constraints`, :mod:`preshape.timeopt.third_order`).
        They are added to the limits the keywords below describe; one of the same class as
        a keyword's replaces it (e.g. a
        :class:`~preshape.timeopt.constraints.JointTorqueLimit` with a planning fraction).
    tau_min, tau_max : array_like, shape (n_joints,), optional
        Torque limits, N·m (default ``robot.limits``; ``tau_min`` defaults to
        ``-tau_max`` when only ``tau_max`` is given). ``inf`` = none. Shorthand of
        ``JointTorqueLimit(tau_min, tau_max)``.
    qd_max : array_like, shape (n_joints,), optional
        Joint speed limits, rad/s (default ``robot.limits.qd_max``); shorthand of
        ``JointVelocityLimit(qd_max)``.
    qdd_max : array_like, shape (n_joints,), optional
        Joint acceleration limits, rad/s² (default none); shorthand of
        ``JointAccelerationLimit(qdd_max)``.
    tool_speed : float, optional
        Limit of the tool point's linear speed, m/s (default none); shorthand of
        ``ToolSpeedLimit(tool_speed)``.
    torque_rate : float or array_like, shape (n_joints,), optional
        Joint torque-rate limits, N·m/s (default none); shorthand of
        ``JointTorqueRateLimit(torque_rate)``. With any third-order limit (this, ``jerk``
        or a :class:`~preshape.timeopt.third_order.ThirdOrderConstraint` in
        ``constraints``) the smooth solver of :mod:`preshape.timeopt.smooth` plans the
        motion (warm-started from the second-order optimum) and returns a
        :class:`~preshape.timeopt.smooth.SmoothResult`.
    jerk : float or array_like, shape (n_joints,), optional
        Joint jerk limits, rad/s³ (default none); shorthand of ``JointJerkLimit(jerk)``.
    friction : bool
        Include the robot's Coulomb + viscous friction.
    sd_start, sd_end : float
        Path speed at the ends (m/s for workspace paths); 0 = rest to rest.
    grid : {"adaptive", "uniform"}
        Placement of the ``n_grid + 1`` grid points: ``"adaptive"`` concentrates them
        where a coarse solution (on ``n_grid // 8`` segments) has the fastest torque
        drift (see the module docstring); ``"uniform"`` spaces them evenly in ``s`` (and
        takes the coarse solution on every 8th of them, so the path is evaluated once:
        faster, a little less accurate).

    Returns
    -------
    TimeOptimalResult

    Raises
    ------
    InputError
        Bad arguments.
    InfeasibleError
        No motion along the path satisfies the limits (the message names the joint and
        the point on the path).

    Examples
    --------
    >>> res = solve(robot, path, n_grid=1000)          # doctest: +SKIP
    >>> res = solve(robot, path, qdd_max=20.0,         # doctest: +SKIP
    ...             constraints=[JointTorqueLimit(fraction=0.9)])
    >>> traj = res.trajectory(1e-3)                   # doctest: +SKIP
    """
    given = list(constraints or ())
    if torque_rate is not None or jerk is not None or any(
            isinstance(c, ThirdOrderConstraint) for c in given):
        if grid != "adaptive":
            raise InputError(f"grid: {grid!r} is for the second-order solver; the smooth solver "
                             "(third-order limits) places its own grid")
        from .smooth import solve_smooth   # here: a second-order plan does not load it

        return solve_smooth(robot, path, n_grid=n_grid, constraints=given,
                            torque_rate=torque_rate, jerk=jerk, tau_min=tau_min,
                            tau_max=tau_max, qd_max=qd_max, qdd_max=qdd_max,
                            tool_speed=tool_speed, friction=friction, sd_start=sd_start,
                            sd_end=sd_end)
    # only Constraint objects are left (anything else is refused there, by its index)
    return solve_bang_bang(robot, path, n_grid=n_grid,
                           constraints=cast("list[Constraint]", given) or None,
                           tau_min=tau_min, tau_max=tau_max, qd_max=qd_max, qdd_max=qdd_max,
                           tool_speed=tool_speed, friction=friction, sd_start=sd_start,
                           sd_end=sd_end, grid=grid)
