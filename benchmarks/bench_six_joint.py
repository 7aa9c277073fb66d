"""Benchmark: learned preshaping of a six-joint arm along a Cartesian line (issue 11, item 7).

Plant: the shipped UR5e-class arm in MuJoCo (``preshape/data/ur5e.xml``: position servos
kp 2000 / 500 N·m/rad, kv 400 / 100 N·m·s/rad, ``implicitfast``, 2 ms), scenario
``examples/scenarios/ur5e_line.toml``: the flange along a 0.35 m line with its orientation
fixed, time-optimal at 40 % of the actuators' force range with the servo's reference
within 95 % of the rated joint speeds (pi rad/s; ``reference_speed_fraction``), sampled at
0.2 ms.

Learning: ``preshape.learning.learn`` with a ``PositionServo`` structure whose law is the
plant's (``feedback="forward"``, from the integrator: structure, not gains), starting from
3x the true gains; the search never reads them (its template carries unit gains). Budget 10
plant runs, the run without preshaping included; the robot model (Pinocchio, from the same
file) gives the rest torque under gravity.

Anchor, beside the learned figure in the same process: the reference preshaped with the
exact gains (the oracle, what a perfect identification would give), and the run without
preshaping; and, to show what the law costs, the same learning with the explicit servo law
(``feedback="sampled"``, what one would assume without reading the integrator). Every
MuJoCo run made here is counted for saturation events (``run.meta["events"]``: ctrl
clipping, force saturation).

Figures (mean over the motion, ``preshape.metrics.evaluate``): ``reduction_mean_joint`` =
1 - (mean |e| over joints and samples, learned) / (the same without preshaping);
``reduction_tool_mean`` the same for the mean tool tracking error; ``oracle_ratio`` =
learned / exact-gains mean tool tracking error; ``plant_runs`` = runs the learning used.

Run: ``.venv/bin/python benchmarks/bench_six_joint.py [--path arc]``. Last line: one JSON
object.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from preshape import metrics, preshaping, scenario
from preshape.controllers import PositionServo
from preshape.learning import LearnOptions, learn

ROOT = Path(__file__).resolve().parents[1]
FACTOR = 3.0


def counted(plant, events: list):
    """``plant`` with every run's events appended to ``events`` (the runs are unchanged)."""
    run = plant.run

    def run_and_count(reference):
        out = run(reference)
        events.extend(out.meta["events"])
        return out

    plant.run = run_and_count
    return plant


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--path", choices=("line", "arc"), default="line")
    args = parser.parse_args()
    t_start = time.time()
    sc = scenario.load(ROOT / "examples" / "scenarios" / f"ur5e_{args.path}.toml")
    robot, path = sc.robot, sc.path
    events: list = []
    plant = counted(sc.plant(), events)
    true = plant.position_servo()                 # the oracle only; learning never sees it
    plan = sc.plan()
    desired = plan.trajectory(sc.dt)              # 0.2 ms: exact interval-average torques
    peak = np.round(np.abs(desired.qd).max(axis=0), 2).tolist()
    print(f"UR5e {args.path}: {path.length:.3f} m in {plan.duration:.4f} s, peak joint speeds {peak} "
          f"rad/s (rated {robot.limits.qd_max[0]:.3g}), planning torques "
          f"{np.round(sc.plan_limits[0].limits(robot)[1], 3).tolist()} N·m")

    structure = PositionServo(np.ones(6), np.ones(6), dt=plant.dt, feedback=plant.feedback)
    initial = {"kp": FACTOR * true.kp, "kv": FACTOR * true.kv}
    t0 = time.time()
    result = learn(plant, desired, structure, initial=initial, budget=10, robot=robot,
                   options=LearnOptions(progress=False))
    t_learn = time.time() - t0

    def evaluate(reference):
        return metrics.evaluate(plant.run(reference), desired, robot=robot, path=path)

    m = {"no preshaping": evaluate(desired),
         "exact gains (oracle)": evaluate(preshaping.preshape(desired, true, robot=robot,
                                                                allow_out_of_limits=True).trajectory),
         "learned": evaluate(result.reference(desired, robot=robot))}
    for label, mm in m.items():
        joint = np.round(1e3 * mm.joint_mean_rad, 4).tolist()
        print(f"{label:>22}: joint mean |e| {joint} mrad; tool tracking mean {mm.mean_tracking_mm:.4f} mm "
              f"(max {mm.max_tracking_mm:.4f}), geometric mean {mm.mean_geometric_mm:.4f} mm, orientation "
              f"mean {mm.mean_orientation_mrad:.4f} mrad")
    print(f"learned / true kp {np.round(result.params['kp'] / true.kp, 4).tolist()}, kv "
          f"{np.round(result.params['kv'] / true.kv, 4).tolist()} in {result.trials_used} plant runs "
          f"({t_learn:.1f} s); fell back: {result.fell_back.astype(int).tolist()}")
    # the explicit law (what one assumes without reading the integrator): learning absorbs
    # part of the mismatch into the gains, the rest stays
    explicit = learn(plant, desired, PositionServo(np.ones(6), np.ones(6), dt=plant.dt), initial=initial,
                     budget=10, robot=robot, options=LearnOptions(progress=False))
    me = evaluate(explicit.reference(desired, robot=robot))
    kv_ratio = np.round(explicit.params["kv"] / true.kv, 3).tolist()
    print(f"{'learned, sampled law':>22}: tool tracking mean {me.mean_tracking_mm:.4f} mm, orientation "
          f"mean {me.mean_orientation_mrad:.4f} mrad; kv / true {kv_ratio} in {explicit.trials_used} "
          "plant runs")
    n0, ml, mo = m["no preshaping"], m["learned"], m["exact gains (oracle)"]
    runs = result.trials_used + explicit.trials_used + 4
    print(f"MuJoCo runs made: {runs}, saturation events: {len(events)}"
          + (f" {events}" if events else ""))
    print(f"wall time {time.time() - t_start:.1f} s")
    print(json.dumps({
        "path": args.path,
        "reduction_mean_joint": round(1.0 - float(ml.joint_mean_rad.mean() / n0.joint_mean_rad.mean()), 6),
        "reduction_tool_mean": round(1.0 - ml.mean_tracking_mm / n0.mean_tracking_mm, 6),
        "plant_runs": result.trials_used,
        "oracle_ratio": round(ml.mean_tracking_mm / mo.mean_tracking_mm, 4),
        "saturation_events": len(events),
        "tool_mean_mm": {"no_preshaping": round(n0.mean_tracking_mm, 4),
                         "oracle": round(mo.mean_tracking_mm, 5), "learned": round(ml.mean_tracking_mm, 5)},
        "orientation_mean_mrad": {"no_preshaping": round(n0.mean_orientation_mrad, 4),
                                  "oracle": round(mo.mean_orientation_mrad, 5),
                                  "learned": round(ml.mean_orientation_mrad, 5)},
        "kp_over_true": [round(float(v), 4) for v in result.params["kp"] / true.kp],
        "tool_mean_mm_sampled_law": round(me.mean_tracking_mm, 5),
    }))


if __name__ == "__main__":
    main()
