"""Smooth time-optimal motions (issue 13): torque-rate and jerk limits along the path.

Prints, each beside its reference in the same process:

* the DDA along its path (Shiller & Chang 1995, sec. 5.2) at ±10 N·m with a torque-rate
  limit from its drive's current loop: the simulated DDA's current loop is a first-order
  lag ``T_c = DDA_CURRENT_LAG`` (0.5 ms, about 300 Hz); a first-order loop follows a
  torque ramp of rate ``R`` with a steady lag of ``R T_c``, and the rate is chosen so
  that this lag is a tenth of the planning limit: ``R = 0.1 · 10 N·m / T_c = 2000 N·m/s``
  (a full swing from -10 to +10 N·m in 10 ms, 20 current-loop time constants). Duration
  against the bang-bang optimum, and the limits at 10 kHz (torque by inverse dynamics,
  rate by central differences of it);
* the UR5e-class arm along a tool line, jerk-limited (500 rad/s³) at N = 1000: solve time
  (the median of :data:`REPEATS` solves, the bang-bang warm start included; beside it the
  median of the bang-bang solve alone and the load average, since the machine may be
  shared), jerk and torque at 10 kHz, and its tool's distance from the path;
* the anchor: toppra's torque-limited time-optimal motion along the same path, then
  ruckig tracking it online at 1 kHz under the same jerk limit (the smoothing that is
  advised for jerk limits): its tool's largest distance from the path (mm) and its
  duration, beside ours;
* the preshaped errors with the smooth plan: the DDA's OPT/FRIC (learned gains with the
  friction model and the drive's delay and current lag) and the AdeptOne's
  streamed-setpoint model (learned PD, the reference sent one setpoint update early), each
  against no preshaping of the same plan.

Last line: JSON with ``duration_ratio_vs_bangbang_dda``, ``max_rate_violation_rel``,
``max_jerk_violation_rel``, ``solve_ms_6dof_n1000`` (``solve_cpu_ms_6dof_n1000``,
``bangbang_ms_6dof_n1000``, ``load_average_1min`` beside it), ``ruckig_path_deviation_mm``,
``ruckig_duration_s``, ``ours_duration_s``, ``ours_path_deviation_mm``,
``adept_streamed_ratio_smooth`` (learned PD with the reference sent one 16 ms setpoint
update early, ``transport_delay``; beside it the bang-bang plan's and both plans' learned PD
alone, ``*_pd_only``), ``dda_opt_fric_smooth_ratio`` (learned gains, the
friction model, and the simulated drive's one-sample delay and 0.5 ms current lag in the
inverse: :func:`preshape.presets.dda_drive`), and beside it the bang-bang plan the same way
(``dda_opt_fric_bangbang_ratio_drive_modelled``), both plans with the paper's cascade model
alone (``*_paper_model``) and with the delay alone (``*_delay_modelled``), and the true
gains' ratio with and without the encoder's quantization (``dda_smooth_true_gains_ratio``,
``..._no_quantization``: what the encoder leaves).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hard_paths as hp  # noqa: E402

from preshape import metrics, presets  # noqa: E402
from preshape.controllers import PD, DDACascade  # noqa: E402
from preshape.demo.paper import PAPER_INITIAL  # noqa: E402
from preshape.demo.run import smooth_rate  # noqa: E402
from preshape.learning import LearnOptions, learn  # noqa: E402
from preshape.paths import ToolPath  # noqa: E402
from preshape.paths.curves import Line  # noqa: E402
from preshape.plants import SimulatedPlant, Unmodeled  # noqa: E402
from preshape.preshaping import preshape  # noqa: E402
from preshape.timeopt import solve, solve_smooth  # noqa: E402

DDA_RATE = float(smooth_rate(presets.DDA_TAU_PLAN))   # 0.1 · 10 N·m / 0.5 ms = 2000 N·m/s
UR_JERK = 500.0
N = 1000
BUDGET = 8
REPEATS = 7


def _ur_case():
    robot = hp.make_robot("ur5e")
    p0 = hp._ur_start()
    path = ToolPath(robot, Line(p0, p0 + 0.3 * np.array([0.6, 0.0, -0.8])), q_start=hp.Q_UR)
    return robot, path


def _path_deviation_mm(robot, path, q):
    dense = path.tool_points(np.linspace(0.0, path.length, 20001))
    tool = robot.tool_pose(q)[:, :3, 3]
    return 1e3 * float(np.max(metrics.polyline_distance(tool, dense)))


def _toppra_ruckig(robot, path, jerk):
    import ruckig
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    ss = np.linspace(0.0, path.length, 201)
    q = path.evaluate(ss)[0]
    tpath = ta.SplineInterpolator(ss, q)
    lim = robot.limits

    def inv_dyn(qq, qd, qdd):
        return robot.inverse_dynamics(qq, qd, qdd, friction=True)[0]

    tau = np.column_stack([lim.tau_min, lim.tau_max])
    cons = [constraint.JointTorqueConstraint(lambda a, b, c: inv_dyn(a[None], b[None], c[None]),
                                             tau, np.zeros(robot.n_joints)),
            constraint.JointVelocityConstraint(np.column_stack([-lim.qd_max, lim.qd_max]))]
    inst = algo.TOPPRA(cons, tpath, gridpoints=np.linspace(0, path.length, N + 1),
                       parametrizer="ParametrizeConstAccel")
    traj = inst.compute_trajectory()
    T = traj.duration
    dt = 1e-3
    tt = np.arange(0.0, T + dt / 2, dt)
    qt, qdt, qddt = traj(tt), traj(tt, 1), traj(tt, 2)
    n = robot.n_joints
    otg = ruckig.Ruckig(n, dt)
    inp, out = ruckig.InputParameter(n), ruckig.OutputParameter(n)
    inp.max_velocity = lim.qd_max.tolist()
    inp.max_acceleration = (np.max(np.abs(qddt), axis=0) * 1.0 + 1e-6).tolist()
    inp.max_jerk = [jerk] * n
    inp.current_position, inp.current_velocity = qt[0].tolist(), [0.0] * n
    inp.current_acceleration = [0.0] * n
    qs = [qt[0]]
    k = 0
    while True:
        k = min(k + 1, tt.size - 1)
        inp.target_position = qt[k].tolist()
        inp.target_velocity = qdt[k].tolist() if k < tt.size - 1 else [0.0] * n
        inp.target_acceleration = qddt[k].tolist() if k < tt.size - 1 else [0.0] * n
        try:
            res = otg.update(inp, out)
        except ruckig.RuckigError:      # the sample's velocity unreachable: aim at rest there
            inp.target_velocity, inp.target_acceleration = [0.0] * n, [0.0] * n
            res = otg.update(inp, out)
        qs.append(np.array(out.new_position))
        out.pass_to_input(inp)
        if k == tt.size - 1 and res == ruckig.Result.Finished:
            break
        if len(qs) > 100 * tt.size:
            break
    qs = np.array(qs)
    return T, dt * (len(qs) - 1), _path_deviation_mm(robot, path, qs)


def _learned_ratio(plant, plan_traj, robot, path, template, *, initial, friction=None, counts=None,
                   choose=None, preshape_kw=None):
    base = plant.run(plan_traj)
    kw = {} if choose is None else {"robot": robot, "choose": choose}
    res = learn(plant, plan_traj, template, initial=initial, budget=BUDGET, friction=friction,
                baseline=base, options=LearnOptions(preshape_kw=preshape_kw), **kw)
    run = plant.run(res.reference(plan_traj, friction=friction, preshape_kw=preshape_kw))
    m0 = metrics.evaluate(base, plan_traj, robot=robot, path=path, counts_per_rev=counts)
    m1 = metrics.evaluate(run, plan_traj, robot=robot, path=path, counts_per_rev=counts)
    return m0, m1


def _true_gains_ratio(robot, path, plan_traj, drive: dict, quantized: bool) -> float:
    """OPT/FRIC's bound: preshaping with the simulated DDA's true gains, friction and drive,
    mean tracking over no preshaping; the plant with or without its encoder quantization."""
    plant = presets.dda_plant(robot)
    counts = presets.DDA_COUNTS_PER_REV if quantized else None
    if not quantized:
        um = plant.unmodeled
        plant = SimulatedPlant(robot, plant.controller, settle=plant.settle, warn=False,
                               unmodeled=Unmodeled(friction=um.friction, tau_limit=um.tau_limit,
                                                   current_lag=um.current_lag, delay=um.delay))
    ref = preshape(plan_traj, plant.controller, friction=presets.dda_friction(), robot=robot, **drive)
    m0 = metrics.evaluate(plant.run(plan_traj), plan_traj, robot=robot, path=path, counts_per_rev=counts)
    m1 = metrics.evaluate(plant.run(ref.trajectory), plan_traj, robot=robot, path=path,
                          counts_per_rev=counts)
    return m1.mean_tracking_mm / m0.mean_tracking_mm


def main() -> int:
    out: dict = {}
    # ---------------------------------------------------------------- the DDA
    robot, path = presets.dda(), presets.dda_path()
    bang = solve(robot, path, n_grid=N, friction=False)
    sm = solve_smooth(robot, path, n_grid=N, torque_rate=DDA_RATE, friction=False, warm_start=bang)
    rv = sm.rate_violation(1e-4)
    out["duration_ratio_vs_bangbang_dda"] = sm.duration / bang.duration
    print(f"DDA: bang-bang {bang.duration:.4f} s, torque rate <= {DDA_RATE:.0f} N·m/s "
          f"{sm.duration:.4f} s (x{out['duration_ratio_vs_bangbang_dda']:.4f}); 10 kHz: rate "
          f"{rv['torque rate']:.2g}, torque {hp.violation(sm):.2g} (relative); "
          f"solve {1e3 * sm.stats['solve_time_s']:.0f} ms, gap {sm.stats['gap_rel']:.2g}")
    # ---------------------------------------------------------------- the UR5e
    ur, upath = _ur_case()
    solve_smooth(ur, upath, n_grid=N, jerk=UR_JERK)          # compiled kernels loaded
    load0 = os.getloadavg()[0]
    times, cpu, bang_times = [], [], []
    for _ in range(REPEATS):
        t0, c0 = time.perf_counter(), time.process_time()
        us = solve_smooth(ur, upath, n_grid=N, jerk=UR_JERK)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        t0 = time.perf_counter()
        solve(ur, upath, n_grid=N)
        bang_times.append(time.perf_counter() - t0)
    load = 0.5 * (load0 + os.getloadavg()[0])
    jv = us.rate_violation(1e-4)
    tr = us.trajectory(1e-4)
    out["solve_ms_6dof_n1000"] = 1e3 * float(np.median(times))
    out["solve_cpu_ms_6dof_n1000"] = 1e3 * float(np.median(cpu))
    out["bangbang_ms_6dof_n1000"] = 1e3 * float(np.median(bang_times))
    out["load_average_1min"] = load
    out["max_rate_violation_rel"] = rv["torque rate"]
    out["max_jerk_violation_rel"] = jv["jerk"]
    out["ours_duration_s"] = us.duration
    out["ours_path_deviation_mm"] = _path_deviation_mm(ur, upath, tr.q)
    print(f"UR5e tool line {upath.length:.3f} m: jerk <= {UR_JERK:g} rad/s³ {us.duration:.4f} s "
          f"(bang-bang {us.bang_bang_duration:.4f} s), solve {out['solve_ms_6dof_n1000']:.0f} ms "
          f"(median of {REPEATS}, CPU {out['solve_cpu_ms_6dof_n1000']:.0f} ms; the bang-bang solve "
          f"alone {out['bangbang_ms_6dof_n1000']:.0f} ms; load average {load:.2f} on "
          f"{os.cpu_count()} cores; {us.stats['newton_steps']} interior-point iterations, "
          f"gap {us.stats['gap_rel']:.2g}); "
          f"10 kHz: jerk {jv['jerk']:.2g}, torque/speed {hp.violation(us):.2g}; tool off the path "
          f"{out['ours_path_deviation_mm']:.2g} mm")
    T_top, T_rk, dev = _toppra_ruckig(ur, upath, UR_JERK)
    out["ruckig_path_deviation_mm"], out["ruckig_duration_s"] = dev, T_rk
    print(f"  anchor: toppra {T_top:.4f} s, then ruckig at the same jerk: {T_rk:.4f} s, tool off "
          f"the path up to {dev:.3g} mm")
    # ---------------------------------------------------------------- preshaping
    plant = presets.dda_plant(robot)
    template = DDACascade(kp=np.array(PAPER_INITIAL["kp"]), kv=np.array(PAPER_INITIAL["kv"]))
    dda_kw = {"initial": PAPER_INITIAL, "friction": presets.dda_friction(),
              "counts": presets.DDA_COUNTS_PER_REV}
    # OPT/FRIC with the drive the paper's cascade model leaves out in the inverse too: the
    # host loop's one-sample delay and the current loop's 0.5 ms lag (presets.dda_drive;
    # the lag's inverse u + T_c u' is what a torque-rate limit keeps finite)
    drive = presets.dda_drive()
    m0, m1 = _learned_ratio(plant, sm.trajectory(1e-4), robot, path, template, preshape_kw=drive,
                            **dda_kw)
    out["dda_opt_fric_smooth_ratio"] = m1.mean_tracking_mm / m0.mean_tracking_mm
    print(f"DDA smooth plan: NO PS mean tracking {m0.mean_tracking_mm:.3f} mm, OPT/FRIC with the drive "
          f"modelled (delay {drive['delay']} sample, current lag {1e3 * drive['current_lag']:g} ms) "
          f"{m1.mean_tracking_mm:.4f} mm (ratio {out['dda_opt_fric_smooth_ratio']:.4f}; budget {BUDGET})")
    # beside it: the bang-bang plan the same way, each plan with the paper's cascade alone
    # and with the delay alone, and the floor the encoder leaves (the true gains, the drive
    # modelled, against the same plant without quantization)
    rows = (("dda_opt_fric_bangbang_ratio_drive_modelled", bang, drive),
            ("dda_opt_fric_smooth_ratio_paper_model", sm, None),
            ("dda_opt_fric_bangbang_ratio_paper_model", bang, None),
            ("dda_opt_fric_smooth_ratio_delay_modelled", sm, {"delay": drive["delay"]}),
            ("dda_opt_fric_bangbang_ratio_delay_modelled", bang, {"delay": drive["delay"]}))
    for key, plan, kw in rows:
        d0, d1 = _learned_ratio(plant, plan.trajectory(1e-4), robot, path, template, preshape_kw=kw,
                                **dda_kw)
        out[key] = d1.mean_tracking_mm / d0.mean_tracking_mm
    print("  OPT/FRIC ratio, smooth / bang-bang plan: drive modelled "
          f"{out['dda_opt_fric_smooth_ratio']:.4f} / "
          f"{out['dda_opt_fric_bangbang_ratio_drive_modelled']:.4f}, "
          f"delay alone {out['dda_opt_fric_smooth_ratio_delay_modelled']:.4f} / "
          f"{out['dda_opt_fric_bangbang_ratio_delay_modelled']:.4f}, the paper's cascade alone "
          f"{out['dda_opt_fric_smooth_ratio_paper_model']:.4f} / "
          f"{out['dda_opt_fric_bangbang_ratio_paper_model']:.4f}")
    for key, quantized in (("dda_smooth_true_gains_ratio", True),
                           ("dda_smooth_true_gains_ratio_no_quantization", False)):
        out[key] = _true_gains_ratio(robot, path, sm.trajectory(1e-4), drive, quantized)
    print(f"  the true gains with the drive modelled: ratio {out['dda_smooth_true_gains_ratio']:.4f}; on "
          f"the same plant without the encoder's quantization "
          f"{out['dda_smooth_true_gains_ratio_no_quantization']:.5f} (the floor is the encoder)")
    adept, apath = presets.adept_one(), presets.adept_path()
    ab = solve(adept, apath, n_grid=N, friction=False)
    # the AdeptOne's drive is unknown: the same rule, a tenth of its torque limits per
    # current-loop time constant of 0.5 ms (as the DDA's; the demo's rows use the same)
    arate = smooth_rate(adept.limits.tau_max)
    asm = solve_smooth(adept, apath, n_grid=N, torque_rate=arate, friction=False, warm_start=ab)
    actrl = presets.adept_stiff_controller(adept)
    aplant = SimulatedPlant(adept, actrl, settle=0.2, warn=False)
    # learned PD with the reference sent one setpoint update early (the interface's delay,
    # known to whoever streams to it), and beside it the learned PD alone, on both plans
    sent = {"transport_delay": actrl.setpoint_delay * actrl.update_period}
    for key, plan, kw in (("adept_streamed_ratio_smooth", asm, sent),
                          ("adept_streamed_ratio_bangbang", ab, sent),
                          ("adept_streamed_ratio_smooth_pd_only", asm, None),
                          ("adept_streamed_ratio_bangbang_pd_only", ab, None)):
        a0, a1 = _learned_ratio(aplant, plan.trajectory(1e-4), adept, apath,
                                PD(kp=np.ones(2), kv=np.ones(2), dt=1e-3), initial="from_run",
                                choose="task", preshape_kw=kw)
        out[key] = a1.max_tracking_mm / a0.max_tracking_mm
        if key == "adept_streamed_ratio_smooth":
            print(f"AdeptOne streamed model, smooth plan (x{asm.duration / ab.duration:.4f} of bang-bang): "
                  f"max tracking {a0.max_tracking_mm:.2f} mm without preshaping, {a1.max_tracking_mm:.2f} mm "
                  f"learned PD with the reference sent {1e3 * sent['transport_delay']:g} ms early (ratio "
                  f"{out[key]:.3f})")
    print(f"  ratio smooth / bang-bang plan: sent early {out['adept_streamed_ratio_smooth']:.3f} / "
          f"{out['adept_streamed_ratio_bangbang']:.3f}; learned PD alone "
          f"{out['adept_streamed_ratio_smooth_pd_only']:.3f} / "
          f"{out['adept_streamed_ratio_bangbang_pd_only']:.3f}")
    print(json.dumps({k: float(v) for k, v in out.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
