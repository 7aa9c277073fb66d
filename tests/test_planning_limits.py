"""Planning limits apart from hardware limits: a scenario's [plan] fractions and limits,
and the headroom they leave for the preshaped reference on the shipped examples."""

from pathlib import Path

import numpy as np
import pytest

from preshape import scenario
from preshape.exceptions import ScenarioError
from preshape.preshaping import preshape
from preshape.scenario.builders import build_controller
from preshape.scenario.fields import Fields
from preshape.timeopt.constraints import (DEFAULT_HEADROOM, JointAccelerationLimit,
                                          JointTorqueLimit, JointVelocityLimit, ToolSpeedLimit)

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "examples" / "scenarios"
TWO_LINK = (SCEN / "two_link_line.toml").read_text()


def _load(tmp_path, plan_lines, limits="tau_max = [60.0, 25.0]\nqd_max = [8.0, 8.0]"):
    text = TWO_LINK.replace("tau_max = [60.0, 25.0]", limits)
    text = text.replace("n_grid = 1000", "n_grid = 400\n" + plan_lines)
    p = tmp_path / "s.toml"
    p.write_text(text)
    return scenario.load(p)


def _kinds(sc):
    return {type(c): c for c in sc.plan_limits}


def test_default_fractions_of_the_hardware_limits(tmp_path):
    sc = _load(tmp_path, "")
    cons = _kinds(sc)
    lo, hi = cons[JointTorqueLimit].limits(sc.robot)
    assert np.allclose(hi, DEFAULT_HEADROOM["torque_fraction"] * np.array([60.0, 25.0]))
    assert np.allclose(lo, -hi)
    vmax = cons[JointVelocityLimit].limits(sc.robot)
    assert np.allclose(vmax, DEFAULT_HEADROOM["velocity_fraction"] * 8.0)
    res = sc.plan()
    tr = res.trajectory(1e-4)
    # the plan keeps to the planning limits, below the hardware ones
    assert np.abs(tr.qd).max() <= vmax[0] * (1 + 1e-6)
    assert np.all(res.tau_max <= hi * (1 + 1e-12))
    assert sc.robot.limits.tau_max.tolist() == [60.0, 25.0]      # the hardware is unchanged


def test_absolute_planning_limits_and_extra_constraints(tmp_path):
    sc = _load(tmp_path, "tau_max = [50.0, 20.0]\nqd_max = [6.0, 7.0]\nqdd_max = 150.0\n"
                         "tool_speed = 2.0")
    cons = _kinds(sc)
    assert np.allclose(cons[JointTorqueLimit].limits(sc.robot)[1], [50.0, 20.0])
    assert np.allclose(cons[JointVelocityLimit].limits(sc.robot), [6.0, 7.0])
    assert JointAccelerationLimit in cons and cons[ToolSpeedLimit].v_max == 2.0
    res = sc.plan()
    tr = res.trajectory(1e-4)
    assert np.abs(tr.qdd).max() <= 150.0 * (1 + 1e-6)
    speed = np.linalg.norm(np.einsum("nij,nj->ni", sc.robot.jacobian(tr.q), tr.qd), axis=1)
    assert speed.max() <= 2.0 * (1 + 1e-6)
    names = {name for _, _, name in res.active_constraints()}
    assert any(n.startswith("acceleration") or n == "tool speed" for n in names)


@pytest.mark.parametrize("lines, field, words", [
    ("torque_fraction = 1.2", "plan.torque_fraction", "fraction in (0, 1]"),
    ("velocity_fraction = 0", "plan.velocity_fraction", "> 0"),
    ("tau_max = [70.0, 20.0]", "plan.tau_max", "joint 1 plans at 70 N·m, beyond its hardware"),
    ("qd_max = [6.0, 9.0]", "plan.qd_max", "joint 2 plans at 9 rad/s, beyond its hardware"),
    ("tau_max = [50.0, 20.0]\ntorque_fraction = 0.9", "plan.torque_fraction", "not both"),
    ("qdd_max = [10.0, -1.0]", "plan.qdd_max", "joint 2 is -1, must be > 0"),
    ("tool_speed = -1.0", "plan.tool_speed", "> 0"),
    ("speed_fraction = 0.5", "plan.speed_fraction", "unknown field"),
])
def test_bad_planning_limits_name_the_field(tmp_path, lines, field, words):
    with pytest.raises(ScenarioError) as err:
        _load(tmp_path, lines)
    msg = str(err.value)
    assert field in msg and words in msg and "\n" not in msg


