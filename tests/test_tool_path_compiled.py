"""The compiled inverse kinematics of six-joint trees (``RigidBodyDynamics.frame_inverse_kinematics``)
and the ToolPath evaluation built on it.

Independent references: Pinocchio's frame placement, LOCAL_WORLD_ALIGNED Jacobian and
classical acceleration (``getFrameClassicalAcceleration``) on random six-joint chains with
revolute and prismatic joints, and ToolPath's vectorized Newton route (per-sample
kinematics calls, batched solves) on the UR-like arm of ``test_tool_path``.
"""

import numpy as np
import pytest

from preshape.paths.curves import Polyline, Spline, ThreePointArc
from preshape.paths.orientation import SlerpOrientation
from preshape.rotations import matrix_from_rotvec, rotvec_from_matrix

pin = pytest.importorskip("pinocchio")
from preshape.paths.tool import IK_TOL, ToolPath  # noqa: E402
from preshape.robots.pinocchio_robot import PinocchioRobot  # noqa: E402
from preshape.robots.rigid_body import RigidBodyDynamics  # noqa: E402

from test_tool_path import Q_UR, ur_urdf  # noqa: E402


def random_chain(rng, joint_types):
    """A six-joint Pinocchio chain of the given joint types, random placements, a tool frame."""
    model = pin.Model()
    parent = 0
    for k, jtype in enumerate(joint_types):
        parent = model.addJoint(parent, jtype, pin.SE3.Random(), f"j{k + 1}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", parent, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    return model


def pinocchio_tool(model, q, qd):
    data = model.createData()
    f = model.getFrameId("tool")
    P, J, A = [], [], []
    for s in range(q.shape[0]):
        pin.forwardKinematics(model, data, q[s], qd[s], np.zeros(model.nv))
        P.append(pin.updateFramePlacement(model, data, f).homogeneous.copy())
        J.append(pin.computeFrameJacobian(model, data, q[s], f,
                                          pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy())
        A.append(pin.getFrameClassicalAcceleration(
            model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).vector.copy())
    return np.array(P), np.array(J), np.array(A)


def assert_ik_matches_pinocchio(model, rng):
    """Newton from a perturbed start reaches the pose of random configurations of ``model``
    (six joints, frame "tool"); q' and q'' satisfy J q' = v and J q'' + J' q' = v' with
    Pinocchio's J and J' q'."""
    dyn = RigidBodyDynamics.from_pinocchio(model)
    n = 40
    q_true = rng.uniform(-1.5, 1.5, (n, 6))
    P, J, _ = pinocchio_tool(model, q_true, np.zeros((n, 6)))
    q_start = q_true + rng.normal(scale=1e-3, size=(n, 6))
    v = rng.normal(size=(n, 6))
    dv = rng.normal(size=(n, 6))
    q, dq, ddq, res, singular = dyn.frame_inverse_kinematics(
        q_start, P[:, :3, 3], P[:, :3, :3], v, dv, "tool", min_steps=1, tol=1e-13)
    assert singular == -1
    assert res.max() <= 1e-13
    np.testing.assert_allclose(q, q_true, atol=1e-9)
    P2, J2, A2 = pinocchio_tool(model, q, dq)
    err_p = np.abs(P2[:, :3, 3] - P[:, :3, 3]).max()
    err_r = max(np.abs(rotvec_from_matrix(P[s, :3, :3] @ P2[s, :3, :3].T)).max() for s in range(n))
    assert max(err_p, err_r) <= 1e-12
    scale = np.abs(v).max() + np.abs(dv).max()
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J2, dq), v, atol=1e-11 * scale)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J2, ddq) + A2, dv,
                               atol=1e-10 * (scale + np.abs(A2).max()))


@pytest.mark.parametrize("types", ["RRRRRR", "RPRRPR", "PRRRRP"])
def test_frame_inverse_kinematics_against_pinocchio(types):
    """Newton from a perturbed start reaches the pose of a random configuration; q' and q''
    satisfy J q' = v and J q'' + J' q' = v' with Pinocchio's J and J' q'."""
    rng = np.random.default_rng(404 + len(types) + types.count("P"))
    pin.seed(11 + types.count("P"))
    axes = {"R": [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ()],
            "P": [pin.JointModelPX(), pin.JointModelPrismaticUnaligned(0.0, 0.6, 0.8)]}
    model = random_chain(rng, [axes[c][k % len(axes[c])] for k, c in enumerate(types)])
    assert_ik_matches_pinocchio(model, rng)


