"""Each constraint of :mod:`preshape.timeopt.constraints` against an analytic case, and
against toppra's constraint of the same kind where toppra has one."""

from __future__ import annotations

import numpy as np
import pytest

from preshape import timeopt
from preshape.exceptions import InputError
from preshape.paths import CartesianPath, JointSpline
from preshape.paths.curves import Line
from preshape.robots import Friction, JointLimits, PlanarArm
from preshape.timeopt.constraints import (JointAccelerationLimit, JointTorqueLimit,
                                          JointVelocityLimit, SecondOrderConstraint,
                                          ToolSpeedLimit)
from timeopt_helpers import Masses, PolyPath, toppra_duration

FREE = np.inf   # no torque limit: the constraint under test is the only one


def _line(length, direction):
    """A straight joint-space path of ``length`` along the unit ``direction``."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    return PolyPath(np.zeros(d.size), [d], length)


def _check_trajectory(res, *, qdd_max=None, qd_max=None, sdd_max=None, sd_max=None):
    """The 10 kHz samples keep every limit to 1e-6 of it."""
    tr = res.trajectory(1e-4)
    if qdd_max is not None:
        assert np.abs(tr.qdd).max() <= qdd_max * (1 + 1e-6)
    if qd_max is not None:
        assert np.abs(tr.qd).max() <= qd_max * (1 + 1e-6)
    _, sd, sdd = res.path_state(tr.t)
    if sdd_max is not None:
        assert np.abs(sdd).max() <= sdd_max * (1 + 1e-6)
    if sd_max is not None:
        assert sd.max() <= sd_max * (1 + 1e-6)


@pytest.mark.parametrize("length, direction, a", [(1.0, [1.0, 0.0], 4.0), (2.5, [0.6, -0.8], 10.0)])
def test_acceleration_limit_rest_to_rest(length, direction, a):
    """|qdd_j| <= a along a straight line: the path accelerates at a / max|d_j| half way
    and decelerates the other half, T = 2 sqrt(L max|d_j| / a)."""
    robot = Masses([1.0, 1.0], tau_max=FREE)
    path = _line(length, direction)
    d = np.abs(np.asarray(direction) / np.linalg.norm(direction)).max()
    exact = 2 * np.sqrt(length * d / a)
    res = timeopt.solve(robot, path, n_grid=400, qdd_max=a)
    assert res.duration == pytest.approx(exact, rel=1e-6)
    # the keyword is a shorthand of the constraint object
    obj = timeopt.solve(robot, path, n_grid=400, constraints=[JointAccelerationLimit(a)])
    assert obj.duration == res.duration
    _check_trajectory(res, qdd_max=a)
    assert {name for _, _, name in res.active_constraints()} <= {
        "acceleration joint 1 (max)", "acceleration joint 1 (min)",
        "acceleration joint 2 (max)", "acceleration joint 2 (min)"}


def _converges_to(solve_n, exact):
    """Durations at N = 200 and 1600 are never below ``exact`` (that would be a violated
    limit), within 3e-5 of it at 200, and 20x closer at 1600 (a switch inside a segment
    costs O(h²)); returns the N = 1600 result."""
    errs, res = [], None
    for n in (200, 1600):
        res = solve_n(n)
        errs.append(res.duration / exact - 1)
    assert min(errs) >= -1e-9 and errs[0] <= 3e-5 and errs[1] <= max(errs[0] / 20, 1e-9)
    return res


def test_acceleration_and_velocity_limits_trapezoid():
    """Acceleration a, speed v on one joint: the trapezoid T = L/v + v/a."""
    L, a, v = 2.0, 5.0, 1.5
    robot = Masses([1.0], tau_max=FREE)
    res = _converges_to(lambda n: timeopt.solve(robot, _line(L, [1.0]), n_grid=n, qdd_max=a,
                                                qd_max=v), L / v + v / a)
    _check_trajectory(res, qdd_max=a, qd_max=v)
    names = [name for _, _, name in res.active_constraints()]
    assert names[0].startswith("acceleration") and "speed joint 1" in names
    assert names[-1].startswith("acceleration")


def test_tool_speed_and_a_second_order_constraint_on_the_path_acceleration():
    """A planar arm along a straight tool line (s = arc length, tool speed = sd) with
    ``|sdd| <= A`` as a SecondOrderConstraint and the tool speed <= v: T = L/v + v/A."""
    robot = PlanarArm(0.5, 0.4, 0.6, 0.15, 0.08, 0.0, 0.0, friction=Friction.none(2),
                      limits=JointLimits.make(2, tau_max=FREE))
    p0, p1 = np.array([0.6, -0.2]), np.array([0.2, 0.5])
    path = CartesianPath(robot, Line(p0, p1), elbow=1)
    L, A, v = float(np.linalg.norm(p1 - p0)), 3.0, 0.5

    def sdd_row(samples):
        n = samples.n_points
        return np.ones((n, 1)), np.zeros((n, 1)), np.zeros((n, 1))

    res = timeopt.solve(robot, path, n_grid=600,
                        constraints=[ToolSpeedLimit(v),
                                     SecondOrderConstraint(sdd_row, -A, A, names=["path accel"])])
    assert res.duration == pytest.approx(L / v + v / A, rel=1e-6)
    _check_trajectory(res, sdd_max=A, sd_max=v)
    tr = res.trajectory(1e-4)
    speed = np.linalg.norm(np.einsum("nij,nj->ni", robot.jacobian(tr.q), tr.qd), axis=1)
    assert speed.max() <= v * (1 + 1e-6)
    assert "tool speed" in {name for _, _, name in res.active_constraints()}


def test_second_order_constraint_is_the_acceleration_limit_when_built_as_one():
    """Rows ``a = q'``, ``b = q''`` are the joint accelerations: the same plan as
    JointAccelerationLimit on a curved path."""
    robot = Masses([1.0, 2.0], tau_max=FREE)
    path = PolyPath([0.0, 0.0], [[1.0, -0.5], [-0.4, 0.8]], 1.2)
    qdd = np.array([3.0, 2.0])
    ref = timeopt.solve(robot, path, n_grid=300, qdd_max=qdd)

    def accel(samples):
        return samples.dq, samples.ddq, np.zeros_like(samples.dq)

    same = timeopt.solve(robot, path, n_grid=300,
                         constraints=[SecondOrderConstraint(accel, -qdd, qdd)])
    assert same.duration == pytest.approx(ref.duration, rel=1e-12)
    assert np.allclose(same.sd, ref.sd, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("lo, hi", [(-1.0, 3.0), (-4.0, 0.5)])
def test_asymmetric_torque_limits(lo, hi):
    """One inertia I over a distance L with torque in [lo, hi]: accelerate at hi/I, brake
    at -lo/I; the peak speed v satisfies v²/(2 a1) + v²/(2 a2) = L, T = v/a1 + v/a2."""
    inertia, L = 0.5, 1.2
    robot = Masses([inertia], tau_max=FREE)
    a1, a2 = hi / inertia, -lo / inertia
    v = np.sqrt(2 * L * a1 * a2 / (a1 + a2))
    res = _converges_to(lambda n: timeopt.solve(robot, _line(L, [1.0]), n_grid=n,
                                                constraints=[JointTorqueLimit(lo, hi)]),
                        v / a1 + v / a2)
    tr = res.trajectory(1e-4)
    moving = tr.t < res.duration
    assert tr.tau[moving, 0].max() <= hi * (1 + 1e-9)
    assert tr.tau[moving, 0].min() >= lo * (1 + 1e-9)
    assert np.allclose(res.tau_min, [lo]) and np.allclose(res.tau_max, [hi])


def test_planning_fraction_shrinks_asymmetric_limits_about_zero_or_their_middle():
    robot = Masses([1.0, 1.0], tau_max=FREE)
    lo, hi = JointTorqueLimit([-2.0, 1.0], [4.0, 3.0], fraction=0.5).limits(robot)
    # joint 1's range contains 0: both bounds halve; joint 2's does not: about its middle
    assert np.allclose(lo, [-1.0, 1.5]) and np.allclose(hi, [2.0, 2.5])
    with pytest.raises(InputError, match="fraction"):
        JointTorqueLimit(fraction=1.5)
    with pytest.raises(InputError, match="tau_min of joint 2"):
        JointTorqueLimit([-1.0, 5.0], [1.0, 2.0]).limits(robot)
    vmax = JointVelocityLimit([2.0, 4.0], fraction=0.75).limits(robot)
    assert np.allclose(vmax, [1.5, 3.0])


# -------------------------------------------------------------------- toppra
def test_acceleration_and_velocity_limits_agree_with_toppra():
    """toppra's JointAccelerationConstraint and JointVelocityConstraint on a joint spline:
    within 0.1 % of toppra converged on a 4x finer grid, not longer than toppra on ours."""
    pytest.importorskip("toppra")
    import toppra.constraint as tc

    robot = Masses([1.0, 1.0, 1.0], tau_max=FREE)
    path = JointSpline([[0.0, 0.0, 0.0], [0.8, -0.5, 0.3], [1.5, 0.2, -0.4], [2.0, 0.6, 0.1]])
    qdd, qd = np.array([4.0, 3.0, 5.0]), np.array([1.2, 0.9, 1.0])
    res = timeopt.solve(robot, path, n_grid=400, qdd_max=qdd, qd_max=qd)
    _check_trajectory(res)
    tr = res.trajectory(1e-4)
    assert (np.abs(tr.qdd) <= qdd * (1 + 1e-6)).all() and (np.abs(tr.qd) <= qd * (1 + 1e-6)).all()
    cons = [tc.JointAccelerationConstraint(np.c_[-qdd, qdd],
                                           discretization_scheme=tc.DiscretizationType.Interpolation),
            tc.JointVelocityConstraint(np.c_[-qd, qd])]
    t_same = toppra_duration(path, res.s, cons)[1]
    assert res.duration <= t_same * (1 + 1e-3)
    fine = np.interp(np.linspace(0, res.s.size - 1, 4 * (res.s.size - 1) + 1),
                     np.arange(res.s.size), res.s)
    assert res.duration == pytest.approx(toppra_duration(path, fine, cons)[1], rel=1e-3)


def _peak_round_reference(th, w, x0, u0, kap, H, inv, centre, best_th, best_w, best_r, row, d, last):
    """One round of the solver's speed-peak search in plain numpy (the arrays updated in place)."""
    n = th.shape[0]
    pick = np.arange(n)
    t = th * H[:, None]
    x = x0[:, None] + 2.0 * u0[:, None] * t + kap[:, None] * t * t
    r = w * np.sqrt(np.maximum(x, 0.0))[:, :, None] * inv
    rm = r.max(axis=2)
    c = np.argmax(np.where(np.isnan(rm), -np.inf, rm), axis=1)
    better = rm[pick, c] > best_r
    best_th[:] = np.where(better, th[pick, c], best_th)
    best_w[:] = np.where(better[:, None], w[pick, c], best_w)
    best_r[:] = np.where(better, rm[pick, c], best_r)
    if last:
        return
    first = row < 0
    row[first] = np.argmax(r[:, 0], axis=1)[first]
    f0, f1, f2 = r[pick, 1, row], r[pick, 0, row], r[pick, 2, row]
    a_, b_ = th[:, 1] - centre, th[:, 2] - centre
    with np.errstate(divide="ignore", invalid="ignore"):
        num = b_ * b_ * (f0 - f1) - a_ * a_ * (f2 - f1)
        den = 2.0 * (b_ * (f0 - f1) - a_ * (f2 - f1))
        off = np.where((den != 0) & np.isfinite(num / den), num / den, 0.0)
    centre[:] = np.minimum(np.maximum(centre + np.minimum(np.maximum(off, a_), b_), 0.0), 1.0)


