"""[plan] torque_rate and jerk in a scenario: validated, and the plan is the smooth solve."""

from pathlib import Path

import numpy as np
import pytest

from preshape import scenario
from preshape.exceptions import ScenarioError
from preshape.timeopt import SmoothResult, solve
from preshape.timeopt.constraints import JointTorqueLimit
from preshape.timeopt.third_order import JointJerkLimit, JointTorqueRateLimit

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = (ROOT / "examples" / "scenarios" / "two_link_line.toml").read_text()


def _load(tmp_path, plan_lines):
    p = tmp_path / "s.toml"
    p.write_text(TWO_LINK.replace("n_grid = 1000", "n_grid = 200\n" + plan_lines))
    return scenario.load(p)


def test_torque_rate_and_jerk_make_the_plan_smooth(tmp_path):
    sc = _load(tmp_path, "torque_rate = [3000.0, 1500.0]\njerk = 400.0")
    kinds = {type(c): c for c in sc.plan_limits}
    lo, hi = kinds[JointTorqueRateLimit].limits(sc.robot)
    assert hi.tolist() == [3000.0, 1500.0] and lo.tolist() == [-3000.0, -1500.0]
    assert kinds[JointJerkLimit].limits(sc.robot)[1].tolist() == [400.0, 400.0]
    res = sc.plan()
    assert isinstance(res, SmoothResult)
    viol = res.rate_violation(1e-4)
    assert viol["torque rate"] <= 1e-6 and viol["jerk"] <= 1e-6
    assert res.max_violation(1e-4) <= 1e-6
    # an independent look at both limits: differences of the 10 kHz samples
    tr = res.trajectory(1e-4)
    assert np.max(np.abs(np.diff(tr.qdd, axis=0)), axis=0).max() / 1e-4 <= 400.0 * (1 + 1e-6)
    tau = sc.robot.inverse_dynamics(tr.q, tr.qd, tr.qdd, friction=False)
    rate = np.max(np.abs(np.diff(tau, axis=0)), axis=0) / 1e-4
    assert np.all(rate <= np.array([3000.0, 1500.0]) * (1 + 1e-6))
    # the same planning torques as without the third-order limits: only slower
    plain = solve(sc.robot, sc.path, n_grid=200, friction=sc.plan_friction,
                  constraints=[c for c in sc.plan_limits if isinstance(c, JointTorqueLimit)])
    assert res.duration > plain.duration
    assert np.allclose(res.tau_max, plain.tau_max)


@pytest.mark.parametrize("lines, field, words", [
    ("torque_rate = -5.0", "plan.torque_rate", "joint 1 is -5, must be > 0"),
    ("torque_rate = [100.0, 0.0]", "plan.torque_rate", "joint 2 is 0, must be > 0"),
    ("jerk = [100.0]", "plan.jerk", "expected 2 values (one per joint), got 1"),
    ("jerk = \"fast\"", "plan.jerk", "expected a list of numbers"),
])
def test_bad_third_order_limits_name_the_field(tmp_path, lines, field, words):
    with pytest.raises(ScenarioError) as err:
        _load(tmp_path, lines)
    msg = str(err.value)
    assert field in msg and words in msg and "\n" not in msg
