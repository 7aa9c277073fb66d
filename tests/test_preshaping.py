"""Tests of preshape.preshaping: exact inverses of every controller model.

References are independent of the module: scipy's solve_ivp / lsim / cont2discrete, the
controller laws written out here from the controllers' docstring, exact simulations of
a linear joint, and the simulated DDA plant.
"""

import warnings

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.signal import cont2discrete, lsim

from preshape.controllers import PD, PID, DDACascade, PositionServo, TransferFunction
from preshape.exceptions import ControllerError, InputError, LimitError, PreshapeWarning
from preshape.preshaping import Reference, hold_discretization, preshape
from preshape.robots.base import Friction, JointLimits
from preshape.trajectory import Trajectory

RNG_SEED = 2345


# ------------------------------------------------------------------ helpers
def bang_bang(t, dist, duration):
    """Rest-to-rest bang-bang motion over ``dist`` (rad) in ``duration`` (s), per joint.

    Returns q, qd, qdd of shape (n, n_joints); the acceleration switches at duration/2
    (a sample there holds the right limit).
    """
    dist = np.atleast_1d(dist)
    a = 4 * dist / duration**2
    tt = np.clip(t, 0, duration)[:, None]
    th = duration / 2
    first = tt < th
    q = np.where(first, 0.5 * a * tt**2, dist - 0.5 * a * (duration - tt) ** 2)
    qd = np.where(first, a * tt, a * (duration - tt))
    qdd = np.where(first, a, -a) * (t <= duration)[:, None]
    return q, qd, qdd


def linear_joint_desired(T=1e-3, J=0.5, duration=0.4, dist=0.3, x0=0.0, n_tail=0):
    """Bang-bang trajectory of a rigid joint ``J qdd = tau`` sampled on ``k T``.

    The switch is on the grid; one extra sample 1e-10 s before it keeps the
    piecewise-linear torque a step (to 1e-7 of one interval's impulse), and one 1e-10 s
    after the end puts the last sample at rest (the torque after the end is known).
    """
    t = T * np.arange(int(round(duration / T)) + 1 + n_tail)
    t = np.sort(np.r_[t, duration / 2 - 1e-10] if n_tail else np.r_[t, duration / 2 - 1e-10,
                                                                    duration + 1e-10])
    q, qd, qdd = bang_bang(t, dist, duration)
    return Trajectory(t, q + x0, qd, qdd, tau=J * qdd)


def simulate_linear_joint(ref_q, ref_qd, law, T, J, q0=0.0, n_extra=200, kb=0.0):
    """Exact simulation of ``J qdd + kb qd = tau`` under a digital law (held output).

    ``law(k, y, yd, q, qd, state) -> (tau, state)``. The plant is discretized exactly with
    scipy's cont2discrete (zero-order hold). Returns q at the samples, shape (n,).
    """
    A = np.array([[0.0, 1.0], [0.0, -kb / J]])
    B = np.array([[0.0], [1.0 / J]])
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), T, method="zoh")
    n = ref_q.size + n_extra
    y = np.r_[ref_q, np.full(n_extra, ref_q[-1])]
    yd = np.r_[ref_qd, np.zeros(n_extra)]
    x = np.array([q0, 0.0])
    out = np.empty(n)
    state = None
    for k in range(n):
        out[k] = x[0]
        tau, state = law(k, y[k], yd[k], x[0], x[1], state)
        x = Ad @ x + Bd[:, 0] * tau
    return out


def pd_difference_law(kp, kv, T):
    def law(k, y, yd, q, qd, state):
        e = y - q
        e_prev = 0.0 if state is None else state  # e_{-1} = y_pre - q_0 = 0
        return kp * e + kv * (e - e_prev) / T, e
    return law


# -------------------------------------------------------------- validation
def test_refuses_desired_without_tau():
    d = linear_joint_desired()
    with pytest.raises(InputError, match="tau"):
        preshape(d.copy(tau=None), PD([100.0], [10.0], dt=1e-3))


def test_refuses_foh_for_digital_and_dt_mismatch():
    d = linear_joint_desired()
    with pytest.raises(InputError, match="foh"):
        preshape(d, PD([100.0], [10.0], dt=1e-3), hold="foh")
    with pytest.raises(InputError, match="dt"):
        preshape(d, PD([100.0], [10.0], dt=1e-3), dt=2e-3)
    with pytest.raises(InputError, match="joints"):
        preshape(d, PD([100.0, 1.0], [10.0, 1.0], dt=1e-3))


