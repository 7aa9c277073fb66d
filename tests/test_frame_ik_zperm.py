"""The z-axis, signed-permutation shortcut of the compiled frame kinematics
(``_rigid_body_kernels._chain_pass``): the joints it marks, and the same numbers as the
general formula (the shortcut off) and as Pinocchio on chains whose joints turn about
their frame's z axis with axis-aligned placements (as URDF arms' joints mostly are).
"""

import numpy as np
import pytest

from preshape.robots import _rigid_body_kernels as K

pin = pytest.importorskip("pinocchio")
from preshape.robots.rigid_body import RigidBodyDynamics  # noqa: E402

from test_tool_path_compiled import assert_ik_matches_pinocchio  # noqa: E402

# signed permutations (proper rotations) and one general rotation
PERMS = [np.eye(3), np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
         np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]), np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]),
         np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])]


def z_chain(rng, general=(), prismatic=(), perms=None):
    """Six RZ joints with signed-permutation placements (``PERMS[perms[k]]``, default random;
    random translations); the joints in ``general`` get a random placement rotation, those
    in ``prismatic`` are PZ."""
    model = pin.Model()
    parent = 0
    for k in range(6):
        pk = rng.integers(len(PERMS)) if perms is None else perms[k]
        rot = pin.SE3.Random().rotation if k in general else PERMS[pk]
        place = pin.SE3(rot, rng.uniform(-0.4, 0.4, 3))
        jm = pin.JointModelPZ() if k in prismatic else pin.JointModelRZ()
        parent = model.addJoint(parent, jm, place, f"j{k + 1}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", parent, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    return model


@pytest.mark.parametrize("general, prismatic", [((), ()), ((2,), ()), ((0, 4), (3,))])
def test_marked_joints_and_same_numbers_as_the_general_formula(general, prismatic):
    rng = np.random.default_rng(71 + 10 * len(general) + len(prismatic))
    pin.seed(5 + len(general))
    model = z_chain(rng, general, prismatic)
    dyn = RigidBodyDynamics.from_pinocchio(model)
    parent, kind, axis, rot0, trans0, joint, frame_rot, frame_trans = dyn.frame_ik_args("tool")
    zperm = K._zperm_joints(kind, axis, rot0)
    marked = [k for k in range(6) if zperm[k, 0] >= 0]
    assert marked == [k for k in range(6) if k not in general and k not in prismatic]
    for k in marked:     # the columns and signs describe rot0
        for c in range(3):
            col = np.zeros(3)
            col[zperm[k, c]] = zperm[k, 3 + c]
            np.testing.assert_array_equal(rot0[k][:, c], col)
    chain, nc = K._ancestors(parent, joint)
    off = np.full((6, 6), -1, dtype=np.int64)
    for q in rng.uniform(-3.0, 3.0, (50, 6)):
        out = []
        for zp in (zperm, off):
            Z, O, pose, jac = np.empty((6, 3)), np.empty((6, 3)), np.zeros((4, 4)), np.zeros((6, 6))
            K._chain_pass(kind, axis, rot0, trans0, chain, nc, joint, frame_rot, frame_trans, q,
                          Z, O, pose, jac, zp)
            out.append((Z, O, pose, jac))
        for a, b in zip(*out, strict=True):
            np.testing.assert_array_equal(a, b)


def test_frame_inverse_kinematics_of_a_z_chain_against_pinocchio():
    rng = np.random.default_rng(909)
    pin.seed(9)
    model = z_chain(rng, perms=(0, 1, 0, 0, 1, 2))     # a UR-like arm, random lengths
    assert_ik_matches_pinocchio(model, rng)
