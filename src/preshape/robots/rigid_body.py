"""Compiled rigid-body dynamics of a kinematic tree of revolute and prismatic joints.

A :class:`RigidBodyTree` is a plain-array description of a robot (extracted from a
Pinocchio model by :func:`from_pinocchio`, so from any URDF or MJCF file Pinocchio
reads); the numba kernels of this module evaluate its dynamics and the kinematics of
one frame for a whole batch of samples in one call, and :class:`RigidBodyDynamics` wraps
both with validated, documented methods. Shapes follow the package convention: samples
along axis 0, ``(n_samples, n_joints)``.

Conventions (those of Pinocchio, so results agree with its algorithms):

* Joint ``i`` (0-based; messages say ``joint i + 1``) moves its frame relative to its
  parent joint's frame (or the world, parent ``-1``): the frame sits at the fixed
  placement ``(R0, p0)`` (``x_parent = R0 x + p0``) times the joint motion, a rotation
  by ``q_i`` about the unit ``axis`` (revolute, rad) or a translation by ``q_i`` along it
  (prismatic, m). Parents come before their children (``parent[i] < i``), which is how
  Pinocchio orders joints; branches (trees) are allowed.
* The link moved by joint ``i`` has mass ``m``, centre of mass ``c`` and rotational
  inertia ``I_c`` about its centre of mass, both in the joint's frame (Pinocchio's
  ``model.inertias``; bodies fixed to one another are already merged by the parsers).
* Rotor inertia (``armature``, kg·m² or kg) adds ``armature * qdd`` to the torque and
  ``armature`` to the diagonal of the mass matrix, as Pinocchio's ``rnea``/``crba`` and
  MuJoCo do. Friction and joint damping are not part of the tree (the robot's
  :class:`~preshape.robots.base.Friction` handles them).
* Gravity is a constant acceleration of the world, m/s² (``(0, 0, -9.81)`` usually).

The recursions are Featherstone's recursive Newton-Euler algorithm and composite rigid
body algorithm (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, tables 5.1 and
6.2), written with 3-vectors in each joint's own frame (spatial vectors as a linear and
an angular part, Pinocchio's order).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InputError, joint_name
from ._rigid_body_kernels import (PRISMATIC, REVOLUTE, frame_ik_kernel, frame_kinematics_kernel,
                                  gravity_kernel, mass_matrix_kernel, path_coefficients_kernel,
                                  rnea_kernel)
from .base import as_samples

if TYPE_CHECKING:
    import pinocchio

_KIND_NAMES = ("revolute", "prismatic")

# Pinocchio joint models of one coordinate that this module represents exactly:
# shortname -> (kind, fixed axis or None for "read the model's axis").
_PIN_JOINTS = {
    "JointModelRX": (REVOLUTE, (1.0, 0.0, 0.0)),
    "JointModelRY": (REVOLUTE, (0.0, 1.0, 0.0)),
    "JointModelRZ": (REVOLUTE, (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnaligned": (REVOLUTE, None),
    "JointModelPX": (PRISMATIC, (1.0, 0.0, 0.0)),
    "JointModelPY": (PRISMATIC, (0.0, 1.0, 0.0)),
    "JointModelPZ": (PRISMATIC, (0.0, 0.0, 1.0)),
    "JointModelPrismaticUnaligned": (PRISMATIC, None),
}


# ============================================================== the tree
@dataclass(frozen=True, eq=False)
class RigidBodyTree:
    """A kinematic tree of revolute and prismatic joints, as plain arrays (SI units).

    Build it with :func:`from_pinocchio`; the arrays are read-only.

    Attributes
    ----------
    parent : ndarray of int, shape (n_joints,)
        Parent joint of each joint (``-1``: the world); ``parent[i] < i``.
    kind : ndarray of int, shape (n_joints,)
        :data:`REVOLUTE` (0) or :data:`PRISMATIC` (1).
    axis : ndarray, shape (n_joints, 3)
        Unit joint axis in the joint's frame.
    placement_rotation : ndarray, shape (n_joints, 3, 3)
        Rotation of the joint's frame at ``q = 0`` relative to its parent's frame.
    placement_translation : ndarray, shape (n_joints, 3)
        Origin of the joint's frame at ``q = 0`` in its parent's frame, m.
    mass : ndarray, shape (n_joints,)
        Mass of the link the joint moves, kg.
    com : ndarray, shape (n_joints, 3)
        Its centre of mass in the joint's frame, m.
    inertia : ndarray, shape (n_joints, 3, 3)
        Its rotational inertia about the centre of mass, joint frame axes, kg·m².
    armature : ndarray, shape (n_joints,)
        Rotor inertia reflected to the joint, kg·m² (revolute) or kg (prismatic).
    gravity : ndarray, shape (3,)
        Gravitational acceleration in the world frame, m/s².
    joint_names : tuple of str
        One name per joint.
    frame_names : tuple of str
        Names of the frames (Pinocchio's ``model.frames``).
    frame_joint : ndarray of int, shape (n_frames,)
        Joint each frame is attached to (``-1``: the world).
    frame_rotation : ndarray, shape (n_frames, 3, 3)
        Fixed rotation of each frame relative to its joint's frame.
    frame_translation : ndarray, shape (n_frames, 3)
        Fixed origin of each frame in its joint's frame, m.
    """

    parent: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    gravity: np.ndarray
    joint_names: tuple = ()
    frame_names: tuple = ()
    frame_joint: np.ndarray | None = None
    frame_rotation: np.ndarray | None = None
    frame_translation: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = np.asarray(self.parent).shape[0] if np.ndim(self.parent) == 1 else -1
        if n < 0:
            raise InputError(f"parent: expected shape (n_joints,), got {np.shape(self.parent)}")
        ints = {"parent": self.parent, "kind": self.kind}
        floats = {"axis": (n, 3), "placement_rotation": (n, 3, 3), "placement_translation": (n, 3),
                  "mass": (n,), "com": (n, 3), "inertia": (n, 3, 3), "armature": (n,),
                  "gravity": (3,)}
        for name, value in ints.items():
            arr = np.asarray(value)
            if arr.shape != (n,) or (arr.size and not np.issubdtype(arr.dtype, np.integer)):
                raise InputError(f"{name}: expected integers of shape ({n},), got {arr.dtype} {arr.shape}")
            self._set(name, arr.astype(np.int64))
        for name, shape in floats.items():
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise InputError(f"{name}: expected shape {shape}, got {arr.shape}")
            if not np.isfinite(arr).all():
                raise InputError(f"{name}: values must be finite")
            self._set(name, arr)
        for i in range(n):
            j = joint_name(i)
            if not -1 <= self.parent[i] < i:
                raise InputError(f"parent: {j} has parent {self.parent[i] + 1}; a joint's parent "
                                 f"must come before it (0 for the world)")
            if self.kind[i] not in (REVOLUTE, PRISMATIC):
                raise InputError(f"kind: {j} has kind {self.kind[i]}, expected {REVOLUTE} (revolute) "
                                 f"or {PRISMATIC} (prismatic)")
            if abs(np.linalg.norm(self.axis[i]) - 1.0) > 1e-12:
                raise InputError(f"axis: the axis of {j} has norm {np.linalg.norm(self.axis[i])}, "
                                 f"expected a unit vector")
            if self.mass[i] < 0 or self.armature[i] < 0:
                raise InputError(f"mass, armature: {j} has mass {self.mass[i]} kg and armature "
                                 f"{self.armature[i]}, both must be >= 0")
        names = tuple(self.joint_names) or tuple(f"joint{i + 1}" for i in range(n))
        if len(names) != n:
            raise InputError(f"joint_names: expected {n} names, got {len(names)}")
        self._set("joint_names", names)
        nf = len(self.frame_names)
        fj = np.full(0, -1) if self.frame_joint is None else np.asarray(self.frame_joint)
        fr = np.zeros((0, 3, 3)) if self.frame_rotation is None else np.asarray(self.frame_rotation, float)
        ft = np.zeros((0, 3)) if self.frame_translation is None else \
            np.asarray(self.frame_translation, float)
        if fj.shape != (nf,) or fr.shape != (nf, 3, 3) or ft.shape != (nf, 3):
            raise InputError(f"frame_joint, frame_rotation, frame_translation: expected shapes ({nf},), "
                             f"({nf}, 3, 3), ({nf}, 3) for {nf} frame names, got {fj.shape}, "
                             f"{fr.shape}, {ft.shape}")
        if nf and (fj.min() < -1 or fj.max() >= n):
            raise InputError(f"frame_joint: joints must be in [0, {n}] (0 for the world, 1-based), "
                             f"got {fj.min() + 1} .. {fj.max() + 1}")
        self._set("frame_names", tuple(self.frame_names))
        self._set("frame_joint", fj.astype(np.int64))
        self._set("frame_rotation", fr)
        self._set("frame_translation", ft)

    def _set(self, name: str, value) -> None:
        if isinstance(value, np.ndarray):
            value = np.ascontiguousarray(value)
            value.flags.writeable = False
        object.__setattr__(self, name, value)

    @property
    def n_joints(self) -> int:
        """Number of joints (= of coordinates and of velocities)."""
        return int(self.parent.shape[0])

    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                   np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The arrays the compiled kernels take first, in their order.

        Returns
        -------
        tuple of ndarray
            ``(parent, kind, axis, placement_rotation, placement_translation, mass,
            first_moment, origin_inertia, armature)``: ``first_moment = mass * com``
            (kg·m, shape (n_joints, 3)) and ``origin_inertia`` the rotational inertia
            about the joint frame's origin (kg·m², shape (n_joints, 3, 3)).
        """
        c = self.com
        h = self.mass[:, None] * c
        shift = (np.einsum("ij,ij->i", c, c)[:, None, None] * np.eye(3)
                 - np.einsum("ij,ik->ijk", c, c))
        io = self.inertia + self.mass[:, None, None] * shift
        return (self.parent, self.kind, self.axis, self.placement_rotation,
                self.placement_translation, self.mass, np.ascontiguousarray(h),
                np.ascontiguousarray(io), self.armature)

    def frame_index(self, frame: str | int) -> int:
        """Index of a frame given by its name (or its index, checked).

        Parameters
        ----------
        frame : str or int
            Frame name (as in :attr:`frame_names`) or index.

        Returns
        -------
        int

        Raises
        ------
        InputError
            No such frame (the message lists the frames).
        """
        if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool):
            if 0 <= frame < len(self.frame_names):
                return int(frame)
            raise InputError(f"frame: index {frame} out of range [0, {len(self.frame_names)})")
        if frame in self.frame_names:
            return self.frame_names.index(frame)
        raise InputError(f"frame: no frame {frame!r} in the tree (frames: {', '.join(self.frame_names)})")


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _expand_joint(jmodel, label: str):
    """``[(kind, axis, R0, p0), ...]`` of one Pinocchio joint model: one entry, or one per
    sub-joint of a composite (Pinocchio's MJCF parser makes a composite of a body with
    several hinge/slide joints). ``R0, p0`` are the sub-joints' own placements."""
    short = jmodel.shortname()
    if short == "JointModelComposite":
        comp = jmodel.extract()
        out = []
        for k in range(comp.njoints):
            sub = _expand_joint(comp.joints[k], f"{label} (part {k + 1} of its composite)")
            M = comp.jointPlacements[k]
            # the sub-joint's placement composes with the first element of its expansion
            kind, axis, R0, p0 = sub[0]
            sub[0] = (kind, axis, M.rotation @ R0, M.rotation @ p0 + M.translation)
            out.extend(sub)
        return out
    if jmodel.nq != jmodel.nv:
        raise InputError(f"model: {label} is a {short} with nq = {jmodel.nq} != nv = {jmodel.nv} "
                         f"(a continuous or free joint); only revolute and prismatic joints with "
                         f"limits (one coordinate per velocity) are supported")
    if short not in _PIN_JOINTS:
        raise InputError(f"model: {label} is a {short} (nv = {jmodel.nv}); only revolute and prismatic "
                         f"joints are supported ({', '.join(_PIN_JOINTS)}, and composites of them)")
    kind, axis = _PIN_JOINTS[short]
    if axis is None:
        axis = _unit(jmodel.extract().axis)
    return [(kind, np.array(axis, dtype=float), np.eye(3), np.zeros(3))]


