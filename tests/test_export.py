"""Export for real controllers through the command line: ``shape --format ros2 --rate HZ``,
``run --reference`` and ``--out`` in ROS 2 YAML, ``learn --baseline`` and ``load_run``
reading recorded runs in CSV, JSON and ROS 2 YAML (round trips)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from preshape import Trajectory, load_run
from preshape.cli import main
from preshape.exceptions import TrajectoryFileError

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "examples" / "scenarios"
SERIAL3 = SCEN / "pinocchio_serial3.toml"
TWO_LINK = SCEN / "two_link_line.toml"
PD3 = "pd:kp=900,600,200:kv=40,25,8:dt=0.001"


@pytest.fixture(scope="module")
def serial3(tmp_path_factory):
    pytest.importorskip("pinocchio")
    d = tmp_path_factory.mktemp("serial3")
    plan = d / "plan.csv"
    assert main(["plan", str(SERIAL3), "--out", str(plan), "--dt", "0.0001"]) == 0
    return d, plan


def test_shape_writes_a_follow_joint_trajectory_goal_at_a_fixed_rate(serial3, capsys):
    yaml = pytest.importorskip("yaml")   # the YAML 1.1 reader of ROS 2's tools, as the reference
    from preshape.robots import PinocchioRobot

    d, plan = serial3
    ref_csv, ref_yaml = d / "ref.csv", d / "ref.yaml"
    assert main(["shape", str(plan), "--controller", PD3, "--out", str(ref_csv)]) == 0
    assert main(["shape", str(plan), "--controller", PD3, "--scenario", str(SERIAL3),
                 "--format", "ros2", "--rate", "500", "--out", str(ref_yaml)]) == 0
    err = capsys.readouterr().err
    assert "--rate 500 Hz: the reference was preshaped for a controller that samples every 0.001 s" in err
    goal = yaml.safe_load(ref_yaml.read_text())
    msg = goal["trajectory"]
    # joint names from the robot model (the MJCF's joints, as Pinocchio reads them)
    model = PinocchioRobot.from_mjcf(ROOT / "src/preshape/data/serial3.xml", qd_max=3.0).model
    assert msg["joint_names"] == list(model.names)[1:]
    t = np.array([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9
                  for p in msg["points"]])
    ns = np.array([p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"]
                   for p in msg["points"]])
    assert (np.diff(ns) == 2_000_000).all() and ns[0] == 0    # 500 Hz, exactly
    full = Trajectory.load(ref_csv)                            # the reference at its own 1 ms
    assert t[-1] >= full.t[-1] > t[-2]                          # the last sample, the goal, kept
    # the 500 Hz samples are the 1 ms reference's own samples (every second one)
    q = np.array([p["positions"] for p in msg["points"]])
    np.testing.assert_array_equal(q[:-1], full.q[: 2 * len(q) - 2: 2])
    np.testing.assert_array_equal(q[-1], full.q[-1])
    assert all(p["effort"] == [] for p in msg["points"])


def test_rate_at_the_controller_period_changes_nothing(serial3):
    d, plan = serial3
    a, b = d / "a.csv", d / "b.yaml"
    assert main(["shape", str(plan), "--controller", PD3, "--out", str(a)]) == 0
    assert main(["shape", str(plan), "--controller", PD3, "--rate", "1000", "--out", str(b)]) == 0
    ta, tb = Trajectory.load(a), Trajectory.load(b)
    assert ta.n_samples == tb.n_samples
    np.testing.assert_array_equal(tb.q, ta.q)
    np.testing.assert_array_equal(tb.qd, ta.qd)
    assert np.max(np.abs(tb.t - ta.t)) <= 0.5e-9
    # the plan's joint names travel in its CSV (# joint_names) to the reference
    assert tb.meta["joint_names"] == ["j1", "j2", "j3"]


def test_run_reads_a_ros2_reference_and_writes_a_ros2_run(serial3):
    d, plan = serial3
    ref_csv, ref_yaml = d / "r.csv", d / "r.yaml"
    assert main(["shape", str(plan), "--controller", PD3, "--out", str(ref_csv)]) == 0
    assert main(["shape", str(plan), "--controller", PD3, "--out", str(ref_yaml)]) == 0
    runs = {}
    for name, ref, out in [("csv", ref_csv, d / "run.csv"), ("yaml", ref_yaml, d / "run.yaml")]:
        assert main(["run", str(SERIAL3), "--reference", str(ref), "--desired", str(plan),
                     "--out", str(out)]) == 0
        runs[name] = Trajectory.load(out)
    # the same reference (to the ns of time_from_start), so the same run
    np.testing.assert_allclose(runs["yaml"].q, runs["csv"].q, rtol=0, atol=1e-12)
    m_csv = json.loads((d / "run.metrics.json").read_text())
    assert m_csv["mean_tracking_mm"] > 0
    # a recorded run in any of the formats, read back by load_run
    a = load_run(d / "run.csv", n_joints=3, dt=0.001)
    b = load_run(d / "run.yaml", n_joints=3, dt=0.001)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.t, b.t)   # both on k * dt


@pytest.mark.parametrize("ext", [".csv", ".json", ".yaml"])
def test_load_run_round_trip(tmp_path, ext):
    rng = np.random.default_rng(5)
    dt, n = 0.002, 300
    t = dt * np.arange(n)
    q = np.cumsum(rng.normal(size=(n, 2)), axis=0) * 1e-3
    run = Trajectory(t, q, np.gradient(q, dt, axis=0), tau=rng.normal(size=(n, 2)))
    path = tmp_path / f"run{ext}"
    run.save(path)
    back = load_run(path, n_joints=2, dt=dt)
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.qd, run.qd)
    np.testing.assert_allclose(back.t, run.t, rtol=0, atol=1e-15)
    if ext == ".yaml":   # a JointTrajectory point gives velocities or efforts, not both
        assert back.tau is None
    else:
        np.testing.assert_array_equal(back.tau, run.tau)
    # jittered time stamps (a robot's log): resampled onto k * dt
    jitter = run.copy(t=t + rng.uniform(0.0, 0.2, n) * dt)
    jpath = tmp_path / f"jitter{ext}"
    jitter.save(jpath)
    with pytest.raises(TrajectoryFileError, match="expected 0"):   # strict: k * dt exactly
        load_run(jpath, n_joints=2, dt=dt)
    res = load_run(jpath, n_joints=2, dt=dt, resample=True)
    assert res.meta["resampled"]["n_samples_in"] == n
    np.testing.assert_allclose(np.diff(res.t), dt, rtol=1e-12)


def test_learn_reads_a_recorded_baseline_run(tmp_path):
    plan, run0 = tmp_path / "plan.csv", tmp_path / "run0.yaml"
    assert main(["plan", str(TWO_LINK), "--out", str(plan)]) == 0
    # the run without preshaping, recorded (here by `run`) in ROS 2 YAML
    assert main(["run", str(TWO_LINK), "--reference", str(plan), "--out", str(run0)]) == 0
    out_a, out_b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["learn", str(TWO_LINK), "--out", str(out_a), "--budget", "4", "--quiet"]) == 0
    assert main(["learn", str(TWO_LINK), "--out", str(out_b), "--budget", "4", "--quiet",
                 "--baseline", str(run0)]) == 0
    a, b = json.loads(out_a.read_text()), json.loads(out_b.read_text())
    log_b = [json.loads(ln) for ln in (tmp_path / "b.trials.jsonl").read_text().splitlines()]
    assert log_b[1]["trial"] == 0 and log_b[1].get("reused") is True   # not run again
    # the recorded run is the plant's own (to the ns of time_from_start): the same learning
    np.testing.assert_allclose(b["cost_baseline"], a["cost_baseline"], rtol=1e-6)
    for name in a["params"]:
        np.testing.assert_allclose(b["params"][name], a["params"][name], rtol=1e-5)


def test_learn_refuses_a_recorded_run_that_ends_early(tmp_path, capsys):
    plan, run0 = tmp_path / "plan.csv", tmp_path / "run0.csv"
    assert main(["plan", str(TWO_LINK), "--out", str(plan)]) == 0
    assert main(["run", str(TWO_LINK), "--reference", str(plan), "--out", str(run0)]) == 0
    short = Trajectory.load(run0)
    k = short.n_samples // 2
    Trajectory(short.t[:k], short.q[:k], short.qd[:k]).save(run0)
    capsys.readouterr()
    assert main(["learn", str(TWO_LINK), "--out", str(tmp_path / "p.json"), "--quiet",
                 "--baseline", str(run0)]) == 2
    err = capsys.readouterr().err
    assert "the recorded run ends at t = " in err and "plus the plant's settle" in err
    assert not (tmp_path / "p.trials.jsonl").exists()   # refused before any trial