def test_frame_inverse_kinematics_refuses_other_trees_and_shapes():
    from preshape.exceptions import InputError

    dyn = RigidBodyDynamics.from_pinocchio(pin.buildSampleModelManipulator())
    q = np.zeros((2, 6))
    with pytest.raises(InputError, match=r"p: expected shape \(2, 3\)"):
        dyn.frame_inverse_kinematics(q, np.zeros((2, 4)), np.zeros((2, 3, 3)), q, q, 0)
    seven = RigidBodyDynamics.from_pinocchio(random_chain(np.random.default_rng(3),
                                                          [pin.JointModelRZ()] * 7))
    with pytest.raises(InputError, match="six joints"):
        seven.frame_inverse_kinematics(np.zeros((1, 7)), np.zeros((1, 3)), np.zeros((1, 3, 3)),
                                       np.zeros((1, 6)), np.zeros((1, 6)), "tool")


@pytest.fixture(scope="module")
def ur(tmp_path_factory):
    f = tmp_path_factory.mktemp("ur") / "ur_like.urdf"
    f.write_text(ur_urdf())
    return PinocchioRobot.from_urdf(f, tool_frame="tool0", qd_max=np.pi)


def ur_paths(ur):
    T0 = ur.tool_pose(Q_UR)[0]
    p0, R0 = T0[:3, 3], T0[:3, :3]
    R1 = R0 @ matrix_from_rotvec([0.3, -0.2, 0.5])
    arc = ThreePointArc(p0, p0 + [0.1, 0.12, 0.05], p0 + [0.22, 0.02, 0.1])
    poly = Polyline([p0, p0 + [0.2, 0, 0], p0 + [0.2, 0.2, 0.05], p0 + [0.05, 0.25, -0.1]], 0.04)
    spline = Spline([p0, p0 + [0.1, 0.1, 0.05], p0 + [0.2, -0.05, 0.1], p0 + [0.25, 0.1, -0.05]])
    return [ToolPath(ur, arc, SlerpOrientation([0, arc.length], [R0, R1]), q_start=Q_UR),
            ToolPath(ur, poly, q_start=Q_UR), ToolPath(ur, spline, R1, q_start=Q_UR)]


def test_tool_path_compiled_route_matches_the_vectorized_one(ur):
    """The compiled per-sample Newton and rates give the vectorized route's q, q', q'' to
    rounding (both take one Newton step at least from the same Hermite start)."""
    rng = np.random.default_rng(77)
    for path in ur_paths(ur):
        assert path._tree_kinematics is not None
        s = np.r_[0.0, np.sort(rng.uniform(0, path.length, 300)), path.breaks, path.length]
        fast = path.evaluate(s)
        kin, path._tree_kinematics = path._tree_kinematics, None
        try:
            slow = path.evaluate(s)
        finally:
            path._tree_kinematics = kin
        for a, b, what in zip(fast, slow, ("q", "q'", "q''"), strict=True):
            assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()), what
        # the poses reached, by the robot's own kinematics
        T = ur.tool_pose(fast[0])
        want = path.tool_poses(s)
        assert np.abs(T[:, :3, 3] - want[:, :3, 3]).max() <= IK_TOL
        assert max(np.abs(rotvec_from_matrix(want[i, :3, :3] @ T[i, :3, :3].T)).max()
                   for i in range(s.size)) <= IK_TOL


def test_tool_path_of_a_robot_overriding_its_kinematics_takes_its_methods(ur):
    """A subclass with its own tool kinematics is not bypassed by the compiled route."""
    calls = []

    class Counting(PinocchioRobot):
        def tool_pose_jacobian(self, q):
            calls.append(len(q))
            return super().tool_pose_jacobian(q)

    robot = object.__new__(Counting)
    robot.__dict__.update(ur.__dict__)
    path = ToolPath(robot, ur_paths(ur)[1].curve, q_start=Q_UR)
    assert path._tree_kinematics is None
    calls.clear()
    path.evaluate(np.linspace(0, path.length, 5))
    assert calls and calls[0] == 5
