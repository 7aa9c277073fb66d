"""ROS 2 export: a trajectory_msgs/JointTrajectory as a FollowJointTrajectory goal (YAML).

The reference reader is PyYAML, the YAML 1.1 reader that ROS 2's command-line tools
(``ros2 action send_goal``, ``ros2 topic pub``) use to turn YAML into a message; the field
names and types are those of the message definitions (trajectory_msgs/JointTrajectory,
JointTrajectoryPoint, builtin_interfaces/Duration, control_msgs/FollowJointTrajectory).
"""

from __future__ import annotations

import numpy as np
import pytest

from preshape import Trajectory
from preshape.exceptions import InputError, TrajectoryFileError
from preshape.ros2 import duration, joint_trajectory_yaml, parse_joint_trajectory

yaml = pytest.importorskip("yaml")

POINT_FIELDS = {"positions", "velocities", "accelerations", "effort", "time_from_start"}
GOAL_FIELDS = {"trajectory", "multi_dof_trajectory", "path_tolerance", "component_path_tolerance",
               "goal_tolerance", "component_goal_tolerance", "goal_time_tolerance"}


def _random(rng, n=40, nj=6, dt=0.002, qdd=True):
    t = dt * np.arange(n)
    q = rng.normal(size=(n, nj)) * 10.0 ** rng.integers(-6, 3, size=(n, nj))
    qd = rng.normal(size=(n, nj))
    return Trajectory(t, q, qd, rng.normal(size=(n, nj)) if qdd else None)


