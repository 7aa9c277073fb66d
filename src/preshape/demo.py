"""``preshape demo``: the paper's experiments (PAPER.md §5) reproduced in simulation.

Cases (keys of ``results.json``):

* UCLA DDA on its time-optimal trajectory at ±10 N·m, the simulated arm with its
  cascade controller (Table 1), motor friction (eq. 35), a 16-bit encoder and ±30 N·m
  actuators: ``dda_no_ps``, ``dda_ps`` (nominal gains), ``dda_opt`` (learned from the
  paper's initial guess Kp = 0.085, Kv = 0.006 without reading the true gains),
  ``dda_ps_fric``, ``dda_opt_fric``;
* AdeptOne with a black-box industrial controller (a velocity-dominated PID, 16 ms
  buffered setpoints, amplifiers at twice the planned torques):
  ``adept_no_ps``, ``adept_opt`` (learned PD gains, the paper's assumption),
  ``adept_table3`` (preshaped with the paper's Table 3 gains read as SI); and the other
  model of the black box, ``adept_stiff_no_ps`` / ``adept_stiff_opt`` (a stiff PID with
  the setpoints streamed one update behind: the paper's no-preshaping observations, but
  a 16 ms transport delay that a PD model cannot preshape away);
* beyond the paper: ``dda_ident`` (identification from one run + refinement) and
  ``dda_transfer`` (parameters learned on the demo path reused on a second path, next
  to ``dda_b_opt``, learning on that path directly).

Outputs in the directory: ``report.md``, ``results.json`` and the figures (see
:mod:`preshape.demo_report`).
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import metrics, paths, preshaping, timeopt
from .controllers import PD, DDACascade
from .exceptions import PreshapeWarning
from .learning import cost_map, learn, transfer
from .identification import identify
from .plants.industrial import adept_controller, adept_stiff_controller
from .plants.simulated import SimulatedPlant, Unmodeled
from .robots import presets
from .trajectory import atomic_write_text

#: The paper's numbers (PAPER.md §5), mm; None where the paper prints none.
PAPER = {
    "dda_no_ps": dict(
        max_geometric_mm=2.35, mean_geometric_mm=0.88, max_tracking_mm=5.70, mean_tracking_mm=2.16
    ),
    "dda_ps": dict(max_geometric_mm=0.87, mean_geometric_mm=0.37),
    "dda_opt": dict(mean_geometric_mm=0.23),
    "dda_ps_fric": dict(max_geometric_mm=0.49, mean_geometric_mm=0.13),
    "dda_opt_fric": dict(mean_geometric_mm=0.07, mean_tracking_mm=0.11),
    "adept_no_ps": dict(max_tracking_mm=86.9),
    "adept_opt": dict(max_tracking_mm=4.25),  # and "the geometric error was about 2 mm"
}
PAPER_TABLE2 = {"kp": [0.037, 0.0098], "kv": [0.00055, 0.000035]}
PAPER_TABLE3 = {"kp": [34.42, 0.52], "kv": [203.47, 197.95]}
PAPER_INITIAL = {"kp": [0.085, 0.085], "kv": [0.006, 0.006]}
#: Unmodeled dynamics of the simulated DDA beyond those the paper names (friction,
#: encoder, saturation): the driver's current loop as a first-order lag (about 300 Hz)
#: and one sample of computation delay in the 1 kHz host loop (read the encoder,
#: compute, write the D/A). They are why learned gains beat the nominal ones (OPT < PS).
DDA_CURRENT_LAG = 5e-4
DDA_DELAY = 1
#: The desired trajectory is sampled this many times per control period: the interval
#: averages of the nominal torque that preshaping holds are then accurate at switches.
OVERSAMPLE = 10


@dataclass(frozen=True)
class DemoConfig:
    """Resolution of the demo; ``quick`` keeps every case and key.

    Attributes
    ----------
    quick : bool
        Whether this is the quick configuration (coarser grid, fewer runs).
    n_grid : int
        Grid points of each time-optimal solve.
    budget : int
        Learning budget of each learned case: plant runs.
    map_n : int
        Cost-map resolution: ``map_n x map_n`` runs over (Kp, Kv) (Fig. 8).
    dt : float
        Control period, s.
    """

    quick: bool
    n_grid: int
    budget: int
    map_n: int
    dt: float = 1e-3

    @classmethod
    def make(cls, quick: bool) -> DemoConfig:
        """The quick or the full configuration.

        Parameters
        ----------
        quick : bool
            True: 400 grid points, budget 10, 7x7 cost map; False: 1000, 15 and 15x15.

        Returns
        -------
        DemoConfig
        """
        return (
            cls(quick=True, n_grid=400, budget=10, map_n=7)
            if quick
            else cls(quick=False, n_grid=1000, budget=15, map_n=15)
        )


class Progress:
    """Step lines with the elapsed time on stderr.

    Call it with a message to print ``[elapsed s] message``.

    Parameters
    ----------
    stream : file-like, optional
        Where the lines go (default ``sys.stderr``); the clock starts at construction.
    """

    def __init__(self, stream=sys.stderr):
        self.t0 = time.perf_counter()
        self.stream = stream

    def __call__(self, msg: str) -> None:
        print(f"[{time.perf_counter() - self.t0:6.1f} s] {msg}", file=self.stream, flush=True)


def dda_plant(robot) -> SimulatedPlant:
    """The simulated DDA: cascade of Table 1 with the unmodeled dynamics of issue 3.

    Parameters
    ----------
    robot : Robot
        The DDA arm simulated as the true robot (e.g. ``presets.dda()``).

    Returns
    -------
    SimulatedPlant
        With motor friction, a 16-bit encoder, ±30 N·m actuators, the current lag
        :data:`DDA_CURRENT_LAG` and :data:`DDA_DELAY` samples of delay; 0.1 s settle.
    """
    return SimulatedPlant(
        robot,
        DDACascade.paper(),
        unmodeled=Unmodeled(
            friction=presets.dda_friction(),
            counts_per_rev=presets.DDA_COUNTS_PER_REV,
            tau_limit=np.full(2, presets.DDA_TAU_REAL),
            current_lag=DDA_CURRENT_LAG,
            delay=DDA_DELAY,
        ),
        settle=0.1,
        warn=False,
    )


def _case(run, desired, robot, path, *, trials, counts=None, **extra) -> dict:
    m = metrics.evaluate(run, desired, robot=robot, path=path, counts_per_rev=counts).to_dict()
    m["trials"] = int(trials)
    m["saturation_events"] = run.meta.get("events", [])  # torque saturation, clipping
    m.update(extra)
    return m


def _learned_case(res, plant, desired, robot, path, *, friction=None, counts=None, **extra):
    """Run the learned reference; ``(run, case)`` with the learned gains in the case."""
    run = plant.run(res.reference(desired, friction=friction))
    case = _case(
        run,
        desired,
        robot,
        path,
        trials=res.trials_used,
        counts=counts,
        kp=res.params["kp"].tolist(),
        kv=res.params["kv"].tolist(),
        fell_back=res.fell_back.tolist(),
        learning_messages=list(res.messages),
        **extra,
    )
    return run, case


def run_demo(out: Path, quick: bool = False, progress: Progress | None = None) -> dict:
    """Run every case, write report, results and figures into ``out``. Returns the results.

    Parameters
    ----------
    out : path-like
        Output directory (created if missing).
    quick : bool, optional
        Use the quick configuration (:meth:`DemoConfig.make`).
    progress : Progress, optional
        Receives the step lines (default: a new :class:`Progress` on stderr).

    Returns
    -------
    dict
        The content of ``results.json``: configuration, per-case metrics, the paper's
        numbers and the learning logs.
    """
    from . import demo_report

    cfg = DemoConfig.make(quick)
    say = progress or Progress()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cases: dict[str, dict] = {}
    data: dict[str, object] = {"config": cfg}

    # ------------------------------------------------------------------ DDA
    robot, path = presets.dda(), paths.dda_path()
    say(
        f"DDA: time-optimal trajectory along the {path.length:.3f} m path ({cfg.n_grid} grid points, ±10 N·m)"
    )
    plan = timeopt.solve(robot, path, n_grid=cfg.n_grid, friction=False)
    desired = plan.trajectory(cfg.dt / OVERSAMPLE)
    say(f"DDA: minimum time {plan.duration:.4f} s (paper 1.173 s)")
    plant = dda_plant(robot)
    counts = presets.DDA_COUNTS_PER_REV
    nominal = DDACascade.paper()
    fric = presets.dda_friction()
    runs = {}

    say("DDA: NO PS (reference = desired trajectory)")
    runs["dda_no_ps"] = base = plant.run(desired)
    cases["dda_no_ps"] = _case(base, desired, robot, path, trials=1, counts=counts)

    say("DDA: PS (preshaping with the nominal gains of Table 1)")
    runs["dda_ps"] = plant.run(preshaping.preshape(desired, nominal).trajectory)
    cases["dda_ps"] = _case(runs["dda_ps"], desired, robot, path, trials=1, counts=counts)

    say("DDA: PS/FRIC (nominal gains, friction model eq. 35 added to the nominal torques)")
    runs["dda_ps_fric"] = plant.run(preshaping.preshape(desired, nominal, friction=fric).trajectory)
    cases["dda_ps_fric"] = _case(runs["dda_ps_fric"], desired, robot, path, trials=1, counts=counts)

    # The learning template carries the paper's initial guess, never the true gains.
    template = DDACascade(kp=np.array(PAPER_INITIAL["kp"]), kv=np.array(PAPER_INITIAL["kv"]))
    learned = {}
    for key, friction in (("dda_opt", None), ("dda_opt_fric", fric)):
        say(
            f"DDA: {'OPT/FRIC' if friction else 'OPT'} (gradient search from Kp = 0.085, Kv = 0.006, "
            f"budget {cfg.budget} runs)"
        )
        res = learn(
            plant,
            desired,
            template,
            initial=PAPER_INITIAL,
            budget=cfg.budget,
            friction=friction,
            baseline=base,
            progress=True,
        )
        learned[key] = res
        runs[key], cases[key] = _learned_case(
            res, plant, desired, robot, path, friction=friction, counts=counts
        )

    say("DDA (beyond the paper): identification from the NO PS run, then refinement")
    ident = identify(base, desired, template, robot=robot)
    res_id = learn(
        plant, desired, template, initial=ident, budget=3, friction=fric, baseline=base, progress=True
    )
    runs["dda_ident"], cases["dda_ident"] = _learned_case(
        res_id,
        plant,
        desired,
        robot,
        path,
        friction=fric,
        counts=counts,
        identified_kp=np.asarray(ident.params["kp"]).tolist(),
        identified_kv=np.asarray(ident.params["kv"]).tolist(),
    )

    say("DDA (beyond the paper): parameters learned on the demo path reused on a second path")
    path_b = paths.dda_path_b()
    plan_b = timeopt.solve(robot, path_b, n_grid=cfg.n_grid, friction=False)
    desired_b = plan_b.trajectory(cfg.dt / OVERSAMPLE)
    base_b = plant.run(desired_b)
    tr = transfer(
        learned["dda_opt_fric"],
        desired_b,
        plant,
        structure=template,
        budget=cfg.budget,
        friction=fric,
        baseline=base_b,
        progress=True,
    )
    run_tr = plant.run(learned["dda_opt_fric"].reference(desired_b, friction=fric))
    run_b = plant.run(tr.learned_b.reference(desired_b, friction=fric))
    cases["dda_b_no_ps"] = _case(base_b, desired_b, robot, path_b, trials=1, counts=counts)
    cases["dda_transfer"] = _case(
        run_tr, desired_b, robot, path_b, trials=0, counts=counts, cost_ratio_vs_learned_on_b=tr.total_ratio
    )
    cases["dda_b_opt"] = _case(
        run_b, desired_b, robot, path_b, trials=tr.learned_b.trials_used, counts=counts
    )

    say(f"DDA: cost map of joint 1 over (Kp, Kv), {cfg.map_n}x{cfg.map_n} runs (Fig. 8)")
    kp_v = np.geomspace(0.012, 0.2, cfg.map_n)
    kv_v = np.geomspace(1.5e-4, 1.5e-2, cfg.map_n)
    cmap = cost_map(plant, desired, template, 0, kp_v, kv_v, others=nominal)

    # -------------------------------------------------------------- AdeptOne
    adept = presets.adept_one()
    apath = paths.adept_path()
    say(f"AdeptOne: time-optimal trajectory along the {apath.length:.3f} m line")
    aplan = timeopt.solve(adept, apath, n_grid=cfg.n_grid, friction=False)
    adesired = aplan.trajectory(cfg.dt / OVERSAMPLE)
    amp = 2.0 * adept.limits.tau_max   # amplifier peak: headroom above the plan
    atemplate = PD(kp=np.ones(2), kv=np.ones(2), dt=cfg.dt)
    ares = {}
    for key, ctrl, what in (
        ("adept", adept_controller(adept, tau_max=amp), "velocity-dominated PID, buffered setpoints"),
        ("adept_stiff", adept_stiff_controller(adept), "the other model: stiff PID, streamed setpoints"),
    ):
        aplant = SimulatedPlant(adept, ctrl, settle=0.2, warn=False)
        say(f"AdeptOne ({what}): no preshaping")
        runs[f"{key}_no_ps"] = abase = aplant.run(adesired)
        cases[f"{key}_no_ps"] = _case(abase, adesired, adept, apath, trials=1)
        say(f"AdeptOne ({what}): PD gains learned from runs (black-box controller, budget {cfg.budget})")
        # the paper "optimized the gains to reduce the tracking error in the task space"
        ares[key] = learn(aplant, adesired, atemplate, initial="from_run", budget=cfg.budget,
                          baseline=abase, progress=True, task_robot=adept)
        runs[f"{key}_opt"], cases[f"{key}_opt"] = _learned_case(ares[key], aplant, adesired, adept, apath)
        if key == "adept":
            say("AdeptOne: preshaping with the paper's Table 3 gains (read as SI)")
            t3 = PD(kp=PAPER_TABLE3["kp"], kv=PAPER_TABLE3["kv"], dt=cfg.dt)
            with warnings.catch_warnings(record=True) as caught:   # its slow modes do not settle
                warnings.simplefilter("always", PreshapeWarning)
                run_t3 = aplant.run(preshaping.preshape(adesired, t3).trajectory)
            cases["adept_table3"] = _case(run_t3, adesired, adept, apath, trials=1, **PAPER_TABLE3,
                                          warnings=[str(w.message) for w in caught])

    results = {
        "config": {"quick": cfg.quick, "n_grid": cfg.n_grid, "budget": cfg.budget, "dt": cfg.dt},
        "dda": {
            "duration_s": plan.duration,
            "path_length_m": path.length,
            "peak_tip_speed_m_s": float(
                np.max(np.linalg.norm(robot.tool_velocity(desired.q, desired.qd), axis=1))
            ),
        },
        "adept": {"duration_s": aplan.duration, "path_length_m": apath.length,
                  "amplifier_limit_nm": amp.tolist()},
        "cases": cases,
        "paper": PAPER,
        "paper_table2": PAPER_TABLE2,
        "paper_table3": PAPER_TABLE3,
        "transfer_ratio": tr.total_ratio,
        "learning": {
            k: v.to_dict()
            for k, v in {**learned, "dda_ident": res_id, "adept_opt": ares["adept"],
                                 "adept_stiff_opt": ares["adept_stiff"]}.items()
        },
    }
    atomic_write_text(out / "results.json", json.dumps(results, indent=1, default=_json))
    data.update(
        robot=robot,
        path=path,
        plan=plan,
        desired=desired,
        runs=runs,
        learned=learned,
        cmap=cmap,
        adept=adept,
        apath=apath,
        adesired=adesired,
        ares=ares["adept"],
        nominal=nominal,
        results=results,
    )
    say("writing figures and report")
    demo_report.write(out, data)
    say(f"done: {out / 'report.md'}")
    return results


def _json(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)