@pytest.mark.parametrize("last", [False, True])
def test_peak_round_kernel_matches_numpy(last):
    """The compiled round of the speed-peak search gives exactly what the numpy statement
    of it gives, ties, rows without a limit, motions through zero and NaN rows included."""
    from preshape.timeopt._probe import peak_round_kernel

    rng = np.random.default_rng(7)
    n, c, k = 40, 1 if last else 3, 4
    centre = rng.uniform(0.0, 1.0, n)
    th = (centre[:, None] if last else
          np.stack([centre, np.maximum(centre - 0.1, 0.0), np.minimum(centre + 0.1, 1.0)], axis=1))
    w = rng.uniform(0.0, 2.0, (n, c, k))
    w[3] = 1.0                                  # ties between samples
    w[4] = 1.0                                  # ... and between rows 1 and 3 (same limit)
    w[4, :, 3] = 0.0
    w[5, c - 1, 2] = np.nan                     # a NaN row sample
    w[6, 0, 0] = np.nan
    x0 = rng.uniform(-0.1, 1.0, n)              # some motions below zero (clipped)
    u0, kap, H = rng.normal(size=n), rng.normal(size=n), rng.uniform(0.01, 0.1, n)
    inv = np.array([0.5, 0.0, 0.5, 2.0])        # the second row has no limit
    best_r = np.where(rng.uniform(size=n) < 0.3, rng.uniform(0.0, 2.0, n), -np.inf)
    best_th, best_w = rng.uniform(size=n), rng.uniform(size=(n, k))
    row = np.where(rng.uniform(size=n) < 0.5, -1, rng.integers(0, k, n)).astype(np.int64)
    row[3:5] = -1
    ours = [a.copy() for a in (centre, best_th, best_w, best_r, row)]
    ref = [a.copy() for a in (centre, best_th, best_w, best_r, row)]
    peak_round_kernel(th, w, x0, u0, kap, H, inv, *ours, 0.1, last)
    _peak_round_reference(th, w, x0, u0, kap, H, inv, *ref, 0.1, last)
    for a, b in zip(ours, ref, strict=True):
        np.testing.assert_array_equal(a, b)