def test_goal_has_the_message_fields_and_types(tmp_path):
    rng = np.random.default_rng(7)
    traj = _random(rng)
    names = [f"arm_joint_{j}" for j in range(1, 7)]
    path = tmp_path / "goal.yaml"
    traj.to_ros2(path, joint_names=names)
    goal = yaml.safe_load(path.read_text())
    assert set(goal) <= GOAL_FIELDS and "trajectory" in goal
    msg = goal["trajectory"]
    assert set(msg) == {"header", "joint_names", "points"}
    assert msg["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}   # start now
    assert msg["joint_names"] == names
    assert len(msg["points"]) == traj.n_samples
    for k, p in enumerate(msg["points"]):
        assert set(p) == POINT_FIELDS
        assert p["effort"] == []   # positions with velocities: never effort as well
        for key, arr in (("positions", traj.q), ("velocities", traj.qd), ("accelerations", traj.qdd)):
            # float64[] fields: YAML 1.1 must read floats, not strings ("1e-05" would be one)
            assert all(type(x) is float for x in p[key])
            assert p[key] == arr[k].tolist()   # the shortest repr: exact
        d = p["time_from_start"]
        assert set(d) == {"sec", "nanosec"} and all(type(v) is int for v in d.values())
        assert 0 <= d["nanosec"] < 10**9
        assert d["sec"] * 10**9 + d["nanosec"] == round(traj.t[k] * 1e9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_round_trip_within_float_formatting(tmp_path, seed):
    rng = np.random.default_rng(seed)
    traj = _random(rng, n=int(rng.integers(2, 200)), nj=int(rng.integers(1, 8)),
                   dt=float(rng.choice([1e-3, 2e-3, 8e-3])), qdd=bool(seed % 2))
    traj.meta.update({"q0": traj.q[0].tolist(), "dt": 0.002, "source": "test"})
    path = tmp_path / "t.yaml"
    traj.save(path)
    back = Trajectory.load(path, n_joints=traj.n_joints)
    np.testing.assert_array_equal(back.q, traj.q)
    np.testing.assert_array_equal(back.qd, traj.qd)
    if traj.qdd is None:
        assert back.qdd is None
    else:
        np.testing.assert_array_equal(back.qdd, traj.qdd)
    assert np.max(np.abs(back.t - traj.t)) <= 0.5e-9   # time_from_start is in ns
    assert back.meta["q0"] == traj.meta["q0"] and back.meta["dt"] == 0.002
    assert back.meta["source"] == "test"
    assert back.meta["joint_names"] == [f"joint{j + 1}" for j in range(traj.n_joints)]


def test_reads_what_pyyaml_writes_block_flow_and_echo():
    rng = np.random.default_rng(11)
    traj = _random(rng, n=25, nj=3)
    text = joint_trajectory_yaml(traj.t, traj.q, traj.qd, traj.qdd, ["a", "b", "c"])
    goal = yaml.safe_load(text)
    variants = {
        "block": yaml.safe_dump(goal, default_flow_style=False),
        "flow (wrapped over lines)": yaml.safe_dump(goal, default_flow_style=True),
        "mixed": yaml.safe_dump(goal, default_flow_style=None),
        # `ros2 topic echo --once`: the message alone, one document
        "echo": yaml.safe_dump(goal["trajectory"], default_flow_style=False) + "---\n",
    }
    for name, variant in variants.items():
        msg = parse_joint_trajectory(variant, name)
        np.testing.assert_array_equal(msg.q, traj.q, err_msg=name)
        np.testing.assert_array_equal(msg.qd, traj.qd, err_msg=name)
        np.testing.assert_array_equal(msg.qdd, traj.qdd, err_msg=name)
        assert msg.joint_names == ["a", "b", "c"] and msg.effort is None
        assert np.max(np.abs(msg.t - traj.t)) <= 0.5e-9


def test_reads_a_hand_written_send_goal():
    text = """
    {trajectory: {joint_names: ['shoulder_pan_joint', elbow_joint],   # as typed on a command line
      points: [{positions: [0.1, -0.2], velocities: [0, 0], time_from_start: {sec: 0, nanosec: 500}},
               {positions: [0.25, 0.5], velocities: [0.0, 1e-3], effort: [], time_from_start: {sec: 5}}]},
     goal_time_tolerance: {sec: 1, nanosec: 0}}
    """
    msg = parse_joint_trajectory(text, "goal")
    assert msg.joint_names == ["shoulder_pan_joint", "elbow_joint"]
    np.testing.assert_array_equal(msg.t, [500e-9, 5.0])
    np.testing.assert_array_equal(msg.q, [[0.1, -0.2], [0.25, 0.5]])
    np.testing.assert_array_equal(msg.qd, [[0.0, 0.0], [0.0, 1e-3]])
    assert msg.qdd is None and msg.effort is None
    # the same goal as PyYAML reads it
    goal = yaml.safe_load(text)
    assert [p["positions"] for p in goal["trajectory"]["points"]] == msg.q.tolist()


@pytest.mark.parametrize("text, message", [
    ("trajectory:\n  joint_names: [a]\n  points:\n  - positions: [1.0]\n    velocites: [0.0]\n"
     "    time_from_start: {sec: 0}\n", r"points\[0\]\.velocites: unknown field; did you mean 'velocities'"),
    ("joint_names: [a, b]\npoints:\n- positions: [1.0]\n  velocities: [0.0, 0.0]\n"
     "  time_from_start: {sec: 0}\n", r"positions: 1 values, expected 2"),
    ("joint_names: [a]\npoints:\n- {positions: [1.0], velocities: [0.0], "
     "time_from_start: {sec: 0, nanosec: 1000000000}}\n", r"nanosec: must be in \[0, 10\^9\)"),
    ("joint_names: [a]\npoints:\n- {positions: [1.0], velocities: [0.0], "
     "time_from_start: {sec: -1}}\n", r"sec: must be in \[0, 2\^31\)"),
    ("joint_names: [a]\npoints:\n- {positions: [1.0], time_from_start: {sec: 0}}\n", r"no velocities"),
    ("joint_names: [a]\npoints:\n- {positions: ['x'], velocities: [0], time_from_start: {sec: 0}}\n",
     r"positions: expected a list of numbers"),
    ("joint_names: &n [a]\npoints: []\n", r"anchors, aliases, tags"),
    ("joint_names: [a]\n\tpoints: []\n", r"tab in the indentation"),
    ("joint_names: [a]\npoints: []\n---\njoint_names: [b]\n", r"second YAML document"),
    ("joint_names: " + "[" * 100 + "]" * 100 + "\n", r"nested deeper than 32"),
    ("joint_names: [a, a]\npoints: []\n", r"not distinct"),
    ("trajectory: {joint_names: [a], points: [{positions: [0], velocities: [0], time_from_start: {}}]}\n"
     "goal_tolerances: []\n", r"goal\.goal_tolerances: unknown field; did you mean 'goal_tolerance'"),
])
def test_malformed_messages_are_refused_with_the_field(text, message):
    with pytest.raises(TrajectoryFileError, match=message):
        parse_joint_trajectory(text, "m.yaml")


def test_times_that_do_not_increase_are_refused(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("joint_names: [a]\npoints:\n"
                    "- {positions: [0.0], velocities: [0.0], time_from_start: {sec: 1}}\n"
                    "- {positions: [1.0], velocities: [0.0], time_from_start: {sec: 1}}\n")
    with pytest.raises(TrajectoryFileError, match=r"point 2, column 't': time 1 s does not increase"):
        Trajectory.load(path)
    with pytest.raises(TrajectoryFileError, match="once rounded to ns"):
        joint_trajectory_yaml(np.array([0.0, 1e-10]), np.zeros((2, 1)), np.zeros((2, 1)))


def test_duration_rounds_to_the_nanosecond():
    assert duration(0.0) == (0, 0)
    assert duration(1.9999999996) == (2, 0)
    assert duration(2.5e-9) == (0, 2)   # round half to even, as Python's round
    assert duration(123.000000001) == (123, 1)


# ------------------------------------------------------------------ fixed rates
def _cubic(T):
    """A rest-to-rest cubic (q = 3 s^2 - 2 s^3, s = t / T) per joint: Hermite interpolation of
    q with qd, and of qd with qdd, is exact for it."""
    amp = np.array([0.8, -0.3])

    def at(t):
        s = np.clip(t / T, 0, 1)[:, None]
        q = amp * (3 * s**2 - 2 * s**3)
        qd = amp * (6 * s - 6 * s**2) / T
        qdd = amp * (6 - 12 * s) / T**2
        return q, qd, qdd

    return at


@pytest.mark.parametrize("rate", [125.0, 500.0, 1000.0])
def test_rate_keeps_the_goal_and_clips_nothing(rate):
    T = 0.2633   # not a multiple of any of the periods
    at = _cubic(T)
    t = np.linspace(0.0, T, 97)
    traj = Trajectory(t, *at(t))
    dt = 1.0 / rate
    r = traj.resample(dt)
    k = int(np.ceil(T / dt))
    assert r.n_samples == k + 1                       # the last sample at or after the end
    np.testing.assert_allclose(np.diff(r.t), dt, rtol=0, atol=1e-12)
    assert r.t[-1] >= T > r.t[-2]
    q, qd, qdd = at(r.t[:-1])
    np.testing.assert_allclose(r.q[:-1], q, rtol=0, atol=1e-12)     # interpolated, never clipped
    np.testing.assert_allclose(r.qd[:-1], qd, rtol=0, atol=1e-10)
    np.testing.assert_allclose(r.qdd[:-1], qdd, rtol=0, atol=1e-8)
    np.testing.assert_array_equal(r.q[-1], traj.q[-1])             # the goal, at rest
    np.testing.assert_array_equal(r.qd[-1], 0.0)
    assert r.meta["dt"] == dt


def test_rate_refuses_to_invent_a_moving_end():
    t = np.linspace(0.0, 0.1005, 11)
    moving = Trajectory(t, np.c_[t], np.ones((11, 1)))
    with pytest.raises(InputError, match=r"ends at t = 0.1005 s moving \(joint 1 at 1 rad/s\)"):
        moving.resample(0.002)
    t2 = np.linspace(0.0, 0.1, 11)
    on_grid = Trajectory(t2, np.c_[t2], np.ones((11, 1)))
    assert on_grid.resample(0.002).t[-1] == pytest.approx(0.1)   # the end on the grid: kept
    dropped = moving.resample(0.002, end="drop")                 # a record: nothing past it
    assert dropped.t[-1] <= 0.1005 and dropped.n_samples == 51
