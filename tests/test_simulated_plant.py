"""Simulated plant: analytic responses, solve_ivp accuracy, unmodeled dynamics, batch."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from preshape.controllers import PD, PID, DDACascade, PositionServo, TransferFunction
from preshape.exceptions import InputError, SaturationWarning
from preshape.presets import adept_controller
from preshape.plants.simulated import SimulatedPlant, Unmodeled
from preshape import presets
from preshape.robots import Friction, JointLimits, PlanarArm, Robot
from preshape.trajectory import Trajectory

DT = 1e-3


class OneJoint(Robot):
    """A linear one-joint plant ``J q'' + b q' = tau`` (through the generic numpy path)."""

    task_dim = 2

    def __init__(self, J=0.5, b=0.0, friction=None):
        self.n_joints, self.J, self.b = 1, J, b
        self.friction = friction or Friction.none(1)
        self.limits = JointLimits.make(1)

    def mass_matrix(self, q):
        q = np.atleast_2d(q)
        return np.full((q.shape[0], 1, 1), self.J)

    def bias(self, q, qd):
        return self.b * np.atleast_2d(qd)

    def gravity(self, q):
        return np.zeros_like(np.atleast_2d(q))

    def forward_kinematics(self, q):
        q = np.atleast_2d(q)
        return np.c_[np.cos(q[:, 0]), np.sin(q[:, 0])]

    def jacobian(self, q):
        q = np.atleast_2d(q)
        return np.stack([-np.sin(q), np.cos(q)], axis=1)


def wrapped(arm: PlanarArm):
    """The same arm seen only through the numpy Robot API (forces the generic path)."""

    class Generic(Robot):
        task_dim = 2

        def __init__(self):
            self.n_joints, self.friction, self.limits = 2, arm.friction, arm.limits

        def mass_matrix(self, q):
            return arm.mass_matrix(q)

        def bias(self, q, qd):
            return arm.bias(q, qd)

        def gravity(self, q):
            return arm.gravity(q)

        def forward_kinematics(self, q):
            return arm.forward_kinematics(q)

        def jacobian(self, q):
            return arm.jacobian(q)

    return Generic()


def smooth_reference(duration=0.6, q0=(0.3, 0.8), amp=(0.6, -0.5), n=2):
    """A rest-to-rest quintic reference, shape (K, n), on the 1 ms grid."""
    t = np.arange(0.0, duration + DT / 2, DT)
    s = t / duration
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    q0, amp = np.asarray(q0[:n]), np.asarray(amp[:n])
    return Trajectory(t, q0 + np.outer(p, amp), np.outer(dp, amp))


def arm(friction=None, gravity=True):
    return PlanarArm(0.4, 0.35, 0.9, 0.25, 0.12, G1=3.0 if gravity else 0.0,
                     G2=1.0 if gravity else 0.0, friction=friction)


# ------------------------------------------------------------------ analytic cases
def test_digital_pd_one_joint_matches_exact_zoh_discretization():
    J, b, kp, kv = 0.5, 0.3, 400.0, 12.0
    robot = OneJoint(J, b)
    ref = smooth_reference(0.3, q0=(0.1,), amp=(0.4,), n=1)
    plant = SimulatedPlant(robot, PD([kp], [kv], dt=DT), substeps=4, settle=0.05,
                           record="true")
    run = plant.run(ref)
    y = plant.reference_on_grid(ref).q[:, 0]
    # exact ZOH discretization of J q'' + b q' = u
    A = np.array([[0.0, 1.0], [0.0, -b / J]])
    Bm = np.array([[0.0], [1.0 / J]])
    E = expm(np.block([[A, Bm], [np.zeros((1, 3))]]) * DT)
    Ad, Bd = E[:2, :2], E[:2, 2:]
    x = np.array([y[0], 0.0])
    e_prev = y[0] - x[0]
    qs = []
    for k in range(y.size):
        qs.append(x[0])
        e = y[k] - x[0]
        u = kp * e + kv * (e - e_prev) / DT
        e_prev = e
        x = Ad @ x + Bd[:, 0] * u
    np.testing.assert_allclose(run.q[:, 0], qs, atol=1e-9)
    assert np.max(np.abs(y - run.q[:, 0])) > 1e-3  # there is a real tracking error


