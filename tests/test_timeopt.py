"""Time-optimal parameterization: analytic cases, feasibility, optimality, toppra, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from preshape import presets, timeopt
from preshape.exceptions import InfeasibleError, InputError
from preshape.robots import Friction, JointLimits, PlanarArm
from preshape.robots.base import as_samples
from timeopt_helpers import Masses, PolyPath, toppra_duration


# ----------------------------------------------------------------- helpers
def arm(gravity=False, friction=None, tau=10.0, coords="relative"):
    G1, G2 = (15.0, 4.0) if gravity else (0.0, 0.0)
    return PlanarArm(0.5, 0.4, 0.6, 0.15, 0.08, G1, G2, coords=coords,
                     friction=friction or Friction.none(2),
                     limits=JointLimits.make(2, tau_max=tau))


PATH_A = ([0.1, 0.5], [[1.0, -0.8], [-0.3, 0.6], [0.05, -0.1]], 1.5)
PATH_B = ([0.1, 0.5], [[1.0, -0.8], [-1.2, 0.6], [0.3, -0.1]], 1.5)  # q1' changes sign


def random_path(rng, robot):
    q0 = rng.uniform(-1, 1, 2)
    C = rng.normal(0, 1, (3, 2)) * [[1.0], [0.6], [0.3]]
    return PolyPath(q0, C, rng.uniform(0.8, 1.6), robot)


def violation(res, traj):
    """Independent check: torques by inverse dynamics of the sampled motion."""
    tau = res.robot.inverse_dynamics(traj.q, traj.qd, traj.qdd, friction=res.friction)
    over = np.maximum(tau - res.tau_max, res.tau_min - tau) / np.abs(res.tau_max)
    return max(0.0, float(over.max()))


# ---------------------------------------------------------- analytic cases
@pytest.mark.parametrize("inertia, d, tau", [(0.5, 1.2, 2.0), (2.0, 0.3, 7.0)])
def test_single_rigid_joint_bang_bang(inertia, d, tau):
    robot = Masses([inertia], tau_max=tau)
    path = PolyPath([0.0], [[1.0]], d)
    exact = 2 * np.sqrt(d * inertia / tau)
    res = timeopt.solve(robot, path, n_grid=200, grid="uniform")
    assert res.duration == pytest.approx(exact, rel=1e-9)
    traj = res.trajectory(exact / 500)
    moving = traj.t < res.duration
    assert np.allclose(np.abs(traj.tau[moving, 0]), tau, rtol=1e-9)
    assert res.at_limit(traj, rtol=1e-9)[moving].all()
    # the adaptive grid need not have a point at the switch: within the discretization
    # the plotted samples (both ends of every segment) are exactly at the limit
    assert np.allclose(np.abs(res._segment_ends().tau[:, 0]), tau, rtol=1e-9)
    ada = timeopt.solve(robot, path, n_grid=200)
    assert exact * (1 - 1e-9) <= ada.duration <= exact * (1 + 1e-3)  # 1e-10: solver tolerance


def test_exact_nominal_torques_and_kinematics():
    robot = arm(gravity=True, tau=25.0, friction=Friction.make(2, coulomb=0.5, viscous=0.3))
    path = PolyPath(*PATH_B, robot)
    res = timeopt.solve(robot, path, n_grid=300)
    t = np.sort(np.random.default_rng(3).uniform(0, res.duration, 400))
    traj = res.sample(t)
    tau = robot.inverse_dynamics(traj.q, traj.qd, traj.qdd)
    assert np.allclose(traj.tau, tau, rtol=1e-10, atol=1e-9)
    # qd and qdd are the time derivatives of q (central differences as the reference)
    eps = 1e-6
    qp, qm = res.sample(t + eps).q, res.sample(t - eps).q
    assert np.allclose((qp - qm) / (2 * eps), traj.qd, atol=1e-6)
    qdp, qdm = res.sample(t + eps).qd, res.sample(t - eps).qd
    inside = np.min(np.abs(t[:, None] - res.t[None, :]), axis=1) > 2 * eps
    assert np.allclose(((qdp - qdm) / (2 * eps))[inside], traj.qdd[inside], atol=1e-4)
    # ends at rest, at the path's end points
    q_end = path.evaluate(np.array([path.length]))[0][0]
    last = res.sample([res.duration])
    assert np.allclose(last.q[0], q_end) and np.allclose(last.qd[0], 0.0)


def test_nominal_torques_reproduce_the_motion_in_forward_dynamics():
    # open loop: integrating the robot's forward dynamics under the nominal torques
    # (scipy solve_ivp, tight tolerances) follows the planned motion
    from scipy.integrate import solve_ivp

    robot = arm(gravity=True, tau=25.0, friction=Friction.make(2, coulomb=0.5, viscous=0.3))
    res = timeopt.solve(robot, PolyPath(*PATH_A, robot), n_grid=40)

    def rhs(t, y):
        tau = res.sample([t]).tau[0]
        return np.r_[y[2:], robot.forward_dynamics(y[:2], y[2:], tau)[0]]

    # segment by segment (the torques jump at the grid times), from the planned start
    y = np.r_[res.sample([0.0]).q[0], 0.0, 0.0]
    err_q = err_qd = 0.0
    for i in range(res.n_grid - 1):
        t0, t1 = res.t[i], res.t[i + 1]
        sol = solve_ivp(rhs, (t0 + 1e-12, t1 - 1e-12), y, rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
        plan = res.sample([t1 - 1e-12])
        err_q = max(err_q, np.abs(y[:2] - plan.q[0]).max())
        err_qd = max(err_qd, np.abs(y[2:] - plan.qd[0]).max())
    assert err_q < 1e-6 and err_qd < 1e-5


# -------------------------------------------------- feasibility, bang-bang
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("kind", ["plain", "gravity", "friction"])
def test_random_paths_feasible_at_1_and_10_khz(seed, kind):
    robot = {"plain": arm(), "gravity": arm(gravity=True, tau=30.0),
             "friction": arm(friction=Friction.make(2, coulomb=1.0, viscous=0.4))}[kind]
    path = random_path(np.random.default_rng(seed), robot)
    res = timeopt.solve(robot, path, n_grid=400)
    for dt in (1e-3, 1e-4):
        traj = res.trajectory(dt)
        assert violation(res, traj) <= 1e-6
    assert res.max_violation(1e-3) <= 1e-6
    # bang-bang: some joint at its limit nearly everywhere (the rest: switching
    # segments, where the torque crosses from one limit to the other)
    traj = res.trajectory(1e-4)
    assert res.at_limit(traj, rtol=2e-2).mean() >= 0.95
    # the path speed never exceeds the velocity limit curve
    assert np.all(res.sd <= res.velocity_limit_curve(res.s) * (1 + 1e-9) + 1e-12)


def test_no_spikes_at_switching_points():
    robot = arm(gravity=True, tau=25.0)
    res = timeopt.solve(robot, PolyPath(*PATH_B, robot), n_grid=500)
    # around every grid time (where the acceleration switches) sample densely
    t = np.clip((res.t[:, None] + np.array([-1e-7, 0.0, 1e-7])).ravel(), 0, res.duration)
    traj = res.sample(np.unique(t))
    assert violation(res, traj) <= 1e-6


def test_velocity_limits():
    robot = arm()
    path = PolyPath(*PATH_A, robot)
    free = timeopt.solve(robot, path, n_grid=400)
    qd_free = np.abs(free.trajectory(1e-4).qd).max(axis=0)
    qd_max = 0.6 * qd_free
    res = timeopt.solve(robot, path, n_grid=400, qd_max=qd_max)
    assert res.duration > free.duration
    qd = np.abs(res.trajectory(1e-4).qd).max(axis=0)
    assert np.all(qd <= qd_max * (1 + 1e-3))
    assert np.any(qd >= qd_max * (1 - 1e-2))
    assert res.max_violation(1e-4) <= 1e-6


def test_nonzero_boundary_speeds():
    robot = arm()
    path = PolyPath(*PATH_A, robot)
    res = timeopt.solve(robot, path, n_grid=400, sd_start=0.5, sd_end=0.8)
    assert res.sd[0] == pytest.approx(0.5) and res.sd[-1] == pytest.approx(0.8)
    rest = timeopt.solve(robot, path, n_grid=400)
    assert res.duration < rest.duration
    assert res.max_violation(1e-4) <= 1e-6


# ----------------------------------------------------------------- optimality
@pytest.mark.parametrize("kind, which", [("plain", PATH_A), ("gravity", PATH_A),
                                         ("friction", PATH_A), ("plain", PATH_B),
                                         ("friction", PATH_B)])
def test_converged_against_20x_finer_grid(kind, which):
    robot = {"plain": arm(), "gravity": arm(gravity=True, tau=25.0),
             "friction": arm(friction=Friction.make(2, coulomb=1.0, viscous=0.4))}[kind]
    path = PolyPath(*which, robot)
    fine = timeopt.solve(robot, path, n_grid=20000).duration
    d1000 = timeopt.solve(robot, path, n_grid=1000).duration
    d2000 = timeopt.solve(robot, path, n_grid=2000).duration
    # the fine grid is faster (less discretization loss), the N=1000 one within 0.1 %
    assert fine <= d2000 <= d1000 <= fine * (1 + 1e-3)


def test_zero_inertia_point_and_coulomb_sign_change():
    # joint 1 reverses at s = 0.5 (q1' = 0: a_1 = I1 q1' = 0, a zero-inertia point, and
    # its Coulomb friction changes sign); joint 2 moves on
    robot = Masses([0.4, 0.2], friction=Friction.make(2, coulomb=0.2, viscous=0.1),
                   tau_max=[2.0, 1.0])
    path = PolyPath([0.0, 0.0], [[1.0, 0.5], [-1.0, 0.0]], 1.0)
    _, dq, _ = path.evaluate(np.array([0.5]))
    assert dq[0, 0] == 0.0
    res = timeopt.solve(robot, path, n_grid=500)
    assert res.max_violation(1e-4) <= 1e-6
    fine = timeopt.solve(robot, path, n_grid=10000)
    assert fine.duration <= res.duration <= fine.duration * (1 + 2e-3)
    # the velocity limit curve is finite at the zero-inertia point (b_1 x <= limit)
    assert np.isfinite(res.velocity_limit_curve(np.array([0.5]))[0])


def test_tiny_path_derivatives():
    # a path that almost stands still in joint space for a stretch: speed is limited
    # only by the other stretches
    robot = arm()
    path = PolyPath([0.2, 0.4], [[0.0, 0.0], [0.0, 0.0], [1e-3, -2e-3]], 1.0, robot)
    res = timeopt.solve(robot, path, n_grid=300)
    assert np.isfinite(res.duration) and res.duration > 0
    assert res.max_violation(1e-4) <= 1e-6


def test_near_infeasible_gravity():
    # torque limit barely above the largest gravity torque along the path: slow but feasible
    robot = arm(gravity=True, tau=[19.5, 5.0])
    path = PolyPath([0.0, 0.0], [[0.3, 0.2]], 1.0, robot)
    g = robot.gravity(path.evaluate(np.linspace(0, 1, 200))[0])
    assert np.abs(g[:, 0]).max() < 19.5 and np.abs(g[:, 0]).max() > 18.0
    res = timeopt.solve(robot, path, n_grid=400)
    assert res.max_violation(1e-4) <= 1e-6


# ---------------------------------------------------------------- toppra
def toppra_on(robot, path, grid):
    """toppra (Interpolation, ParametrizeConstAccel, seidel) on ``grid``: ``(sd, duration)``."""
    pytest.importorskip("toppra")
    import toppra.constraint as tc

    def inv_dyn(q, v, a):
        return robot.inverse_dynamics(np.atleast_2d(q), np.atleast_2d(v), np.atleast_2d(a),
                                      friction=False)[0]

    lim = np.c_[robot.limits.tau_min, robot.limits.tau_max]
    cons = tc.JointTorqueConstraint(inv_dyn, lim, np.zeros(robot.n_joints),
                                    discretization_scheme=tc.DiscretizationType.Interpolation)
    return toppra_duration(path, grid, [cons])


@pytest.mark.parametrize("which", ["A", "B", "gravity"])
def test_agrees_with_toppra_on_the_same_grid(which):
    pytest.importorskip("toppra")
    robot = arm(gravity=(which == "gravity"), tau=25.0 if which == "gravity" else 10.0)
    path = PolyPath(*(PATH_B if which != "A" else PATH_A), robot)
    res = timeopt.solve(robot, path, n_grid=500, friction=False)

    # on the same grid: not longer than toppra (whose constant acceleration per segment
    # loses O(h); ours varies linearly inside a segment)
    _, t_same = toppra_on(robot, path, res.s)
    assert res.duration <= t_same * (1 + 1e-3)
    # against toppra converged on a 4x finer grid: within 0.1 %, also the speed profile
    fine = np.interp(np.linspace(0, res.s.size - 1, 4 * (res.s.size - 1) + 1),
                     np.arange(res.s.size), res.s)
    sd_fine, t_fine = toppra_on(robot, path, fine)
    assert res.duration == pytest.approx(t_fine, rel=1e-3)
    assert np.allclose(res.sd, sd_fine[::4], rtol=5e-3, atol=1e-3)


# ----------------------------------------------------------------- errors
def test_gravity_above_limit_at_rest_is_infeasible():
    robot = arm(gravity=True, tau=[10.0, 10.0])  # joint 1 needs up to 19 N·m
    path = PolyPath([0.0, 0.0], [[0.2, 0.1]], 0.5, robot)
    with pytest.raises(InfeasibleError, match=r"joint 1 needs 1\d(\.\d+)? N·m to hold still at "
                                              r"s = 0 \(tool point .*\) m\), beyond its limit "
                                              r"10 N·m"):
        timeopt.solve(robot, path, n_grid=100)


def test_interior_stretch_too_steep_is_infeasible():
    # the ends can hold still, but in the middle a gravity bump needs far more than the
    # limit, more than any momentum gained before it can carry the joint over

    class Bump(Masses):
        def gravity(self, q):
            q = as_samples("q", q, 2)
            return np.c_[30.0 * np.exp(-((q[:, 0] - 0.5) / 0.05) ** 2), np.zeros(q.shape[0])]

    robot = Bump([1.0, 1.0], tau_max=[1.0, 1.0])
    path = PolyPath([0.0, 0.0], [[1.0, 0.0]], 1.0)
    with pytest.raises(InfeasibleError, match=r"cannot be traversed: joint 1 needs [\d.]+ N·m to "
                                              r"hold still at s = 0\.[45]\d*, beyond its limit "
                                              r"1 N·m"):
        timeopt.solve(robot, path, n_grid=200)


def test_start_speed_too_high_is_infeasible():
    robot = arm()
    path = PolyPath(*PATH_A, robot)
    with pytest.raises(InfeasibleError, match="sd_start"):
        timeopt.solve(robot, path, n_grid=200, sd_start=50.0)


@pytest.mark.parametrize("kw, field", [
    ({"n_grid": 1}, "n_grid"), ({"n_grid": 10.5}, "n_grid"), ({"n_grid": True}, "n_grid"),
    ({"sd_start": -1.0}, "sd_start"), ({"sd_end": np.nan}, "sd_end"),
    ({"tau_max": [10.0, -1.0]}, "tau_max"), ({"tau_max": [1.0, 2.0, 3.0]}, "tau_max"),
    ({"tau_min": [20.0, -1.0]}, "tau_min"), ({"qd_max": [0.0, 1.0]}, "qd_max"),
    ({"grid": "random"}, "grid"),
])
def test_bad_arguments(kw, field):
    robot = arm()
    with pytest.raises(InputError, match=field):
        timeopt.solve(robot, PolyPath(*PATH_A, robot), **kw)


def test_bad_robot_and_path():
    robot = arm()
    with pytest.raises(InputError, match="robot"):
        timeopt.solve("arm", PolyPath(*PATH_A, robot))
    with pytest.raises(InputError, match="path"):
        timeopt.solve(robot, PolyPath([0.0], [[1.0]], 1.0))
    with pytest.raises(InputError, match="path"):
        timeopt.solve(robot, object())
    res = timeopt.solve(robot, PolyPath(*PATH_A, robot), n_grid=50)
    with pytest.raises(InputError, match="dt"):
        res.trajectory(0.0)


# ------------------------------------------------------- summary and plot
def test_to_dict_and_plot(tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    robot = arm(gravity=True, tau=25.0)
    res = timeopt.solve(robot, PolyPath(*PATH_A, robot), n_grid=200)
    d = json.loads(json.dumps(res.to_dict()))
    assert d["n_grid"] == 200 and d["duration"] == pytest.approx(res.duration)
    assert d["solves"] >= 1 and d["margin_rel"] >= 0
    # segments kept at a constant acceleration: counted, and exactly those with u0 = u1
    assert 0 <= d["segments_const_accel"] < res.n_grid
    assert d["segments_const_accel"] <= np.count_nonzero(res.sdd == res.sdd_end)
    assert d["representation"] == "path acceleration linear in s per segment"
    fig = res.plot()
    assert len(fig.axes) == 4
    assert fig.axes[0].get_ylabel() == "path speed ṡ [1/s]"  # a plain joint path
    assert fig.axes[3].get_ylabel() == "torque [N·m]"
    # the active-constraint panel: one labelled row per constraint active somewhere, one
    # bar per stretch
    stretches = res.active_constraints()
    labels = [tick.get_text() for tick in fig.axes[1].get_yticklabels()]
    assert labels == list(dict.fromkeys(name for _, _, name in stretches)) and labels
    assert len(fig.axes[1].patches) == len(stretches)
    # the torque panel shows the nominal torques at both ends of every segment
    ends = res._segment_ends()
    assert ends.t.size == 2 * res.n_grid and np.all(np.diff(ends.t) >= 0)
    line = fig.axes[3].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), ends.tau[:, 0])
    fig.savefig(tmp_path / "plan.png")
    assert (tmp_path / "plan.png").stat().st_size > 0


def test_dda_preset_is_feasible_at_1_and_10_khz():
    robot = presets.dda(friction=True)
    res = timeopt.solve(robot, presets.dda_path(robot), n_grid=1000)
    assert res.max_violation(1e-3) <= 1e-6
    assert res.max_violation(1e-4) <= 1e-6
    traj = res.trajectory(1e-3)
    assert np.linalg.norm(robot.tool_velocity(traj.q, traj.qd), axis=1).max() > 0.5


def test_dda_converged_at_1000_points():
    # the target: within 0.1 % of the same solver on a 20x finer grid, N = 1000
    for friction in (False, True):
        robot = presets.dda(friction=friction)
        path = presets.dda_path(robot)
        fine = timeopt.solve(robot, path, n_grid=20000).duration
        d1000 = timeopt.solve(robot, path, n_grid=1000).duration
        d2000 = timeopt.solve(robot, path, n_grid=2000).duration
        assert fine <= d1000 <= fine * (1 + 1e-3)
        assert fine <= d2000 <= fine * (1 + 1e-3)


def test_segment_representation_against_quadrature():
    # on each segment sdd is linear in s (sdd -> sdd_end), x = sd² quadratic in s; the
    # segment durations are the integral of ds / sd (scipy quad as the reference)
    integrate = pytest.importorskip("scipy.integrate")
    robot = arm(gravity=True, tau=25.0)
    res = timeopt.solve(robot, PolyPath(*PATH_B, robot), n_grid=200)
    assert res.sdd_end is not None and res.sdd_end.shape == res.sdd.shape
    H = np.diff(res.s)
    x = res.sd**2
    for i in range(1, res.n_grid - 1, 17):
        u0, u1, h = res.sdd[i], res.sdd_end[i], H[i]
        assert x[i + 1] == pytest.approx(x[i] + h * (u0 + u1), rel=1e-9, abs=1e-12)
        def inv_speed(g, x0=x[i], u0=u0, u1=u1, h=h):
            return 1 / np.sqrt(x0 + 2 * u0 * g + (u1 - u0) * g**2 / h)

        T, _ = integrate.quad(inv_speed, 0.0, h, epsabs=0, epsrel=1e-12)
        assert res.t[i + 1] - res.t[i] == pytest.approx(T, rel=1e-8)
        tt = np.linspace(res.t[i], res.t[i + 1], 7)[1:-1]
        s, sd, sdd = res.path_state(tt)
        g = s - res.s[i]
        assert np.allclose(sdd, u0 + (u1 - u0) * g / h, rtol=1e-9, atol=1e-9)
        assert np.allclose(sd**2, x[i] + 2 * u0 * g + (u1 - u0) * g**2 / h, rtol=1e-9)


def dense_violation(res, per_segment=40):
    """Largest relative violation of ``robot.inverse_dynamics`` at ``per_segment`` times
    inside every segment (a much finer check than the solver's own interior points)."""
    f = (np.arange(per_segment) + 0.5) / per_segment
    t = (res.t[:-1, None] + np.diff(res.t)[:, None] * f[None, :]).ravel()
    traj = res.sample(t)
    tau = res.robot.inverse_dynamics(traj.q, traj.qd, traj.qdd, friction=res.friction)
    return res.torque_violation(traj.copy(tau=tau))


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
@pytest.mark.parametrize("kind", ["plain", "gravity", "friction"])
def test_coarse_grid_refined_margins_feasible(seed, kind):
    # N = 100: margins from the torque measured inside the segments (a-posteriori), the
    # result checked by inverse dynamics at 1 and 10 kHz and 40 times per segment
    robot = {"plain": arm(), "gravity": arm(gravity=True, tau=30.0),
             "friction": arm(friction=Friction.make(2, coulomb=1.0, viscous=0.4))}[kind]
    path = random_path(np.random.default_rng(seed), robot)
    res = timeopt.solve(robot, path, n_grid=100)
    assert res.max_violation(1e-3) <= 1e-6
    assert res.max_violation(1e-4) <= 1e-6
    assert dense_violation(res) <= 1e-6
    # not slower than the converged duration by more than the coarse grid's O(h²) loss
    fine = timeopt.solve(robot, path, n_grid=2000).duration
    assert fine * (1 - 1e-4) <= res.duration <= fine * (1 + 5e-3)


def test_dda_coarse_grid_not_longer_than_toppra():
    # the target at N = 100: not longer than toppra on the same grid by > 0.1 %
    pytest.importorskip("toppra")
    robot = presets.dda(friction=False)
    path = presets.dda_path(robot)
    res = timeopt.solve(robot, path, n_grid=100, friction=False)
    assert res.stats["refine_solves"] >= 1
    _, t_same = toppra_on(robot, path, res.s)
    assert res.duration <= t_same * (1 + 1e-3)
    assert res.max_violation(1e-3) <= 1e-6
    assert res.max_violation(1e-4) <= 1e-6
    assert dense_violation(res) <= 1e-6


# ------------------------------------------- curvature jumps (Polyline blends)
@pytest.mark.parametrize("friction", [False, True])
@pytest.mark.parametrize("points, radius", [([[0.6, -0.2], [0.5, 0.2], [0.2, 0.5]], 0.05),
                                            ([[0.5, -0.3], [0.6, 0.1], [0.3, 0.4]], 0.1)])
def test_polyline_blends_converged_and_feasible_across_the_curvature_jumps(points, radius, friction):
    """A Polyline's blend ends make d²q/ds² jump; the solver puts a 2·1e-7·L segment across
    each (``path.breaks``). Converged against a 20x finer grid, feasible at 10 kHz and in
    a dense sampling around every break."""
    from preshape.paths.curves import Polyline
    from preshape.paths import CartesianPath
    from preshape import presets

    robot = presets.two_link_arm(friction=Friction.make(2, coulomb=1.0, viscous=0.4) if friction else None)
    path = CartesianPath(robot, Polyline(points, radius))
    assert path.breaks.size == 2
    fine = timeopt.solve(robot, path, n_grid=20000)
    res = timeopt.solve(robot, path, n_grid=1000)
    assert fine.duration <= res.duration <= fine.duration * (1 + 1e-3)
    assert res.max_violation(1e-4) <= 1e-6
    for grid in ("uniform", "adaptive"):
        r = timeopt.solve(robot, path, n_grid=300, grid=grid)
        assert r.duration <= fine.duration * (1 + 1e-2)
        assert r.max_violation(1e-4) <= 1e-6
    # around each break, in time: where the path acceleration jumps
    tb = np.interp(path.breaks, res.s, res.t)
    t = np.clip((tb[:, None] + np.linspace(-2e-3, 2e-3, 401)[None, :]).ravel(), 0, res.duration)
    traj = res.sample(np.unique(t))
    tau = robot.inverse_dynamics(traj.q, traj.qd, traj.qdd, friction=True)
    assert res.torque_violation(traj.copy(tau=tau)) <= 1e-6


@pytest.mark.parametrize("radius, n_grid", [(1e-4, 1000), (0.005, 100), (0.01, 50)])
def test_short_blends_get_enough_segments_for_their_margins(radius, n_grid):
    """A blend shorter than a grid segment once got a single segment and no margin (1.3 %
    over the limits at radius 1e-4 m, n_grid 1000): every smooth stretch now has at least
    MIN_STRETCH_SEGMENTS segments."""
    from preshape.paths.curves import Polyline
    from preshape.paths import CartesianPath
    from preshape import presets
    from preshape.timeopt._grid import MIN_STRETCH_SEGMENTS

    robot = presets.two_link_arm()
    path = CartesianPath(robot, Polyline([[0.6, -0.2], [0.5, 0.2], [0.2, 0.5]], radius))
    res = timeopt.solve(robot, path, n_grid=n_grid)
    b = path.breaks
    assert np.count_nonzero((res.s > b[0]) & (res.s < b[1])) >= MIN_STRETCH_SEGMENTS + 1
    assert res.max_violation(1e-5) <= 1e-6


def test_the_path_acceleration_jumps_across_a_break_even_on_a_grid_point():
    """An S-curve whose two blends meet: on a uniform grid with an even n_grid a grid point
    falls on the middle break. Its break segment once got a constant path acceleration
    (1.5 % slower, not shrinking with n_grid); it must stay free to jump."""
    from preshape.paths.curves import Polyline
    from preshape.paths import CartesianPath
    from preshape import presets

    robot = presets.two_link_arm()
    P = np.array([[0.6, -0.3], [0.6, 0.0], [0.4, 0.15], [0.4, 0.45]])
    d = np.diff(P, axis=0)
    L = np.linalg.norm(d, axis=1)
    u = d / L[:, None]
    tn = [np.tan(np.arccos(u[i] @ u[i + 1]) / 2) for i in (0, 1)]
    path = CartesianPath(robot, Polyline(P, L[1] / sum(tn) * (1 - 1e-13)))
    fine = timeopt.solve(robot, path, n_grid=20000).duration
    for n in (1000, 1001):
        res = timeopt.solve(robot, path, n_grid=n, grid="uniform")
        assert fine <= res.duration <= fine * (1 + 1e-3)
        k = res.break_segments
        assert k is not None and np.all(np.abs(res.sdd_end[k] - res.sdd[k]) > 1.0)


def test_sizes_are_capped_before_allocation_and_the_goal_is_always_sampled():
    robot = Masses([1.0], tau_max=1.0)
    path = PolyPath([0.0], [[1.0]], 1.0)
    with pytest.raises(InputError, match=r"n_grid: 1000000000000 segments, more than the 1,000,000"):
        timeopt.solve(robot, path, n_grid=10**12)
    res = timeopt.solve(robot, path, n_grid=50)
    with pytest.raises(InputError, match="dt: 1e-12 s would sample"):
        res.trajectory(1e-12)
    # a period far longer than the motion: the start and the goal (held), never the start alone
    tr = res.trajectory(1e3 * res.duration)
    assert tr.n_samples == 2 and tr.q[-1, 0] == pytest.approx(1.0, abs=1e-12)
    assert tr.qd[-1, 0] == 0.0