def from_pinocchio(model: pinocchio.Model) -> RigidBodyTree:
    """The :class:`RigidBodyTree` of a Pinocchio model.

    Every joint must be revolute or prismatic (``JointModelRX/RY/RZ``,
    ``RevoluteUnaligned``, ``PX/PY/PZ``, ``PrismaticUnaligned``) or a composite of such
    joints (Pinocchio's MJCF parser makes one for a body with several hinge/slide
    joints; it becomes a chain of joints, the links between them massless). Joint ``i``
    of the tree is velocity ``i`` of the model. All the model's frames are kept.

    Parameters
    ----------
    model : pinocchio.Model
        The model (from ``pinocchio.buildModelFromUrdf``, ``buildModelFromMJCF`` or built
        by hand).

    Returns
    -------
    RigidBodyTree

    Raises
    ------
    InputError
        A joint of another type (continuous, free, spherical, planar, helical, mimic, ...),
        naming the joint and its Pinocchio type; a gravity with an angular part.
    """
    parent: list[int] = []
    kind, axis, rot, trans = [], [], [], []
    mass, com, inertia, armature, names = [], [], [], [], []
    last = {0: -1}                      # Pinocchio joint -> our index of its output frame
    armature_model = np.asarray(model.armature, dtype=float)
    for jid in range(1, model.njoints):
        jmodel = model.joints[jid]
        label = f"joint {jid} ({model.names[jid]!r})"
        parts = _expand_joint(jmodel, label)
        if jmodel.idx_v != len(parent) or jmodel.nv != len(parts):
            raise InputError(f"model: {label} has velocity index {jmodel.idx_v} and nv = {jmodel.nv}, "
                             f"expected {len(parent)} and {len(parts)} (joints in velocity order)")
        M = model.jointPlacements[jid]
        for k, (knd, ax, R0, p0) in enumerate(parts):
            if k == 0:
                parent.append(last[int(model.parents[jid])])
                R0, p0 = M.rotation @ R0, M.rotation @ p0 + M.translation
            else:
                parent.append(len(parent) - 1)
            kind.append(knd)
            axis.append(ax)
            rot.append(R0)
            trans.append(p0)
            armature.append(armature_model[jmodel.idx_v + k])
            names.append(model.names[jid] if len(parts) == 1 else f"{model.names[jid]}/{k + 1}")
            if k == len(parts) - 1:
                Y = model.inertias[jid]
                mass.append(float(Y.mass))
                com.append(np.array(Y.lever))
                inertia.append(np.array(Y.inertia))
            else:
                mass.append(0.0)
                com.append(np.zeros(3))
                inertia.append(np.zeros((3, 3)))
        last[jid] = len(parent) - 1
    if np.any(np.asarray(model.gravity.angular) != 0):
        raise InputError(f"model.gravity: angular part {np.asarray(model.gravity.angular)} must be zero")
    frames = list(model.frames)
    n = len(parent)
    return RigidBodyTree(
        parent=np.array(parent, dtype=np.int64), kind=np.array(kind, dtype=np.int64),
        axis=np.reshape(axis, (n, 3)), placement_rotation=np.reshape(rot, (n, 3, 3)),
        placement_translation=np.reshape(trans, (n, 3)), mass=np.array(mass),
        com=np.reshape(com, (n, 3)), inertia=np.reshape(inertia, (n, 3, 3)),
        armature=np.array(armature), gravity=np.array(model.gravity.linear, dtype=float),
        joint_names=tuple(names), frame_names=tuple(f.name for f in frames),
        frame_joint=np.array([last[int(f.parentJoint)] for f in frames], dtype=np.int64),
        frame_rotation=np.reshape([f.placement.rotation for f in frames], (len(frames), 3, 3)),
        frame_translation=np.reshape([f.placement.translation for f in frames], (len(frames), 3)))