def test_continuous_pd_step_matches_analytic_second_order_response():
    J, kp, kv = 0.5, 200.0, 6.0  # wn = 20 rad/s, zeta = 0.3
    robot = OneJoint(J)
    t = np.arange(0.0, 0.5 + DT / 2, DT)
    ref = Trajectory(t, np.ones((t.size, 1)), np.zeros((t.size, 1)))
    plant = SimulatedPlant(robot, PD([kp], [kv]), dt=DT, q0=[0.0], settle=0.0, record="true")
    run = plant.run(ref)
    wn, z = np.sqrt(kp / J), kv / (2 * np.sqrt(kp * J))
    wd = wn * np.sqrt(1 - z**2)
    q = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z**2) * np.sin(wd * t))
    np.testing.assert_allclose(run.q[:, 0], q, atol=1e-8)


def test_continuous_pd_ramp_error_matches_analytic():
    # J q'' = kp (y - q) + kv (y' - q'), y = v t: error e obeys J e'' + kv e' + kp e = 0
    # with e(0) = 0, e'(0) = v, so e = v/wd exp(-z wn t) sin(wd t).
    J, kp, kv, v = 0.2, 80.0, 2.0, 0.7
    t = np.arange(0.0, 0.8 + DT / 2, DT)
    ref = Trajectory(t, v * t[:, None], np.full((t.size, 1), v))
    plant = SimulatedPlant(OneJoint(J), PD([kp], [kv]), dt=DT, settle=0.0, record="true")
    run = plant.run(ref)
    wn, z = np.sqrt(kp / J), kv / (2 * np.sqrt(kp * J))
    wd = wn * np.sqrt(1 - z**2)
    e = v / wd * np.exp(-z * wn * t) * np.sin(wd * t)
    np.testing.assert_allclose(v * t - run.q[:, 0], e, atol=1e-8)