def _controller(sc):
    return build_controller(Fields(sc.plant_table["controller"], "plant.controller", sc.source),
                            sc.robot.n_joints, sc.dt)


@pytest.mark.parametrize("name", ["two_link_line", "pinocchio_serial3", "mujoco_two_link"])
def test_defaults_keep_the_preshaped_run_within_the_hardware(name):
    """Planned with the default headroom, the reference shaped for the plant's own
    controller stays within the hardware limits and so does the torque the plant applies;
    planned at the full limits, the applied torque exceeds them (the headroom is needed)."""
    if name == "mujoco_two_link":
        pytest.importorskip("mujoco")
    if name == "pinocchio_serial3":
        pytest.importorskip("pinocchio")
    sc = scenario.load(SCEN / f"{name}.toml")
    ctrl = sc.controller_model() or _controller(sc)
    plant = sc.plant()
    hw = sc.robot.limits

    def applied(plan):
        ref = preshape(plan, ctrl, robot=sc.robot)          # raises beyond the hardware limits
        assert not ref.report["violations"]
        run = plant.run(ref.trajectory)
        return float(np.max(np.abs(run.tau) / hw.tau_max))

    assert applied(sc.plan()) < 1.0
    from preshape.timeopt import solve
    full = solve(sc.robot, sc.path, n_grid=sc.n_grid, friction=sc.plan_friction,
                 constraints=[JointTorqueLimit(fraction=1.0), JointVelocityLimit(fraction=1.0)])
    assert applied(full) > 1.0


@pytest.mark.parametrize("name", ["ur5e_line", "ur5e_arc"])
def test_servo_scenarios_plan_a_reference_within_the_rated_speed(name):
    """The UR5e scenarios' reference_speed_fraction: the reference their position servo
    needs stays within the rated joint speeds (no --allow-out-of-limits); their plain
    time-optimal plan needs one far faster (the limit is needed)."""
    pytest.importorskip("pinocchio")
    from preshape.exceptions import LimitError
    from preshape.timeopt import solve
    from preshape.timeopt.third_order import ServoReferenceSpeedLimit

    sc = scenario.load(SCEN / f"{name}.toml")
    assert ServoReferenceSpeedLimit in _kinds(sc)
    ctrl = sc.controller_model()
    ref = preshape(sc.desired(), ctrl, robot=sc.robot)      # raises beyond the hardware limits
    assert np.max(np.abs(ref.trajectory.qd) / sc.robot.limits.qd_max) < 1.0
    plain = [c for c in sc.plan_limits if not isinstance(c, ServoReferenceSpeedLimit)]
    bang = solve(sc.robot, sc.path, n_grid=sc.n_grid, friction=sc.plan_friction, constraints=plain)
    with pytest.raises(LimitError, match="reference velocity"):
        preshape(bang.trajectory(sc.dt), ctrl, robot=sc.robot)


@pytest.mark.parametrize("lines, words", [
    ("reference_speed_fraction = 1.5", "fraction in (0, 1]"),
    ("reference_speed_fraction = 0.9", "needs a [preshape] controller of type 'servo'"),
])
def test_reference_speed_fraction_needs_a_servo_and_a_fraction(tmp_path, lines, words):
    with pytest.raises(ScenarioError) as err:
        _load(tmp_path, lines)
    msg = str(err.value)
    assert "plan.reference_speed_fraction" in msg and words in msg and "\n" not in msg