# ============================================================ kernels
# Spatial vectors are (linear, angular) pairs of 3-vectors in a joint's frame, at its
# origin; R[i], p[i] is joint i's pose in its parent's frame at the current q.

class RigidBodyDynamics:
    """Batched rigid-body dynamics and frame kinematics of a :class:`RigidBodyTree`.

    Every method takes arrays of shape ``(n_samples, n_joints)`` (a single sample of
    shape ``(n_joints,)`` becomes one row) and evaluates all samples in one compiled
    call. Units: rad and N·m for revolute joints, m and N for prismatic ones.

    Parameters
    ----------
    tree : RigidBodyTree
        The robot.

    Examples
    --------
    >>> import pinocchio as pin                                 # doctest: +SKIP
    >>> dyn = RigidBodyDynamics.from_pinocchio(pin.buildModelFromUrdf("arm.urdf"))  # doctest: +SKIP
    >>> a, b, c = dyn.path_coefficients(q, dq, ddq)             # doctest: +SKIP
    """

    def __init__(self, tree: RigidBodyTree) -> None:
        if not isinstance(tree, RigidBodyTree):
            raise InputError(f"tree: expected a RigidBodyTree, got {type(tree).__name__}")
        self.tree = tree
        self.n_joints = tree.n_joints
        self._args = tree.kernel_args()
        self._zero_gravity = np.zeros(3)

    @classmethod
    def from_pinocchio(cls, model: pinocchio.Model) -> RigidBodyDynamics:
        """Dynamics of a Pinocchio model (:func:`from_pinocchio`).

        Parameters
        ----------
        model : pinocchio.Model
            Revolute and prismatic joints only.

        Returns
        -------
        RigidBodyDynamics
        """
        return cls(from_pinocchio(model))

    def _samples(self, *pairs) -> list[np.ndarray]:
        arrays = [np.ascontiguousarray(as_samples(name, value, self.n_joints)) for name, value in pairs]
        for (name, _), arr in zip(pairs[1:], arrays[1:], strict=True):
            if arr.shape != arrays[0].shape:
                raise InputError(f"{name}: expected shape {arrays[0].shape} like {pairs[0][0]}, "
                                 f"got {arr.shape}")
        return arrays

    # ------------------------------------------------------------ dynamics
    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, gravity: bool = True
                         ) -> np.ndarray:
        """Joint torques ``M(q) qdd + h(q, qd) [+ g(q)]`` (RNEA), armature included.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n_samples, n_joints)
            Positions (rad), velocities (rad/s), accelerations (rad/s²).
        gravity : bool
            Include gravity.

        Returns
        -------
        ndarray, shape (n_samples, n_joints)
            N·m (N for prismatic joints); no friction.
        """
        q, qd, qdd = self._samples(("q", q), ("qd", qd), ("qdd", qdd))
        g = self.tree.gravity if gravity else self._zero_gravity
        return rnea_kernel(*self._args, g, q, qd, qdd)

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Mass matrix ``M(q)`` (CRBA), armature on the diagonal.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints)
            Positions, rad.

        Returns
        -------
        ndarray, shape (n_samples, n_joints, n_joints)
            Symmetric, kg·m².
        """
        (q,) = self._samples(("q", q))
        return mass_matrix_kernel(*self._args, q)

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Gravity torques ``g(q)``.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints)
            Positions, rad.

        Returns
        -------
        ndarray, shape (n_samples, n_joints)
            N·m.
        """
        (q,) = self._samples(("q", q))
        return gravity_kernel(*self._args, self.tree.gravity, q)

    def bias(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques ``h(q, qd) + g(q)`` (Pinocchio's
        ``nonLinearEffects``, MuJoCo's ``qfrc_bias``).

        Parameters
        ----------
        q, qd : array_like, shape (n_samples, n_joints)
            Positions (rad) and velocities (rad/s).

        Returns
        -------
        ndarray, shape (n_samples, n_joints)
            N·m.
        """
        q, qd = self._samples(("q", q), ("qd", qd))
        return rnea_kernel(*self._args, self.tree.gravity, q, qd, np.zeros_like(q))

    def path_coefficients(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Coefficients of ``tau = a s'' + b s'^2 + c`` along a path ``q(s)`` (no friction).

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints)
            ``q(s)``, rad.
        dq, ddq : array_like, shape (n_samples, n_joints)
            ``q'(s)`` (rad per unit of ``s``) and ``q''(s)`` (rad per unit² of ``s``).

        Returns
        -------
        a : ndarray, shape (n_samples, n_joints)
            ``M(q) q'``, N·m per unit of ``s''``.
        b : ndarray, shape (n_samples, n_joints)
            ``M(q) q'' + C(q, q') q'``, N·m per unit of ``s'^2``.
        c : ndarray, shape (n_samples, n_joints)
            ``g(q)``, N·m.
        """
        q, dq, ddq = self._samples(("q", q), ("dq", dq), ("ddq", ddq))
        return path_coefficients_kernel(*self._args, self.tree.gravity, q, dq, ddq)

    # ---------------------------------------------------------- kinematics
    def frame_kinematics(self, q: ArrayLike, qd: ArrayLike, frame: str | int
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, Jacobian and ``J'(q, qd) qd`` of a frame in one pass.

        Parameters
        ----------
        q, qd : array_like, shape (n_samples, n_joints)
            Positions (rad) and velocities (rad/s).
        frame : str or int
            A frame of :attr:`RigidBodyTree.frame_names` (name or index).

        Returns
        -------
        pose : ndarray, shape (n_samples, 4, 4)
            The frame's homogeneous transform in the world, m.
        jacobian : ndarray, shape (n_samples, 6, n_joints)
            Linear velocity of its origin (m/s) over angular velocity (rad/s), world axes
            (Pinocchio's ``LOCAL_WORLD_ALIGNED``), per unit joint velocity.
        jdot_qd : ndarray, shape (n_samples, 6)
            ``J'(q, qd) qd``: classical acceleration of the origin (m/s²) over angular
            acceleration (rad/s²) at ``qdd = 0``, world axes.
        """
        q, qd = self._samples(("q", q), ("qd", qd))
        return self._frame(q, qd, frame, True, True)

    def frame_pose(self, q: ArrayLike, frame: str | int) -> np.ndarray:
        """World pose of a frame.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints)
            Positions, rad.
        frame : str or int
            A frame of :attr:`RigidBodyTree.frame_names` (name or index).

        Returns
        -------
        ndarray, shape (n_samples, 4, 4)
            Homogeneous transform (rotation, origin in m).
        """
        (q,) = self._samples(("q", q))
        return self._frame(q, q, frame, False, False)[0]

    def frame_jacobian(self, q: ArrayLike, frame: str | int) -> np.ndarray:
        """Jacobian of a frame, ``LOCAL_WORLD_ALIGNED``: linear velocity of its origin, then
        angular velocity, world axes.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints)
            Positions, rad.
        frame : str or int
            A frame of :attr:`RigidBodyTree.frame_names` (name or index).

        Returns
        -------
        ndarray, shape (n_samples, 6, n_joints)
            m/s and rad/s per rad/s of joint velocity.
        """
        (q,) = self._samples(("q", q))
        return self._frame(q, q, frame, True, False)[1]

    def frame_jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike, frame: str | int) -> np.ndarray:
        """``J'(q, qd) qd`` of a frame: its origin's classical acceleration and its angular
        acceleration at ``qdd = 0``, world axes (Pinocchio's
        ``getFrameClassicalAcceleration`` with ``LOCAL_WORLD_ALIGNED``).

        Parameters
        ----------
        q, qd : array_like, shape (n_samples, n_joints)
            Positions (rad) and velocities (rad/s).
        frame : str or int
            A frame of :attr:`RigidBodyTree.frame_names` (name or index).

        Returns
        -------
        ndarray, shape (n_samples, 6)
            m/s² (rows 0-2) and rad/s² (rows 3-5).
        """
        q, qd = self._samples(("q", q), ("qd", qd))
        return self._frame(q, qd, frame, False, True)[2]

    def frame_inverse_kinematics(self, q_start: ArrayLike, p: ArrayLike, R: ArrayLike,
                                 v: ArrayLike, dv: ArrayLike, frame: str | int, *,
                                 min_steps: int = 0, max_iter: int = 25, tol: float = 1e-12,
                                 max_step: float = 0.3
                                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """Joint positions reaching frame poses, and the joint rates along a path, for a
        six-joint tree (one compiled pass per sample).

        Newton from ``q_start`` on the pose error ``e = [p - p(q); log(R R(q)^T)]``
        (world axes, m and rad): steps ``J^-1 e``, each scaled down to at most
        ``max_step`` (max-norm), at least ``min_steps`` of them, then until
        ``max|e| <= tol`` or ``max_iter`` steps. Then, for a path with frame twist ``v``
        per unit path length (linear over angular, world axes) and its derivative ``dv``:
        ``q' = J^-1 v`` and ``q'' = J^-1 (dv - J'(q, q') q')``.

        Parameters
        ----------
        q_start : array_like, shape (n_samples, 6)
            Newton starts, rad (m for prismatic joints).
        p : array_like, shape (n_samples, 3)
            Target origins, m.
        R : array_like, shape (n_samples, 3, 3)
            Target rotations.
        v, dv : array_like, shape (n_samples, 6)
            Twist per unit path length (m and rad per unit of ``s``) and its ``d/ds``.
        frame : str or int
            A frame of :attr:`RigidBodyTree.frame_names` (name or index).
        min_steps, max_iter : int, optional
            Fewest and most Newton steps.
        tol : float, optional
            Pose error (max-norm, m and rad) at which Newton stops.
        max_step : float, optional
            Largest Newton step (max-norm), rad.

        Returns
        -------
        q, dq, ddq : ndarray, shape (n_samples, 6)
            ``q``, ``q'``, ``q''``.
        res : ndarray, shape (n_samples,)
            The pose error (max-norm) at ``q``.
        singular : int
            The first sample at which a Jacobian was exactly singular (its results and
            those after it are not computed), else -1.

        Raises
        ------
        InputError
            A tree without six joints, or arrays of the wrong shapes.
        """
        if self.n_joints != 6:
            raise InputError(f"frame_inverse_kinematics: needs six joints (a square Jacobian), "
                             f"the tree has {self.n_joints}")
        (q0,) = self._samples(("q_start", q_start))
        n = q0.shape[0]
        arrays = []
        for name, value, shape in (("p", p, (n, 3)), ("R", R, (n, 3, 3)), ("v", v, (n, 6)),
                                   ("dv", dv, (n, 6))):
            arr = np.ascontiguousarray(value, dtype=float)
            if arr.shape != shape:
                raise InputError(f"{name}: expected shape {shape}, got {arr.shape}")
            arrays.append(arr)
        pt, Rt, vt, dvt = arrays
        q, dq, ddq, res, singular = frame_ik_kernel(
            *self.frame_ik_args(frame), q0, pt, Rt, vt, dvt, int(min_steps), int(max_iter),
            float(tol), float(max_step))
        return q, dq, ddq, res, int(singular)

    def frame_ik_args(self, frame: str | int) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray, np.ndarray, int, np.ndarray,
                                                      np.ndarray]:
        """The tree's leading arguments of the compiled kernel of
        :meth:`frame_inverse_kinematics` for a frame (for :meth:`frame_ik_unchecked`).

        Parameters
        ----------
        frame : str or int
            A frame of :attr:`RigidBodyTree.frame_names` (name or index).

        Returns
        -------
        tuple
            ``(parent, kind, axis, rotation, translation, joint, frame_rotation,
            frame_translation)``.
        """
        t = self.tree
        f = t.frame_index(frame)
        fj, fr, ft = (cast(np.ndarray, a) for a in (t.frame_joint, t.frame_rotation,
                                                    t.frame_translation))
        return (t.parent, t.kind, t.axis, t.placement_rotation, t.placement_translation,
                int(fj[f]), fr[f], ft[f])

    def frame_ik_unchecked(self, args: tuple, q_start: np.ndarray, p: np.ndarray,
                           R: np.ndarray, v: np.ndarray, dv: np.ndarray, min_steps: int,
                           max_iter: int, tol: float, max_step: float
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """:meth:`frame_inverse_kinematics` without its checks, for callers that evaluate
        many small batches with arrays they built themselves (e.g.
        :class:`~preshape.paths.tool.ToolPath`): on a few samples the checks cost more
        than the kernel.

        Parameters
        ----------
        args : tuple
            :meth:`frame_ik_args` of the frame.
        q_start, p, R, v, dv : ndarray
            As :meth:`frame_inverse_kinematics`, float64, C-contiguous, of its shapes
            (converted here when they are not).
        min_steps, max_iter : int
        tol, max_step : float

        Returns
        -------
        q, dq, ddq, res, singular
            As :meth:`frame_inverse_kinematics`.
        """
        if self.n_joints != 6:
            raise InputError(f"frame_ik_unchecked: needs six joints (a square Jacobian), "
                             f"the tree has {self.n_joints}")
        c = np.ascontiguousarray
        parent, kind, axis, rot, trans, joint, frame_rot, frame_trans = args
        q, dq, ddq, res, singular = frame_ik_kernel(
            parent, kind, axis, rot, trans, joint, frame_rot, frame_trans,
            c(q_start, dtype=float), c(p, dtype=float), c(R, dtype=float), c(v, dtype=float),
            c(dv, dtype=float), int(min_steps), int(max_iter), float(tol), float(max_step))
        return q, dq, ddq, res, int(singular)

    def _frame(self, q, qd, frame, want_jacobian, want_acceleration):
        t = self.tree
        f = t.frame_index(frame)
        fj, fr, ft = (cast(np.ndarray, a) for a in     # arrays after __post_init__
                      (t.frame_joint, t.frame_rotation, t.frame_translation))
        return frame_kinematics_kernel(
            t.parent, t.kind, t.axis, t.placement_rotation, t.placement_translation,
            int(fj[f]), fr[f], ft[f], q, qd,
            want_jacobian, want_acceleration)