# ----------------------------------------------------------------- solve_ivp accuracy
def _reference_solution(robot, law, ref_y, ref_yd, K, q0, B=None):
    """Hold intervals integrated by solve_ivp (DOP853, rtol 1e-12) with ``law`` at t_k."""
    n = robot.n_joints
    B = np.zeros(n) if B is None else B
    x = np.r_[q0, np.zeros(n)]
    out = np.empty((K, n))
    state = {}
    for k in range(K):
        out[k] = x[:n]
        u = law(k, x[:n], x[n:], ref_y, ref_yd, state)

        def f(_t, s, u=u):
            tau = u - B * s[n:]
            return np.r_[s[n:], robot.forward_dynamics(s[:n], s[n:], tau)[0]]

        if k < K - 1:
            x = solve_ivp(f, (0.0, DT), x, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    return out


@pytest.mark.parametrize("generic", [False, True])
def test_pd_two_link_within_1e6_of_solve_ivp(generic):
    robot = arm(Friction.make(2, viscous=[0.3, 0.1]))
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    ref = smooth_reference(0.4)
    plant = SimulatedPlant(wrapped(robot) if generic else robot, ctrl, settle=0.05,
                           record="true")
    run = plant.run(ref)
    g = plant.reference_on_grid(ref)

    def law(k, q, qd, y, yd, st):
        e = y[k] - q
        de = (e - st.get("e", e)) / DT
        st["e"] = e
        return ctrl.kp * e + ctrl.kv * de

    expect = _reference_solution(robot, law, g.q, g.qd, g.n_samples, g.q[0])
    assert np.max(np.abs(run.q - expect)) < 1e-6
    assert np.max(np.abs(run.q - g.q)) > 1e-3


def test_dda_cascade_velocity_loop_within_1e6_of_solve_ivp():
    robot = PlanarArm(0.4, 0.4, 0.35, 0.1, 0.05, coords="absolute",
                      friction=Friction.make(2, viscous=0.3986))
    ctrl = DDACascade.paper()
    ref = smooth_reference(0.5, q0=(0.5, 1.8), amp=(0.8, 0.6))
    plant = SimulatedPlant(robot, ctrl, settle=0.05, record="true")
    run = plant.run(ref)
    g = plant.reference_on_grid(ref)
    kpc, kvc, kb = ctrl.equivalent_pd()

    def law(k, q, qd, y, yd, st):
        e = y[k] - q
        de = (e - st.get("e", e)) / DT
        st["e"] = e
        return kpc * e + kvc * de

    expect = _reference_solution(robot, law, g.q, g.qd, g.n_samples, g.q[0], B=kb)
    assert np.max(np.abs(run.q - expect)) < 1e-6
    # the torque monitor: kt kva (kdc v_k - kfb qd(t_k))
    u = np.array([law(k, expect[k], None, g.q, g.qd, {"e": g.q[k - 1] - expect[k - 1]} if k else {})
                  for k in range(g.n_samples)])
    np.testing.assert_allclose(run.tau, u - kb * run.qd, atol=1e-6 * np.abs(u).max())


# ------------------------------------------------------------------ Coulomb friction
def _exact_coulomb_one_joint(J, c, kp, kv, y, q0):
    """Exact stick/slip of J q'' = u_k - c sign(q') with u_k held (digital PD)."""
    q, v, e_prev, out = q0, 0.0, y[0] - q0, []
    for k in range(y.size):
        out.append(q)
        e = y[k] - q
        u = kp * e + kv * (e - e_prev) / DT
        e_prev = e
        t_left = DT
        while t_left > 0:
            if v == 0.0:
                if abs(u) <= c:
                    break
                s = np.sign(u)
            else:
                s = np.sign(v)
            a = (u - c * s) / J
            if v != 0.0 and np.sign(a) != s:  # decelerating: may stop inside
                t_stop = -v / a
                if t_stop < t_left:
                    q += v * t_stop + 0.5 * a * t_stop**2
                    v, t_left = 0.0, t_left - t_stop
                    continue
            q += v * t_left + 0.5 * a * t_left**2
            v += a * t_left
            t_left = 0.0
    return np.array(out)


def test_coulomb_stick_slip_matches_exact_solution_without_chatter():
    J, c, kp, kv = 0.2, 1.5, 300.0, 3.0
    t = np.arange(0.0, 1.5, DT)
    y = 0.2 * np.sin(2 * np.pi * 3 * t) * (t < 0.35)
    ref = Trajectory(t, y[:, None], np.gradient(y, DT)[:, None])
    plant = SimulatedPlant(OneJoint(J, friction=Friction.make(1, coulomb=c)),
                           PD([kp], [kv], dt=DT), settle=0.0, record="true")
    run = plant.run(ref)
    expect = _exact_coulomb_one_joint(J, c, kp, kv, y, 0.0)
    assert np.max(np.abs(run.q[:, 0] - expect)) < 1e-6
    # it sticks at the end, off target by less than the dead band c / kp, and stays still
    tail = run.qd[-100:, 0]
    assert np.all(tail == 0.0)
    assert 0 < abs(run.q[-1, 0]) <= c / kp + 1e-9


def test_friction_increases_error_by_the_expected_amount():
    ref = smooth_reference(0.4)
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    base = SimulatedPlant(arm(), ctrl, record="true").run(ref)
    fric = SimulatedPlant(arm(), ctrl, record="true",
                          unmodeled=Unmodeled(friction=Friction.make(2, coulomb=2.0))).run(ref)
    g = base.q - fric.q
    # at rest at the end: a static offset within the dead band c / kp of each joint
    # (the coupling shifts it slightly), and clearly nonzero
    dead = 2.0 / ctrl.kp
    assert np.all(np.abs(fric.q[-1] - ref.q[-1]) <= 1.5 * dead)
    assert np.max(np.abs(g)) > 0.2 * dead.min()


# ------------------------------------------------------------ unmodeled dynamics
def test_quantization_rounds_to_counts_and_perturbs_by_counts():
    cpr = 4096.0
    ref = smooth_reference(0.4)
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    ideal = SimulatedPlant(arm(), ctrl, record="true").run(ref)
    plant = SimulatedPlant(arm(), ctrl, unmodeled=Unmodeled(counts_per_rev=cpr))
    meas = plant.run(ref)
    counts = meas.q * cpr / (2 * np.pi)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    true = SimulatedPlant(arm(), ctrl, unmodeled=Unmodeled(counts_per_rev=cpr),
                          record="true").run(ref)
    assert np.max(np.abs(meas.q - true.q)) <= np.pi / cpr + 1e-12
    dev = np.max(np.abs(true.q - ideal.q))
    assert np.pi / cpr / 10 < dev < 20 * 2 * np.pi / cpr


def test_saturation_clips_reports_and_warns_once_per_joint():
    ref = smooth_reference(0.25, amp=(1.2, -1.0))
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    free = SimulatedPlant(arm(), ctrl, record="true").run(ref)
    lim = 0.5 * np.abs(free.tau).max(axis=0)
    plant = SimulatedPlant(arm(), ctrl, record="true", unmodeled=Unmodeled(tau_limit=lim))
    with pytest.warns(SaturationWarning) as rec:
        run = plant.run(ref)
    assert len([w for w in rec if issubclass(w.category, SaturationWarning)]) == 2
    assert "joint 1" in str(rec[0].message) and "N·m" in str(rec[0].message)
    assert np.all(np.abs(run.tau) <= lim + 1e-12)
    ev = run.meta["events"]
    assert [e["joint"] for e in ev] == [1, 2]
    excess = np.abs(free.tau).max(axis=0) - lim
    for e in ev:
        assert e["count"] > 0 and 0 <= e["t"] <= ref.t[-1]
        assert e["amount"] > 0.3 * excess[e["joint"] - 1]
    e_free = np.abs(free.q - plant.reference_on_grid(ref).q).max()
    e_sat = np.abs(run.q - plant.reference_on_grid(ref).q).max()
    assert e_sat > 1.2 * e_free
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = SimulatedPlant(arm(), ctrl, record="true", warn=False,
                               unmodeled=Unmodeled(tau_limit=lim)).run(ref)
    np.testing.assert_array_equal(quiet.q, run.q)


def test_delay_shifts_the_applied_torque_by_one_sample():
    ref = smooth_reference(0.4)
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    g = smooth_reference(0.4)
    d0 = SimulatedPlant(arm(), ctrl, record="true").run(ref)
    p1 = SimulatedPlant(arm(), ctrl, record="true", unmodeled=Unmodeled(delay=1))
    d1 = p1.run(ref)
    y = p1.reference_on_grid(g).q
    e = y - d1.q
    e_prev = np.vstack([e[:1], e[:-1]])
    u = ctrl.kp * e + ctrl.kv * (e - e_prev) / DT
    np.testing.assert_allclose(d1.tau[1:], u[:-1], rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(d1.tau[0], 0.0)
    assert np.abs(y - d1.q).max() > np.abs(y - d0.q).max()


def test_current_lag_filters_the_torque_and_vanishes_when_small():
    ref = smooth_reference(0.4)
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    d0 = SimulatedPlant(arm(), ctrl, record="true").run(ref)
    lagged = SimulatedPlant(arm(), ctrl, record="true", substeps=4,
                            unmodeled=Unmodeled(current_lag=3e-3)).run(ref)
    tiny = SimulatedPlant(arm(), ctrl, record="true", substeps=10,
                          unmodeled=Unmodeled(current_lag=1e-4)).run(ref)
    y = smooth_reference(0.4).sample(d0.t).q
    assert np.abs(y - lagged.q).max() > np.abs(y - d0.q).max()
    # a first-order lag of T acts like a torque delay of about T: compare with 3 samples
    d3 = SimulatedPlant(arm(), ctrl, record="true", unmodeled=Unmodeled(delay=3)).run(ref)
    ratio = np.abs(lagged.q - d0.q).max() / np.abs(d3.q - d0.q).max()
    assert 0.5 < ratio < 2.0
    # the effect is proportional to the time constant (1e-4 s vs 3e-3 s)
    small = np.abs(tiny.q - d0.q).max() / np.abs(lagged.q - d0.q).max()
    assert 0.5 / 30 < small < 2.0 / 30
    assert lagged.tau[0, 0] == 0.0
    with pytest.raises(InputError, match="current_lag"):
        SimulatedPlant(arm(), ctrl, substeps=2, unmodeled=Unmodeled(current_lag=1e-5))


# -------------------------------------------------------------- controllers, batch
def test_digital_laws_match_their_definitions():
    ref = smooth_reference(0.3)
    robot = arm()
    for ctrl in (PositionServo([900.0, 300.0], [40.0, 12.0], dt=DT),
                 PID([900.0, 300.0], [2000.0, 500.0], [40.0, 12.0], dt=DT),
                 PD([900.0, 300.0], [40.0, 12.0], dt=DT, derivative="velocity")):
        plant = SimulatedPlant(robot, ctrl, record="true")
        run = plant.run(ref)
        g = plant.reference_on_grid(ref)
        e = g.q - run.q
        if isinstance(ctrl, PositionServo):
            u = ctrl.kp * e - ctrl.kv * run.qd
        elif isinstance(ctrl, PID):
            e_prev = np.vstack([e[:1], e[:-1]])
            u = ctrl.kp * e + ctrl.ki * np.cumsum(e, axis=0) * DT + ctrl.kd * (e - e_prev) / DT
        else:
            u = ctrl.kp * e + ctrl.kv * (g.qd - run.qd)
        np.testing.assert_allclose(run.tau, u, rtol=1e-10, atol=1e-9)


def test_discrete_transfer_function_equals_pd():
    kp, kv = np.array([900.0, 300.0]), np.array([40.0, 12.0])
    # PD with backward difference: u_k = (kp + kv/dt) e_k - kv/dt e_{k-1}, in z: (b0 z + b1)/z
    num = [[kp[j] + kv[j] / DT, -kv[j] / DT] for j in range(2)]
    den = [[1.0, 0.0]] * 2
    ref = smooth_reference(0.3)
    a = SimulatedPlant(arm(), PD(kp, kv, dt=DT)).run(ref)
    b = SimulatedPlant(arm(), TransferFunction(num, den, dt=DT)).run(ref)
    # e_{-1} = 0 for the transfer function, = e_0 for PD: equal because e_0 = 0 here
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)


def test_batch_equals_single_runs():
    ctrl = DDACascade.paper()
    robot = PlanarArm(0.4, 0.4, 0.35, 0.1, 0.05, coords="absolute",
                      friction=Friction.make(2, coulomb=1.0, viscous=0.3986))
    plant = SimulatedPlant(robot, ctrl, unmodeled=Unmodeled(counts_per_rev=65536,
                                                            tau_limit=30.0), warn=False)
    refs = [smooth_reference(d, q0=(0.5, 1.8), amp=(0.5 * d, -0.4)) for d in (0.3, 0.45, 0.6)]
    batch = plant.run_batch(refs)
    threaded = SimulatedPlant(robot, ctrl, unmodeled=plant.unmodeled, warn=False,
                              parallel=True).run_batch(refs)
    for r, b, p in zip(refs, batch, threaded, strict=True):
        s = plant.run(r)
        for other in (b, p):
            np.testing.assert_array_equal(s.q, other.q)
            np.testing.assert_array_equal(s.tau, other.tau)
            assert s.meta == other.meta


def test_input_validation_messages():
    ctrl = PD([1.0, 1.0], [1.0, 1.0], dt=DT)
    with pytest.raises(InputError, match="dt"):
        SimulatedPlant(arm(), PD([1.0, 1.0], [1.0, 1.0]))
    with pytest.raises(InputError, match="differs"):
        SimulatedPlant(arm(), ctrl, dt=2e-3)
    with pytest.raises(InputError, match="delay"):
        Unmodeled(delay=-1)
    with pytest.raises(InputError, match="joints"):
        SimulatedPlant(arm(), ctrl).run(smooth_reference(0.1, n=1))


# ------------------------------------------------------------------ industrial
def test_industrial_setpoints_buffered_and_streamed_interpolate_a_ramp_exactly():
    from preshape.controllers import IndustrialController

    T, n = 16e-3, 100
    t = np.arange(n) * DT
    y = np.column_stack([2.0 * t, -t + 0.3])
    kw = dict(kp=[1.0, 1.0], ki=[0.0, 0.0], kd=[0.0, 0.0], kff=[0.0, 0.0], update_period=T)
    r0, rd0 = IndustrialController(setpoint_delay=0, **kw).setpoints(y)
    last_knot = (n - 1) // 16 * 16
    np.testing.assert_allclose(r0[:last_knot], y[:last_knot], atol=1e-12)   # a ramp is its polyline
    np.testing.assert_allclose(rd0[:last_knot], [[2.0, -1.0]] * last_knot, atol=1e-9)
    r1, _ = IndustrialController(setpoint_delay=1, **kw).setpoints(y)
    k = np.arange(16, n)
    np.testing.assert_allclose(r1[k], y[k - 16], atol=1e-12)                 # one update behind
    np.testing.assert_allclose(r1[:16], np.tile(y[0], (16, 1)))
    h0, _ = IndustrialController(setpoint_delay=0, interpolation="hold", **kw).setpoints(y)
    h1, _ = IndustrialController(setpoint_delay=1, interpolation="hold", **kw).setpoints(y)
    np.testing.assert_allclose(h0[:16], np.tile(y[16], (16, 1)))          # the next setpoint
    np.testing.assert_allclose(h1[:16], np.tile(y[0], (16, 1)))           # the latest one
    # past its end the reference is held: the last segment moves toward y[-1], over T
    r_end, _ = IndustrialController(setpoint_delay=0, **kw).setpoints(y)
    frac = (np.arange(last_knot, n) - last_knot) / 16
    np.testing.assert_allclose(r_end[last_knot:], y[last_knot] + np.outer(frac, y[-1] - y[last_knot]))
    for bad in (2, 1.0, True):
        with pytest.raises(InputError, match="setpoint_delay"):
            IndustrialController(setpoint_delay=bad, **kw)
    with pytest.raises(InputError, match="position_gain"):
        adept_controller(position_gain=0.0)
    with pytest.raises(InputError, match="integral_rate"):
        adept_controller(integral_rate=[1.0, -1.0])
    assert np.allclose(adept_controller(position_gain=[2.0, 3.0]).kp, [400.0, 600.0])


def _adept_motion(robot):
    T = 0.7
    t = np.arange(0.0, T + DT / 2, DT)
    s = t / T
    p = 10 * s**3 - 15 * s**4 + 6 * s**5
    a, b = np.array([0.25, -0.5]), np.array([0.5, 0.5])
    q = robot.inverse_kinematics(a + np.outer(p, b - a), elbow=1)
    return Trajectory(t, q, np.gradient(q, DT, axis=0))


def test_industrial_controller_is_stable_and_streaming_adds_its_update_period():
    from preshape.metrics import evaluate

    robot = presets.adept_one()
    desired = _adept_motion(robot)
    runs = {}
    for delay in (0, 1):
        ctrl = adept_controller(robot, setpoint_delay=delay)
        runs[delay] = SimulatedPlant(robot, ctrl, settle=3.0, record="true", warn=False).run(desired)
        e = evaluate(runs[delay], desired, robot=robot)
        # stable: after the motion it comes to rest inside the stiction band of its position
        # term (|kp e| <= motor Coulomb friction, which the slow integral then works off)
        final = np.abs(runs[delay].q[-1] - desired.q[-1])
        assert np.all(final <= 1.5 * ctrl.motor_coulomb / ctrl.kp)
        assert np.max(final) < 0.05 * np.max(np.abs(e.error))
    # streaming moves the servo reference by exactly one update: the streamed run is the
    # buffered run of the reference delayed by 16 ms (held at the start)
    T = 16e-3
    t2 = np.arange(0.0, desired.t[-1] + T + DT / 2, DT)
    td = np.clip(t2 - T, 0, None)
    late = Trajectory(t2, np.column_stack([np.interp(td, desired.t, desired.q[:, j]) for j in range(2)]),
                      np.column_stack([np.interp(td, desired.t, desired.qd[:, j]) for j in range(2)]))
    ctrl0 = adept_controller(robot, setpoint_delay=0)
    ref = SimulatedPlant(robot, ctrl0, settle=3.0 - T, record="true", warn=False).run(late)
    np.testing.assert_allclose(ref.q, runs[1].q, atol=1e-9)


def test_planar_kernel_equals_generic_path_with_coulomb_friction():
    robot = arm(Friction.make(2, coulomb=[1.5, 0.8], viscous=[0.3, 0.1]))
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    ref = smooth_reference(0.4, amp=(0.2, -0.1))
    a = SimulatedPlant(robot, ctrl, record="true", settle=0.6).run(ref)
    b = SimulatedPlant(wrapped(robot), ctrl, record="true", settle=0.6).run(ref)
    np.testing.assert_allclose(a.q, b.q, atol=1e-10)
    assert np.any(a.qd[-50:] == 0.0)  # it sticks at the end


def test_rest_position_balances_gravity():
    robot = arm()
    ctrl = PD([900.0, 300.0], [40.0, 12.0], dt=DT)
    plant = SimulatedPlant(robot, ctrl, record="true")
    y0 = np.array([0.3, 0.8])
    q0 = plant.rest_position(y0)
    np.testing.assert_allclose(ctrl.kp * (y0 - q0), robot.gravity(q0)[0], atol=1e-9)
    assert np.all(np.abs(q0 - y0) > 1e-4)
    t = np.arange(0.0, 0.2, DT)
    hold = Trajectory(t, np.tile(y0, (t.size, 1)), np.zeros((t.size, 2)))
    run = SimulatedPlant(robot, ctrl, record="true", q0=q0).run(hold)
    assert np.abs(run.q - q0).max() < 1e-9
    assert np.abs(SimulatedPlant(robot, ctrl, record="true").run(hold).q - q0).max() > 1e-4


def test_runs_are_valid_trajectories():
    run = SimulatedPlant(arm(), PD([900.0, 300.0], [40.0, 12.0], dt=DT)).run(smooth_reference(0.2))
    again = Trajectory(run.t, run.q, run.qd, run.qdd, run.tau, meta=run.meta)
    np.testing.assert_array_equal(again.to_array(), run.to_array())
    assert run.qdd is None and run.n_samples == 301 and run.copy().meta == run.meta


def test_a_run_reaches_the_references_last_sample_without_settle_time():
    """The run's grid ends at the first controller sample at or after the reference's end."""
    from preshape.plants.base import Plant

    class Grid(Plant):
        n_joints = 1

        def __init__(self):
            self.dt, self.settle = 1e-3, 0.0

        def run(self, reference):          # not used here
            raise NotImplementedError

    z = np.zeros((2, 1))
    ref = Trajectory(t=np.array([0.0, 0.0105]), q=z, qd=z)
    t = Grid().sample_times(ref)
    assert t[-1] >= 0.0105 and t[-2] < 0.0105
    exact = Trajectory(t=np.array([0.0, 0.010]), q=z, qd=z)
    assert Grid().sample_times(exact)[-1] == pytest.approx(0.010)
