#!/usr/bin/env python
"""07 - A six-joint industrial arm along Cartesian tool paths, through the command line.

The shipped UR5e-class arm (``preshape/data/ur5e.xml``: MuJoCo position servos under the
``implicitfast`` integrator at 2 ms, the UR e-Series' 500 Hz) moves its flange along a
straight line and a circular arc with its orientation fixed, as fast as the planning
torques (40 % of the actuators' force range) allow with the servo's reference within 95 %
of the rated joint speeds (pi rad/s; ``docs/scenario.md`` says why). For each path
(``examples/scenarios/ur5e_line.toml``, ``ur5e_arc.toml``) it runs the command line::

    preshape plan  SCENARIO --out plan.csv                      # time-optimal along the path
    preshape run   SCENARIO --reference plan.csv --out run0.csv # MuJoCo, no preshaping
    preshape shape plan.csv --controller SERVO --out ref.csv    # the servo MuJoCo runs
    preshape run   SCENARIO --reference ref.csv --out run.csv
    preshape learn SCENARIO --out learned.json                  # from 3x the true gains
    preshape shape plan.csv --controller learned.json --out ref_learned.csv
    preshape run   SCENARIO --reference ref_learned.csv --out run_learned.csv --plot run.png

``SERVO`` is the servo law of the model's integrator (``MujocoPlant.position_servo()``:
``feedback=forward``, the velocity term integrated implicitly). Prints the mean tool
tracking and orientation errors of the three runs, the learned gains against the true
ones, and MuJoCo's saturation events (none). Writes every file, and a 3-D figure of the
path with the errors over time, to ``--out`` (default: a temporary directory).

Run::

    python examples/07_ur5e_tool_path.py [--out DIR]
"""

import argparse
import contextlib
import io
import json
import tempfile
from pathlib import Path

import numpy as np

from preshape import scenario
from preshape.cli import main as preshape_cli

SCENARIOS = Path(__file__).resolve().parent / "scenarios"


def cli(*args: str) -> str:
    """Run one ``preshape`` command in this process; its output, or an error."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = preshape_cli([str(a) for a in args])
    if status != 0 or "warning" in err.getvalue():
        raise SystemExit(f"preshape {' '.join(map(str, args))} failed ({status}):\n{err.getvalue()}")
    return out.getvalue()


def servo_spec(sc) -> str:
    """The ``--controller`` value of the plant's own servo law."""
    servo = sc.plant().position_servo()
    gains = ":".join(f"{k}={','.join(f'{v:g}' for v in getattr(servo, k))}" for k in ("kp", "kv"))
    return f"servo:{gains}:dt={servo.dt:g}:feedback={servo.feedback}"


def one_path(name: str, out: Path) -> dict:
    scen = SCENARIOS / f"ur5e_{name}.toml"
    sc = scenario.load(scen)
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    plan, ref, ref_l = d / "plan.csv", d / "ref.csv", d / "ref_learned.csv"
    planned = cli("plan", scen, "--out", plan)       # "planned NAME: duration ... -> FILE"
    print(f"{name}: {sc.path.length:.3f} m, {planned.split(': ', 1)[1].split(' ->')[0]}")
    cli("run", scen, "--reference", plan, "--out", d / "run0.csv")
    cli("shape", plan, "--controller", servo_spec(sc), "--out", ref)
    cli("run", scen, "--reference", ref, "--out", d / "run.csv")
    cli("learn", scen, "--out", d / "learned.json", "--quiet")
    cli("shape", plan, "--controller", d / "learned.json", "--out", ref_l)
    cli("run", scen, "--reference", ref_l, "--out", d / "run_learned.csv", "--plot", d / "run.png")
    rows = {"without preshaping": "run0", "preshaped, true servo": "run",
            "preshaped, learned gains": "run_learned"}
    errors = {}
    for label, stem in rows.items():
        m = json.loads((d / f"{stem}.metrics.json").read_text())
        errors[label] = m["mean_tracking_mm"]
        print(f"{name}, {label:>24}: mean tracking error {m['mean_tracking_mm']:9.4f} mm, max "
              f"{m['max_tracking_mm']:8.3f} mm, orientation {m['mean_orientation_mrad']:8.4f} mrad")
    learned = json.loads((d / "learned.json").read_text())
    true = sc.plant().position_servo()
    ratio = np.asarray(learned["params"]["kp"]) / true.kp
    print(f"{name}: learned kp / true kp {np.round(ratio, 3).tolist()} in {learned['trials_used']} "
          f"MuJoCo runs; saturation events: none (a warning would have stopped this example)")
    return errors


def main(out: Path) -> None:
    results = {name: one_path(name, out) for name in ("line", "arc")}
    for name, e in results.items():
        print(f"{name}: learned preshaping leaves "
              f"{100 * e['preshaped, learned gains'] / e['without preshaping']:.3f} % of the mean "
              "tool tracking error")
    print(f"wrote plans, references, runs, metrics and figures (run.png) under {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default: a new temporary directory)")
    args = parser.parse_args()
    main(args.out or Path(tempfile.mkdtemp(prefix="preshape-07-")))