# ------------------------------------------- continuous PD: exact discretization
def _random_desired(T, n, nj=2, seed=RNG_SEED):
    rng = np.random.default_rng(seed)
    t = T * np.arange(n)
    tau = np.cumsum(rng.normal(size=(n, nj)), axis=0)
    tau[n // 3:] += 5.0  # a switch
    q = np.zeros((n, nj))
    return Trajectory(t, q, np.zeros((n, nj)), tau=tau)


def test_continuous_pd_zoh_is_exact_for_the_held_average():
    T, kp, kv = 2e-3, np.array([400.0, 30.0]), np.array([8.0, 3.0])
    d = _random_desired(T / 4, 161)  # desired 4x finer than the grid
    with pytest.warns(PreshapeWarning, match="the correction z is still"):   # no tail: the filter math only
        ref = preshape(d, PD(kp, kv), dt=T, tail=0.0)
    t = ref.trajectory.t
    # u_k = average of the piecewise-linear u_d over [t_k, t_k+1), by quadrature
    for j in range(2):
        for k in (0, 7, 13, 38):
            avg = quad(lambda s, j=j: np.interp(s, d.t, d.tau[:, j]), t[k], t[k] + T,
                       points=d.t[(d.t > t[k]) & (d.t < t[k] + T)], limit=200)[0] / T
            assert ref.u[k, j] == pytest.approx(avg, rel=1e-12, abs=1e-12)
    # z against solve_ivp of eq. 31 with the held input
    for j in range(2):
        z = [0.0]
        for k in range(t.size - 1):
            uk, kpj, kvj = ref.u[k, j], kp[j], kv[j]
            sol = solve_ivp(lambda s, x, uk=uk, kpj=kpj, kvj=kvj: [(uk - kpj * x[0]) / kvj],
                            (0, T), [z[-1]], rtol=1e-12, atol=1e-14, method="DOP853")
            z.append(sol.y[0, -1])
        np.testing.assert_allclose(ref.z[:, j], z, rtol=1e-8, atol=1e-12)
        # reference velocity from the state equation (right derivative)
        np.testing.assert_allclose(ref.trajectory.qd[:, j],
                                   (ref.u[:, j] - kp[j] * ref.z[:, j]) / kv[j],
                                   rtol=1e-10, atol=1e-12)
    # closed form z_{k+1} = e^{-aT} z_k + (1 - e^{-aT}) u_k / kp
    a = kp[0] / kv[0]
    zc = [0.0]
    for k in range(t.size - 1):
        zc.append(np.exp(-a * T) * zc[-1] + (1 - np.exp(-a * T)) * ref.u[k, 0] / kp[0])
    np.testing.assert_allclose(ref.z[:, 0], zc, rtol=1e-10, atol=1e-14)


def test_continuous_pd_foh_is_exact_for_the_interpolated_torque():
    T, kp, kv = 1e-3, np.array([300.0]), np.array([5.0])
    d = _random_desired(T, 120, nj=1)
    with pytest.warns(PreshapeWarning, match="the correction z is still"):   # no tail: the filter math only
        ref = preshape(d, PD(kp, kv), hold="foh", tail=0.0)
    sol = solve_ivp(lambda s, x: [(np.interp(s, d.t, d.tau[:, 0]) - kp[0] * x[0]) / kv[0]],
                    (0, d.t[-1]), [0.0], t_eval=d.t, rtol=1e-12, atol=1e-14, method="DOP853",
                    max_step=T / 4)
    np.testing.assert_allclose(ref.z[:, 0], sol.y[0], rtol=1e-7, atol=1e-12)


def test_hold_discretization_matches_cont2discrete():
    A = np.array([[0.0, 1.0], [-40.0, -3.0]])
    B = np.array([[0.0], [2.0]])
    phi, g0, g1 = hold_discretization(A, B, 0.01)
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), 0.01, method="zoh")
    np.testing.assert_allclose(phi, Ad, rtol=1e-12)
    np.testing.assert_allclose(g0, Bd, rtol=1e-12)
    # first-order-hold term: response to u = s/T on [0, T) from rest
    sol = solve_ivp(lambda s, x: A @ x + B[:, 0] * s / 0.01, (0, 0.01), [0.0, 0.0],
                    rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(g1[:, 0], sol.y[:, -1], rtol=1e-8)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_pid_and_transfer_function_against_lsim(hold):
    T = 1e-3
    d = _random_desired(T, 300, nj=1)
    pid = PID(kp=[50.0], ki=[200.0], kd=[2.0])
    # biproper, minimum phase: Gc = 3 (s + 2)(s + 30) / ((s + 1)(s + 10))
    tf = TransferFunction(num=(3 * np.polymul([1, 2], [1, 30]),),
                          den=(np.polymul([1, 1], [1, 10]),))
    for c, (num, den) in ((pid, ([1.0, 0.0], [2.0, 50.0, 200.0])),
                          (tf, (np.polymul([1, 1], [1, 10]), 3 * np.polymul([1, 2], [1, 30])))):
        # no tail: the filter math only
        with pytest.warns(PreshapeWarning, match="the correction z is still"):
            ref = preshape(d, c, hold=hold, tail=0.0)
        u = ref.u[:, 0] if hold == "zoh" else d.tau[:, 0]
        _, z, _ = lsim((num, den), u, ref.trajectory.t, interp=(hold == "foh"))
        # the last sample is t_end, where u_d jumps to the rest torque (direct feedthrough)
        np.testing.assert_allclose(ref.z[:-1, 0], z[:-1], rtol=1e-6, atol=1e-9 * np.abs(z).max())


# ------------------------------------------------- digital laws: exact inverses
def _law_residual(ctrl, ref, j=0):
    """The controller law (from controllers.py's docstring) applied to e_k = z_k."""
    T = ctrl.dt
    z, zd, u = ref.z[:, j], ref.trajectory.qd[:, j] - ref.desired.qd[:, j], ref.u[:, j]
    dz = np.diff(z, prepend=0.0) / T  # backward difference with e_{-1} = 0 (controllers.py)
    if isinstance(ctrl, PositionServo):
        tau = ctrl.kp[j] * z - ctrl.kv[j] * ref.desired.qd[:, j]
        return tau - u
    if isinstance(ctrl, DDACascade):
        c = ctrl.counts_per_rad
        d = dz if ctrl.derivative == "difference" else zd
        v = ctrl.kp[j] * c * z + ctrl.kv[j] * c * d
        x = ref.desired.q[:, j]
        xm = np.r_[np.diff(x) / T, 0.0]
        # torque the driver produces on average over the interval (velocity loop on xm)
        tau = ctrl.kt[j] * ctrl.kva[j] * (ctrl.kdc[j] * v - ctrl.kfb[j] * xm)
        return tau - u
    if isinstance(ctrl, PID):
        d = dz if ctrl.derivative == "difference" else zd
        return ctrl.kp[j] * z + ctrl.ki[j] * T * np.cumsum(z) + ctrl.kd[j] * d - u
    d = dz if ctrl.derivative == "difference" else zd
    return ctrl.kp[j] * z + ctrl.kv[j] * d - u


@pytest.mark.parametrize("ctrl", [
    PD([400.0], [20.0], dt=1e-3),
    PD([400.0], [20.0], dt=1e-3, derivative="velocity"),
    PID([400.0], [900.0], [20.0], dt=1e-3),
    PID([400.0], [900.0], [20.0], dt=1e-3, derivative="velocity"),
    PID([400.0], [900.0], [0.0], dt=1e-3),
    PositionServo([400.0], [20.0], dt=1e-3),
    DDACascade(kp=[0.035], kv=[5e-4], kdc=[1.0], kva=[1.0], kt=[6.0], kfb=[0.398]),
    DDACascade(kp=[0.035], kv=[5e-4], kdc=[0.5], kva=[2.0], kt=[6.0], kfb=[0.398],
               derivative="velocity"),
], ids=lambda c: f"{type(c).__name__}-{getattr(c, 'derivative', '')}")
def test_digital_laws_are_inverted_exactly(ctrl):
    d = linear_joint_desired()
    ref = preshape(d, ctrl)
    res = _law_residual(ctrl, ref)
    assert np.max(np.abs(res)) < 1e-9 * np.max(np.abs(ref.u))
    np.testing.assert_allclose(ref.trajectory.q, ref.desired.q + ref.z, rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", ["pd", "pd-velocity", "servo", "pid"])
def test_closed_loop_linear_joint_tracks_exactly(kind):
    """Bang-bang on a rigid joint with torques piecewise constant on the grid: zero error."""
    T, J = 1e-3, 0.5
    d = linear_joint_desired(T=T, J=J, x0=0.7)
    kp, kv, ki = 400.0, 20.0, 900.0
    if kind == "pd":
        ctrl, law = PD([kp], [kv], dt=T), pd_difference_law(kp, kv, T)
    elif kind == "pd-velocity":
        ctrl = PD([kp], [kv], dt=T, derivative="velocity")

        def law(k, y, yd, q, qd, s):
            return kp * (y - q) + kv * (yd - qd), None
    elif kind == "servo":
        ctrl = PositionServo([kp], [kv], dt=T)

        def law(k, y, yd, q, qd, s):
            return kp * (y - q) - kv * qd, None
    else:
        ctrl = PID([kp], [ki], [kv], dt=T)

        def law(k, y, yd, q, qd, s):
            e = y - q
            e_prev, integ = (0.0, 0.0) if s is None else s
            integ = integ + e * T
            return kp * e + ki * integ + kv * (e - e_prev) / T, (e, integ)
    ref = preshape(d, ctrl, tail=5.0)  # >= 12 slowest time constants of every inverse here
    grid = ref.desired  # x_d on the controller grid, resting during the tail
    x_ref = np.r_[grid.q[:, 0], np.full(200, grid.q[-1, 0])]
    q_no = simulate_linear_joint(grid.q[:, 0], grid.qd[:, 0], law, T, J, q0=0.7)
    q_ps = simulate_linear_joint(ref.trajectory.q[:, 0], ref.trajectory.qd[:, 0], law, T, J,
                                 q0=0.7)
    e_no = np.abs(q_no - x_ref).mean()
    e_ps = np.abs(q_ps - x_ref).mean()
    assert e_no > 1e-4
    assert e_ps < 1e-6 * e_no


def test_dda_cascade_on_linear_joint_cuts_error_999():
    """Continuous velocity loop inside the interval: tiny residual, > 99.9 % cut."""
    T, J = 1e-3, 0.6
    ctrl = DDACascade(kp=[0.035], kv=[5e-4], kdc=[1.0], kva=[1.0], kt=[6.0], kfb=[0.398])
    d = linear_joint_desired(T=T, J=J, duration=0.5, dist=0.8)
    cpr = ctrl.counts_per_rad
    g, kb = 6.0, 6.0 * 0.398

    def law(k, y, yd, q, qd, s):
        e = (y - q) * cpr
        e_prev = 0.0 if s is None else s
        return 0.035 * e + 5e-4 * (e - e_prev) / T, e  # volts, held

    ref = preshape(d, ctrl)
    grid = ref.desired
    x_ref = np.r_[grid.q[:, 0], np.full(200, grid.q[-1, 0])]

    def run(y, yd):
        # plant J qdd = g v - kb qd with v held: the velocity loop is continuous
        return simulate_linear_joint(y, yd, lambda *a: (lambda tv: (g * tv[0], tv[1]))(law(*a)),
                                     T, J, kb=kb)

    e_no = np.abs(run(grid.q[:, 0], grid.qd[:, 0]) - x_ref).mean()
    e_ps = np.abs(run(ref.trajectory.q[:, 0], ref.trajectory.qd[:, 0]) - x_ref).mean()
    assert e_no > 1e-4
    assert e_ps < 1e-3 * e_no


# ------------------------------------------------ the DDA, simulated plant
def _dda_synthetic(robot, T=1e-3, fine=10):
    """Joint-space bang-bang motion of the DDA with exact inverse-dynamics torques."""
    duration = 0.6003  # switch off the control grid
    t = (T / fine) * np.arange(int(np.ceil(duration / (T / fine))) + 1)
    q, qd, qdd = bang_bang(t, np.array([0.9, -1.1]), duration)
    q = q + np.array([0.3, 1.9])
    tau = robot.inverse_dynamics(q, qd, qdd, friction=False)
    return Trajectory(t, q, qd, qdd, tau)


def _tip_tracking_error(robot, desired, run):
    d = desired.sample(run.t)
    p = robot.forward_kinematics(run.q) - robot.forward_kinematics(d.q)
    return np.linalg.norm(p, axis=1)


def test_dda_exact_knowledge_cuts_mean_error_by_999_percent():
    from preshape.plants import simulated
    from preshape.presets import dda

    robot = dda()
    ctrl = DDACascade.paper()
    desired = _dda_synthetic(robot)
    coarse = desired.resample(ctrl.dt)
    ref = preshape(desired, ctrl, robot=robot)
    plant = simulated.SimulatedPlant(robot, ctrl, substeps=2, settle=0.2, q0=desired.q[0],
                                     record="true")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no saturation: actuator limits are not modelled
        r_no, r_ps = plant.run_batch([coarse, ref.trajectory])
    # same time window for both runs: the desired motion plus 0.2 s
    n = coarse.n_samples + int(0.2 / ctrl.dt)
    e_no = _tip_tracking_error(robot, desired, r_no)[:n]
    e_ps = _tip_tracking_error(robot, desired, r_ps)[:n]
    assert e_no.mean() > 1e-3  # m: the cascade lags by millimetres
    assert e_ps.mean() < 1e-3 * e_no.mean()
    assert e_ps.max() < 1e-3 * e_no.max() * 5


def test_dda_exact_knowledge_on_time_optimal_trajectory():
    from preshape.plants import simulated
    from preshape import timeopt
    from preshape.presets import dda, dda_path

    robot = dda()
    res = timeopt.solve(robot, dda_path(robot), n_grid=500)
    ctrl = DDACascade.paper()
    desired = res.trajectory(ctrl.dt / 10)
    coarse = res.trajectory(ctrl.dt)
    ref = preshape(res, ctrl, robot=robot)  # sampled at dt / 10 (oversample)
    assert ref.report["desired_samples_per_period"] == pytest.approx(10.0)
    np.testing.assert_array_equal(ref.z, preshape(desired, ctrl, robot=robot).z)
    plant = simulated.SimulatedPlant(robot, ctrl, settle=0.2, q0=desired.q[0], record="true")
    r_no, r_ps = plant.run_batch([coarse, ref.trajectory])
    n = coarse.n_samples + int(0.2 / ctrl.dt)
    e_no = _tip_tracking_error(robot, desired, r_no)[:n].mean()
    e_ps = _tip_tracking_error(robot, desired, r_ps)[:n].mean()
    assert e_ps < 1e-3 * e_no


# --------------------------------------------------- transfer functions
def test_improper_and_non_minimum_phase_inverses_are_refused():
    d = _random_desired(1e-3, 50)
    ok = ([2.0, 10.0], [1.0])
    with pytest.raises(ControllerError, match=r"joint 2: inverse is improper"):
        preshape(d, TransferFunction(num=(ok[0], [1.0]), den=(ok[1], [1.0, 1.0])))
    with pytest.raises(ControllerError,
                       match=r"joint 1: inverse is unstable.*non-minimum-phase.*2"):
        preshape(d, TransferFunction(num=([1.0, -2.0], ok[0]), den=([1.0, 1.0], ok[1])))
    # discrete: a delay (improper inverse) and a zero outside the unit circle
    with pytest.raises(ControllerError, match="joint 2: inverse is improper"):
        preshape(d, TransferFunction(num=([1.0], [1.0]), den=([1.0], [1.0, -0.5]), dt=1e-3))
    with pytest.raises(ControllerError, match=r"joint 1: inverse is unstable.*1\.5"):
        preshape(d, TransferFunction(num=([1.0, -1.5], [1.0]), den=([1.0, 0.0], [1.0]), dt=1e-3))


def test_discrete_tf_equals_digital_pd_from_rest():
    T, kp, kv = 1e-3, 400.0, 20.0
    d = linear_joint_desired(T=T, n_tail=5)
    tau = d.tau.copy()
    tau[:2] = 0.0  # u_0 = 0 on [0, T): the two start-up conventions agree
    d = d.copy(tau=tau)
    # a short tail: the laws are compared, not the settling
    with pytest.warns(PreshapeWarning, match="the correction z is still"):
        a = preshape(d, PD([kp], [kv], dt=T), tail=0.1)
        b = preshape(d, TransferFunction(num=([kp + kv / T, -kv / T],), den=([1.0, 0.0],), dt=T),
                     tail=0.1)
        c = preshape(d, TransferFunction(num=([kv, kp],), den=([1.0],)), dt=T, tail=0.1)
        e = preshape(d, PD([kp], [kv]), dt=T, tail=0.1)
    np.testing.assert_allclose(a.z, b.z, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(c.z, e.z, rtol=1e-12, atol=1e-16)


# ------------------------------------------- translation, friction, limits
def test_origin_translation():
    ctrl = PD([400.0, 100.0], [20.0, 5.0], dt=1e-3)
    rng = np.random.default_rng(RNG_SEED)
    d = _random_desired(1e-3, 200)
    d = d.copy(q=rng.normal(size=(200, 2)).cumsum(axis=0) * 1e-3)
    shift = np.array([1.3, -0.4])
    a = preshape(d, ctrl)
    b = preshape(d.copy(q=d.q + shift), ctrl)
    np.testing.assert_allclose(b.z, a.z, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.trajectory.q - shift, a.trajectory.q, rtol=0, atol=1e-12)
    assert b.trajectory.q[0] == pytest.approx(d.q[0] + shift + b.z[0])
    assert b.trajectory.meta["q0"] == pytest.approx(list(d.q[0] + shift))


def test_friction_augmentation():
    T = 1e-3
    d = linear_joint_desired(T=T, dist=-0.3, n_tail=3)
    fr = Friction.make(1, coulomb=1.0, viscous=0.3986)
    # continuous PD, first-order hold: same as adding the friction torque to the samples
    pd = PD([400.0], [20.0])
    a = preshape(d, pd, dt=T, hold="foh", friction=fr)
    manual = d.copy(tau=d.tau + 1.0 * np.sign(d.qd) + 0.3986 * d.qd)
    b = preshape(manual, pd, dt=T, hold="foh")
    np.testing.assert_allclose(a.z, b.z, rtol=1e-12, atol=1e-15)
    # digital, zero-order hold: the interval mean velocity and the sign of the displacement
    ctrl = PD([400.0], [20.0], dt=T)
    c, e = preshape(d, ctrl, friction=fr), preshape(d, ctrl)
    x = c.desired.q[:, 0]
    xm = np.r_[np.diff(x) / T, 0.0]
    expect = np.where(np.abs(xm) > 1e-9, np.sign(xm), 0.0) + 0.3986 * xm
    np.testing.assert_allclose(c.u[:, 0] - e.u[:, 0], expect, rtol=1e-12, atol=1e-12)
    assert np.all(c.z[5:d.n_samples - 5, 0] < e.z[5:d.n_samples - 5, 0])  # moving down


def test_limits_refused_or_reported():
    d = linear_joint_desired(x0=0.0, dist=0.3)
    ctrl = PD([40.0], [20.0], dt=1e-3)
    ref = preshape(d, ctrl)
    zmax = ref.report["max_abs_z"][0]
    assert zmax == pytest.approx(np.abs(ref.trajectory.q - ref.desired.q).max())
    lim = JointLimits.make(1, q_min=-1.0, q_max=ref.trajectory.q.max() - 0.1 * zmax)
    with pytest.raises(LimitError,
                       match=r"reference position of joint 1 at t = .* above its limit"):
        preshape(d, ctrl, limits=lim)
    ok = preshape(d, ctrl, limits=lim, allow_out_of_limits=True)
    v = ok.report["violations"]
    assert v and v[0]["kind"] == "position" and v[0]["joint"] == 1 and v[0]["value"] > lim.q_max[0]
    with pytest.raises(LimitError, match="reference velocity of joint 1"):
        preshape(d, ctrl, limits=JointLimits.make(1, qd_max=0.5 * np.abs(ref.trajectory.qd).max()))
    with pytest.raises(LimitError, match="accept range"):
        preshape(d, ctrl, accept_range=[[-1.0, ref.trajectory.q.max() - 0.1 * zmax]])
    with pytest.raises(InputError, match="accept_range"):
        preshape(d, ctrl, accept_range=[0.0, 1.0])
    assert preshape(d, ctrl, accept_range=[[-1.0, 1.0]]).report["checked"] == ["accept_range"]


def test_reference_io_and_plot(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    d = linear_joint_desired()
    ref = preshape(d, PD([400.0], [20.0], dt=1e-3))
    assert isinstance(ref, Reference)
    ref.to_csv(tmp_path / "ref.csv")
    back = Trajectory.from_csv(tmp_path / "ref.csv")
    np.testing.assert_allclose(back.q, ref.trajectory.q, rtol=1e-15)
    ref.save(tmp_path / "ref.json")
    assert Trajectory.from_json(tmp_path / "ref.json").n_samples == ref.trajectory.n_samples
    ax = ref.plot()
    assert len(ax.lines) == 2
    # the tail lets z settle to the rest value (0 for a rigid joint at rest)
    assert abs(ref.z[-1, 0]) < 1e-3 * ref.report["max_abs_z"][0]


@pytest.mark.parametrize("ctrl", [
    PD([2190.0, 780.0], [31.0, 4.7], dt=1e-3),
    PD([2190.0, 780.0], [31.0, 4.7], dt=1e-3, derivative="velocity"),
    PositionServo([2190.0, 780.0], [31.0, 4.7], dt=1e-3),
    PID([2190.0, 780.0], [8000.0, 3000.0], [31.0, 4.7], dt=1e-3),
    TransferFunction(num=([2190.0 + 31e3, -31e3], [780.0 + 4.7e3, -4.7e3]),
                     den=([1.0, 0.0], [1.0, 0.0]), dt=1e-3),
], ids=["pd", "pd-velocity", "servo", "pid", "tf"])
def test_simulated_plant_every_digital_law(ctrl):
    """Exact knowledge on the nonlinear, coupled DDA arm for every digital law."""
    from preshape.plants import simulated
    from preshape.presets import dda

    robot = dda()
    desired = _dda_synthetic(robot)
    coarse = desired.resample(ctrl.dt)
    ref = preshape(desired, ctrl, robot=robot)
    plant = simulated.SimulatedPlant(robot, ctrl, settle=0.3, q0=desired.q[0], record="true")
    r_no, r_ps = plant.run_batch([coarse, ref.trajectory])
    n = coarse.n_samples + int(0.3 / ctrl.dt)
    e_no = _tip_tracking_error(robot, desired, r_no)[:n].mean()
    e_ps = _tip_tracking_error(robot, desired, r_ps)[:n].mean()
    assert e_ps < 1e-3 * e_no


def test_unsettled_correction_is_reported():
    from preshape.exceptions import PreshapeWarning

    d = linear_joint_desired()
    slow = PD([40.0], [20.0], dt=1e-3)  # inverse time constant Kv/Kp = 0.5 s
    with pytest.warns(PreshapeWarning, match="joint 1: the correction z is still"):
        ref = preshape(d, slow, tail=0.1)
    assert any(v["kind"] == "unsettled" and v["joint"] == 1 for v in ref.report["violations"])
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", PreshapeWarning)
        ok = preshape(d, slow)  # the default tail covers 12 time constants
    assert not ok.report["violations"]


def test_a_reference_too_long_for_its_period_is_refused_before_allocation():
    t = np.array([0.0, 1e7])
    z = np.zeros((2, 1))
    desired = Trajectory(t=t, q=z, qd=z, qdd=z, tau=z)
    with pytest.raises(InputError, match=r"desired: 1e\+07 s .* more than the 2,000,000"):
        preshape(desired, PD([100.0], [10.0], dt=1e-3))


# ------------------------------------------- a digital law's computation delay
@pytest.mark.parametrize("delay", [1, 3])
@pytest.mark.parametrize("ctrl", [
    PD([400.0], [20.0], dt=1e-3),
    PID([400.0], [900.0], [20.0], dt=1e-3),
    DDACascade(kp=[0.035], kv=[5e-4], kdc=[1.0], kva=[1.0], kt=[6.0], kfb=[0.398]),
], ids=lambda c: type(c).__name__)
def test_delayed_law_outputs_the_torque_of_a_later_sample(ctrl, delay):
    """With ``delay = d`` the law at t_k yields what the robot needs at t_{k+d}."""
    d = linear_joint_desired()
    ref = preshape(d, ctrl, delay=delay)
    u = ref.u[:, 0]
    out = _law_residual(ctrl, ref) + u          # the law's output at each sample
    want = u[delay:]                             # the torque needed d samples later
    if isinstance(ctrl, DDACascade):   # its velocity loop acts on the applied interval's speed
        xm = np.r_[np.diff(ref.desired.q[:, 0]) / ctrl.dt, 0.0]
        want = want + ctrl.kt[0] * ctrl.kva[0] * ctrl.kfb[0] * (xm[delay:] - xm[:-delay])
    assert np.max(np.abs(out[:-delay] - want)) < 1e-9 * np.max(np.abs(u))
    assert ref.trajectory.meta["delay"] == delay


@pytest.mark.parametrize("ctrl", [
    PD([2190.0, 780.0], [31.0, 4.7], dt=1e-3),
    DDACascade.paper(),
], ids=["pd", "dda"])
def test_a_delayed_plant_is_tracked_when_the_delay_is_modelled(ctrl):
    """On the DDA arm with a two-sample computation delay (``Unmodeled.delay``), the
    delay-aware inverse tracks far better than the inverse that ignores it."""
    from preshape.plants import simulated
    from preshape.presets import dda

    robot = dda()
    # a quintic rest-to-rest motion: no torque at the start, when the delayed loop can apply
    # none (the first two samples are out of any reference's reach)
    T = 1e-3
    t = (T / 10) * np.arange(6001)
    tau_ = t / t[-1]
    dist = np.array([0.9, -1.1])
    q = np.array([0.3, 1.9]) + np.outer(10 * tau_**3 - 15 * tau_**4 + 6 * tau_**5, dist)
    qd = np.outer((30 * tau_**2 - 60 * tau_**3 + 30 * tau_**4) / t[-1], dist)
    qdd = np.outer((60 * tau_ - 180 * tau_**2 + 120 * tau_**3) / t[-1] ** 2, dist)
    desired = Trajectory(t, q, qd, qdd, robot.inverse_dynamics(q, qd, qdd, friction=False))
    plant = simulated.SimulatedPlant(robot, ctrl, settle=0.3, q0=desired.q[0], record="true",
                                     unmodeled=simulated.Unmodeled(delay=2))
    refs = [preshape(desired, ctrl, robot=robot, delay=k).trajectory for k in (0, 2)]
    r_no, r_blind, r_aware = plant.run_batch([desired.resample(ctrl.dt), *refs])
    n = refs[0].n_samples
    e_no, e_blind, e_aware = (_tip_tracking_error(robot, desired, r)[:n].mean()
                              for r in (r_no, r_blind, r_aware))
    assert e_blind < 0.5 * e_no            # the delay-blind inverse still helps
    assert e_aware < 0.05 * e_blind        # the delay-aware one removes most of the rest


def test_delay_is_refused_where_it_has_no_meaning():
    d = linear_joint_desired()
    with pytest.raises(InputError, match="delay: 1 samples given for a continuous controller"):
        preshape(d, PD([400.0], [20.0]), dt=1e-3, delay=1)
    with pytest.raises(InputError, match="PositionServo"):
        preshape(d, PositionServo([400.0], [20.0], dt=1e-3), delay=1)
    for bad in (-1, 1.5, True, "1"):
        with pytest.raises(InputError, match="delay: expected a whole number"):
            preshape(d, PD([400.0], [20.0], dt=1e-3), delay=bad)


# ------------------------------------------------- a drive's current-loop lag
def _quintic_desired(robot, T=1e-3, duration=0.6, dist=(0.9, -1.1)):
    """A rest-to-rest quintic of the DDA arm, sampled at T / 10, torques by inverse dynamics:
    its torque has a bounded rate, as a torque-rate-limited plan's."""
    t = (T / 10) * np.arange(int(round(10 * duration / T)) + 1)
    s = t / t[-1]
    dist = np.asarray(dist)
    q = np.array([0.3, 1.9]) + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, dist)
    qd = np.outer((30 * s**2 - 60 * s**3 + 30 * s**4) / t[-1], dist)
    qdd = np.outer((60 * s - 180 * s**2 + 120 * s**3) / t[-1] ** 2, dist)
    return Trajectory(t, q, qd, qdd, robot.inverse_dynamics(q, qd, qdd, friction=False))


@pytest.mark.parametrize("ctrl", [
    PD([2190.0, 780.0], [31.0, 4.7], dt=1e-3),
    DDACascade.paper(),
], ids=["pd", "dda"])
def test_lagged_law_commands_the_torque_plus_the_lag_times_its_change(ctrl):
    """With ``current_lag = T_c`` a held law outputs, per period, the nominal torque's mean
    plus ``T_c (u_d(t_{k+1}) - u_d(t_k)) / T`` (the mean of ``u_d + T_c u_d'``), with
    ``u_d`` the piecewise-linear interpolant of the desired torques."""
    from preshape.presets import dda

    robot = dda()
    desired = _quintic_desired(robot)
    lag = 2e-3
    ref = preshape(desired, ctrl, robot=robot, current_lag=lag)
    T = ctrl.dt
    tk = ref.trajectory.t
    inside = tk + T <= desired.t[-1]
    for j in range(2):
        out = _law_residual(ctrl, ref, j) + ref.u[:, j]           # the law's output per period
        ud = np.interp(np.r_[tk, tk[-1] + T], desired.t, desired.tau[:, j])
        want = ref.u[:, j] + lag * np.diff(ud) / T
        assert np.max(np.abs(out - want)[inside]) < 1e-9 * np.max(np.abs(ref.u[:, j]))
        assert np.max(np.abs(lag * np.diff(ud) / T)) > 0.02 * np.max(np.abs(ref.u[:, j]))  # not trivial
    assert ref.trajectory.meta["current_lag"] == lag


@pytest.mark.parametrize("ctrl, delay", [
    (PD([2190.0, 780.0], [31.0, 4.7], dt=1e-3), 0),
    (PD([2190.0, 780.0], [31.0, 4.7]), 0),
    (DDACascade.paper(), 0),
    (DDACascade.paper(), 1),
], ids=["pd", "pd-continuous", "dda", "dda-delay"])
def test_a_lagging_drive_is_tracked_when_its_lag_is_modelled(ctrl, delay):
    """On the DDA arm whose drive lags its torque command by 2 ms (``Unmodeled.current_lag``;
    with one sample of computation delay too in one case, modelled as well), the lag-aware
    inverse tracks far better than the inverse that ignores the lag. The plant integrates
    the lag by RK4 substeps: an independent check of the inverse's algebra."""
    from preshape.plants import simulated
    from preshape.presets import dda

    robot = dda()
    desired = _quintic_desired(robot)
    lag = 2e-3
    dt = {} if ctrl.dt is not None else {"dt": 1e-3}
    hold = {} if ctrl.dt is not None else {"hold": "foh"}
    plant = simulated.SimulatedPlant(robot, ctrl, settle=0.3, q0=desired.q[0], record="true",
                                     unmodeled=simulated.Unmodeled(current_lag=lag, delay=delay),
                                     **dt)
    refs = [preshape(desired, ctrl, robot=robot, delay=delay, current_lag=k, **dt, **hold).trajectory
            for k in (None, lag)]
    r_blind, r_aware = plant.run_batch(refs)
    n = refs[0].n_samples
    e_blind, e_aware = (_tip_tracking_error(robot, desired, r)[:n].mean() for r in (r_blind, r_aware))
    assert e_aware < 0.05 * e_blind


def test_current_lag_is_refused_unless_a_time_constant():
    d = linear_joint_desired()
    for bad in (0.0, -1e-3, np.nan, np.inf, 2.0, True, "1e-3"):
        with pytest.raises(InputError, match=r"current_lag: expected a time constant in \(0, 1\] s"):
            preshape(d, PD([400.0], [20.0], dt=1e-3), current_lag=bad)


# ------------------------------------- an interface's transport delay on the reference
def test_a_transport_delay_sends_the_reference_early():
    """``transport_delay = m T``: the reference is the one without it advanced by m samples,
    the last sample held; z, u and the desired motion stay on the controller's time."""
    d = linear_joint_desired()
    ctrl = PD([400.0], [20.0], dt=1e-3)
    plain = preshape(d, ctrl)
    sent = preshape(d, ctrl, transport_delay=0.016)
    a, b = plain.trajectory, sent.trajectory
    np.testing.assert_array_equal(b.t, a.t)
    np.testing.assert_array_equal(b.q[:-16], a.q[16:])
    np.testing.assert_array_equal(b.qd[:-16], a.qd[16:])
    np.testing.assert_array_equal(b.q[-16:], np.repeat(a.q[-1:], 16, axis=0))
    np.testing.assert_array_equal(sent.z, plain.z)
    assert b.meta["transport_delay"] == 0.016 and "transport_delay" not in a.meta


def test_a_transport_delay_is_refused_unless_whole_periods_within_the_cap():
    d = linear_joint_desired()
    ctrl = PD([400.0], [20.0], dt=1e-3)
    with pytest.raises(InputError, match=r"transport_delay: 0.0155 s is not a whole number of the "
                                         r"reference's 0.001 s periods"):
        preshape(d, ctrl, transport_delay=0.0155)
    for bad in (-1e-3, np.nan, np.inf, 1.5, True, "0.016"):
        with pytest.raises(InputError, match=r"transport_delay: expected a duration in \[0, 1\] s"):
            preshape(d, ctrl, transport_delay=bad)


def test_streamed_setpoints_are_tracked_when_the_reference_is_sent_one_update_early():
    """The AdeptOne's stiff PID with 16 ms setpoints streamed one update behind (a plant
    model of :mod:`preshape.controllers.industrial`): the reference sent 16 ms early (a PD
    model so stiff that ``z`` is nil, so only the advance acts) cuts the tracking error of
    a quintic motion about four times; the advance by three updates makes it worse."""
    from preshape.plants import simulated
    from preshape.presets import adept_one, adept_stiff_controller

    robot = adept_one()
    T = 1e-3
    t = (T / 10) * np.arange(3001)
    s = t / t[-1]
    dist = np.array([0.6, -0.8])
    q = np.array([-0.5, 1.2]) + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, dist)
    qd = np.outer((30 * s**2 - 60 * s**3 + 30 * s**4) / t[-1], dist)
    qdd = np.outer((60 * s - 180 * s**2 + 120 * s**3) / t[-1] ** 2, dist)
    desired = Trajectory(t, q, qd, qdd, robot.inverse_dynamics(q, qd, qdd, friction=False))
    ctrl = adept_stiff_controller(robot)
    assert ctrl.setpoint_delay == 1 and ctrl.update_period == 0.016
    plant = simulated.SimulatedPlant(robot, ctrl, settle=0.2, q0=desired.q[0], record="true", warn=False)
    stiff = PD([1e12, 1e12], [1e9, 1e9], dt=T)
    refs = [preshape(desired, stiff, robot=robot, transport_delay=L).trajectory for L in (0.0, 0.016, 0.048)]
    n = refs[0].n_samples
    e_plain, e_early, e_wrong = (_tip_tracking_error(robot, desired, r)[:n].max()
                                 for r in plant.run_batch(refs))
    assert e_early < 0.4 * e_plain          # measured 0.28: the stiff PID's own lag is left
    assert e_wrong > 2 * e_early
