"""Any serial arm from URDF or MJCF through Pinocchio (optional extra ``pinocchio``).

Pinocchio is imported lazily: this module imports without it, and constructing a
:class:`PinocchioRobot` without it raises :class:`ImportError` naming the extra
(``pip install preshape[pinocchio]``).

Dynamics conventions (the same as MuJoCo's ``mj_inverse`` on the same MJCF):

* Rotor inertia: Pinocchio's MJCF parser stores each joint's ``armature`` in
  ``model.armature``, and ``crba``/``rnea`` add it to the diagonal of the mass matrix
  (``tests/test_robots.py`` checks this against MuJoCo, which does the same). URDF has no
  such field: give it with ``armature=`` (:meth:`PinocchioRobot.from_urdf`).
* Joint damping: both parsers store it in ``model.damping`` (MJCF ``damping``, URDF
  ``<dynamics damping=...>``), but ``rnea`` ignores it. MuJoCo's passive force
  ``-damping * qd`` must be overcome by the actuators, so here the damping is the
  viscous part of :attr:`friction`. Its Coulomb part is ``model.friction``: URDF
  ``<dynamics friction=...>`` or MJCF ``frictionloss`` (both read by the parsers).
  MuJoCo treats ``frictionloss`` as a soft constraint, not as ``c sign(qd)``, so
  agreement with ``mj_inverse`` holds for models without it (``data/serial3.xml``).
* Gravity: Pinocchio's MJCF parser ignores ``<option gravity>`` (and ``<flag
  gravity="disable">``); :meth:`PinocchioRobot.from_mjcf` reads them from the file.
* Root body: Pinocchio's MJCF parser (4.1 and earlier, stack-of-tasks/pinocchio#2782)
  drops the ``pos`` and orientation of a fixed root body (the first body under
  ``<worldbody>``, as vendors ship them: the MuJoCo Menagerie UR5e's base has
  ``quat="0 0 0 -1"``), which mirrors every tool point. ``from_mjcf`` reads the pose
  (``pos`` and ``quat``, ``axisangle``, ``euler`` with ``<compiler eulerseq angle>``,
  ``xyaxes`` or ``zaxis``, as MuJoCo does) and places the root there; a parser that
  already honours it is left alone. Bodies after the first under ``<worldbody>`` are not
  read by the parser: a file whose other bodies carry joints is refused, and a root body
  inside a ``<frame>`` element too.
  Joint defaults (``<default><joint damping=... armature=...>``) are applied by the parser.

Limits (:class:`~preshape.robots.JointLimits`), in this precedence:

* ``qd_max=`` and ``tau_max=`` keywords override everything the file says.
* URDF: ``<limit lower upper velocity effort>`` (read by Pinocchio's parser); a
  velocity or effort of 0 means "not given" (unbounded).
* MJCF, read through MuJoCo's own compiler (extra ``mujoco``; default classes,
  ``autolimits``, ``limited`` and ``<compiler angle>`` as MuJoCo applies them): joint
  ``range`` where the joint is limited; the torque range is the sum over the joint's
  actuators (joint transmissions) of ``gear * forcerange`` (where force-limited), or, for
  a motor (fixed gain, no bias) without ``forcerange``, ``gear * gain * ctrlrange``;
  an actuator bounded by neither leaves the joint unbounded; a joint's
  ``actuatorfrcrange`` then clips the range. A position servo's ``ctrlrange`` bounds its
  reference, not the joint's torque or position: it is not read here
  (:class:`~preshape.plants.MujocoPlant` reports a clipped reference). MJCF has no
  velocity limit: it is read from ``<custom><numeric name="qd_max" data="..."/>`` (one
  value per joint, rad/s), a preshape convention (``data/ur5e.xml`` has one). Without
  MuJoCo, or if MuJoCo cannot compile the file, joint ranges and ``actuatorfrcrange``
  come from Pinocchio's parser and a :class:`~preshape.exceptions.PreshapeWarning`
  says that actuator ranges were not read.
* A joint left without a velocity limit by a file (and no ``qd_max=``) is a
  :class:`~preshape.exceptions.PreshapeWarning` naming it: time-optimal planning would
  drive it at any speed. :meth:`PinocchioRobot.limits_summary` prints what was read.

Only models with one position coordinate per velocity (revolute, prismatic joints;
``nq == nv``) are supported. The tool point is the origin of ``tool_frame`` (a site, a
body or a joint frame), in the world frame, 3-D.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InputError, PreshapeWarning, joint_name
from ._robot_files import (fmt, import_pinocchio, model_limits, mjcf_compiler, mjcf_gravity,
                           mjcf_limits, mjcf_numeric, mjcf_pose, mjcf_root, mjcf_root_body,
                           place_root, range_text)
from .base import Friction, JointLimits, Robot, as_samples, per_joint
from .rigid_body import RigidBodyDynamics

if TYPE_CHECKING:
    import pinocchio


class _NativeStderr:
    """Hold what a C++ parser prints on file descriptor 2 (urdfdom's "Error: ..." lines)
    while it runs: on failure it goes into the error message (:meth:`why`), on success it is
    printed as it would have been. Python's ``sys.stderr`` is untouched."""

    def __enter__(self) -> _NativeStderr:
        import tempfile

        self.text = ""
        self._file: Any = None
        try:
            self._file = tempfile.TemporaryFile()
            self._saved = os.dup(2)
            os.dup2(self._file.fileno(), 2)
        except (OSError, ValueError):   # no fd 2 (an embedded interpreter): leave it alone
            self._file = None
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if self._file is None:
            return
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._file.seek(0)
        self.text = self._file.read().decode("utf-8", errors="replace")
        self._file.close()
        if kind is None and self.text:
            os.write(2, self.text.encode())

    def why(self) -> str:
        """What the parser printed so far, on one line, cut (empty when nothing)."""
        if self._file is None:
            return ""
        self._file.flush()
        self._file.seek(0)
        said = " ".join(self._file.read().decode("utf-8", errors="replace").split())
        return f" (the parser says: {said[:200]}{'...' if len(said) > 200 else ''})" if said else ""


class PinocchioRobot(Robot):
    """A serial robot whose dynamics and kinematics come from a Pinocchio model.

    Use :meth:`from_urdf` or :meth:`from_mjcf`. Dynamics and tool kinematics are compiled
    over whole batches of samples (:mod:`preshape.robots.rigid_body`, the same algorithms
    as Pinocchio's; shapes follow the ``(n_samples, n_joints)`` convention). The limits come from the
    model's fields (``lower/upperPositionLimit``, ``velocityLimit``, ``effortLimit`` and
    Pinocchio 4's ``lowerEffortLimit``; huge values, and velocity or effort 0, mean
    unbounded) unless given here.

    Parameters
    ----------
    model : pinocchio.Model
        The model (``nq == nv``).
    tool_frame : str, optional
        Name of the frame whose origin is the tool point (default: the model's last frame).
    tau_max : float or array_like, shape (n_joints,), optional
        Symmetric torque limits, N·m (default: the model's effort limits).
    qd_max : float or array_like, shape (n_joints,), optional
        Velocity limits, rad/s (m/s for prismatic joints) (default: the model's).
    armature : float or array_like, shape (n_joints,), optional
        Rotor inertia reflected to each joint, kg·m² (kg), added to the mass matrix
        (default: the model's ``armature``). The model passed in is not modified.
    name : str, optional
    """

    task_dim = 3

    def __init__(self, model: pinocchio.Model, tool_frame: str | None = None, *,
                 tau_max: ArrayLike | None = None, qd_max: ArrayLike | None = None,
                 armature: ArrayLike | None = None, name: str | None = None) -> None:
        pin = import_pinocchio()
        self._pin = pin
        if model.nq != model.nv:
            raise InputError(f"model: PinocchioRobot needs one coordinate per joint velocity, "
                             f"got nq = {model.nq}, nv = {model.nv} (continuous or free joints)")
        if armature is not None:
            model = model.copy()
            model.armature[:] = per_joint("armature", armature, int(model.nv), nonnegative=True)
        self.model = model
        self.data = model.createData()
        self.n_joints = int(model.nv)
        self.name = name or model.name or "pinocchio-robot"
        if tool_frame is None:
            self.tool_frame_id = model.nframes - 1
        else:
            if not model.existFrame(tool_frame):
                names = ", ".join(f.name for f in model.frames)
                raise InputError(
                    f"tool_frame: no frame {tool_frame!r} in the model (frames: {names})")
            self.tool_frame_id = model.getFrameId(tool_frame)
        self.tool_frame = model.frames[self.tool_frame_id].name
        self.friction = Friction.make(self.n_joints, coulomb=np.asarray(model.friction, float),
                                      viscous=np.asarray(model.damping, float))
        self.limits = model_limits(model, tau_max, qd_max)
        #: The compiled dynamics and kinematics of the model (:mod:`preshape.robots.rigid_body`).
        self.dynamics = RigidBodyDynamics.from_pinocchio(model)

    # ----------------------------------------------------------- construction
    @classmethod
    def from_urdf(cls, path: str | os.PathLike, tool_frame: str | None = None, *,
                  qd_max: ArrayLike | None = None, tau_max: ArrayLike | None = None,
                  armature: ArrayLike | None = None, name: str | None = None) -> PinocchioRobot:
        """Robot from a URDF file (``pinocchio.buildModelFromUrdf``); see the module docstring.

        Limits come from each joint's ``<limit lower upper velocity effort>``; a joint
        without a velocity limit (and no ``qd_max``) is a
        :class:`~preshape.exceptions.PreshapeWarning`.

        Parameters
        ----------
        path : str or path-like
            The URDF file.
        tool_frame : str, optional
            Name of the frame whose origin is the tool point (default: the model's last frame).
        qd_max : float or array_like, shape (n_joints,), optional
            Velocity limits, rad/s, replacing the file's.
        tau_max : float or array_like, shape (n_joints,), optional
            Symmetric torque limits, N·m, replacing the file's.
        armature : float or array_like, shape (n_joints,), optional
            Rotor inertia reflected to each joint, kg·m² (URDF has no field for it).
        name : str, optional
            Robot name (default: the URDF's ``<robot name>``).
        """
        pin = import_pinocchio()
        path = cls._existing(path)
        with _NativeStderr() as said:
            try:
                model = pin.buildModelFromUrdf(str(path))
            except (ValueError, RuntimeError) as exc:
                msg = " ".join(str(exc).split())
                raise InputError(f"path: Pinocchio cannot read the URDF file {str(path)!r}: "
                                 f"{msg[:300]}{said.why()}") from None
        robot = cls(model, tool_frame, tau_max=tau_max, qd_max=qd_max, armature=armature,
                    name=name)
        if qd_max is None:
            robot._warn_no_velocity_limit(path, "its joints' <limit velocity=...>", "from_urdf")
        return robot

    @classmethod
    def from_mjcf(cls, path: str | os.PathLike, tool_frame: str | None = None, *,
                  qd_max: ArrayLike | None = None, tau_max: ArrayLike | None = None,
                  armature: ArrayLike | None = None, name: str | None = None) -> PinocchioRobot:
        """Robot from a MuJoCo MJCF file (``pinocchio.buildModelFromMJCF``), as MuJoCo reads it.

        The root body's pose, ``<option gravity>``, joint ranges, actuator torque ranges
        and ``<custom><numeric name="qd_max">`` are read from the file as the module
        docstring says; a joint without a velocity limit (and no ``qd_max``) is a
        :class:`~preshape.exceptions.PreshapeWarning`.

        Parameters
        ----------
        path : str or path-like
            The MJCF file.
        tool_frame : str, optional
            Name of the frame whose origin is the tool point (default: the model's last frame).
        qd_max : float or array_like, shape (n_joints,), optional
            Velocity limits, rad/s, replacing the file's.
        tau_max : float or array_like, shape (n_joints,), optional
            Symmetric torque limits, N·m, replacing the file's.
        armature : float or array_like, shape (n_joints,), optional
            Rotor inertia reflected to each joint, kg·m², replacing the file's.
        name : str, optional
            Robot name (default: the MJCF's ``<mujoco model>``).

        Raises
        ------
        InputError
            The file is missing or malformed, has joints outside its first body tree, an
            unreadable root pose, or a joint whose actuators cannot push both ways.
        """
        pin = import_pinocchio()
        path = cls._existing(path)
        root = mjcf_root(path)
        body = mjcf_root_body(root, path)
        pose = mjcf_pose(body, *mjcf_compiler(root, path),
                          f"body {body.get('name')!r}" if body.get("name") else "root body")
        with _NativeStderr() as said:
            try:
                model = pin.buildModelFromMJCF(str(path))
            except (ValueError, RuntimeError) as exc:
                msg = " ".join(str(exc).split("message:")[-1].split())
                raise InputError(f"path: Pinocchio cannot read the MJCF file {str(path)!r}: "
                                 f"{msg[:300]}{said.why()}") from None
        model.gravity.linear = mjcf_gravity(root, path)
        place_root(pin, model, body.get("name"), pose, path)
        mjcf_limits(model, root, path)
        numeric = mjcf_numeric(root, "qd_max", int(model.nv), path)
        if numeric is not None:
            model.velocityLimit[:] = per_joint(f"custom.numeric 'qd_max' (in {str(path)!r})",
                                               numeric, int(model.nv), positive=True)
        robot = cls(model, tool_frame, tau_max=tau_max, qd_max=qd_max, armature=armature,
                    name=name)
        if qd_max is None:
            robot._warn_no_velocity_limit(
                path, 'MJCF has no velocity field; preshape reads <custom><numeric '
                      'name="qd_max" data="..."/>', "from_mjcf")
        return robot

    def _warn_no_velocity_limit(self, path: Path, where: str, loader: str) -> None:
        missing = np.flatnonzero(np.isinf(self.limits.qd_max))
        if missing.size:
            joints = ", ".join(f"{joint_name(j)} ({self.model.names[j + 1]})" for j in missing.tolist())
            warnings.warn(
                f"{self.name}: {str(path)!r} gives no velocity limit for {joints} ({where}); "
                "planning will drive them at any speed. Give the limits with qd_max= (rad/s, "
                f"e.g. PinocchioRobot.{loader}(path, qd_max=[...])) or the scenario field "
                "robot.limits.qd_max", PreshapeWarning, stacklevel=3)

    def limits_summary(self) -> str:
        """The limits of every joint on one line, e.g. ``"UR5e: joint 1 (shoulder_pan_joint)
        q [-6.28, 6.28] rad, qd 3.14 rad/s, tau ±150 N·m; joint 2 ..."``.

        Returns
        -------
        str
            Position range, velocity limit and torque range per joint (3 significant
            digits; ``unbounded`` where there is no limit; m, m/s and N for prismatic
            joints).
        """
        lim, parts = self.limits, []
        for j in range(self.n_joints):
            prismatic = self.model.joints[j + 1].shortname().startswith("JointModelP")
            u, f = ("m", "N") if prismatic else ("rad", "N·m")
            qd = "unbounded" if np.isinf(lim.qd_max[j]) else f"{fmt(lim.qd_max[j])} {u}/s"
            parts.append(
                f"{joint_name(j)} ({self.model.names[j + 1]}) "
                f"q {range_text(lim.q_min[j], lim.q_max[j], u)}, qd {qd}, "
                f"tau {range_text(lim.tau_min[j], lim.tau_max[j], f, symmetric_sign=True)}")
        return f"{self.name}: " + "; ".join(parts)

    def with_friction(self, friction: Friction) -> PinocchioRobot:
        """The same robot with other friction (it replaces the model's, damping included).

        Parameters
        ----------
        friction : Friction
            The new joint friction.
        """
        return self._copy(friction=friction)

    def with_limits(self, limits: JointLimits) -> PinocchioRobot:
        """The same robot with other limits.

        Parameters
        ----------
        limits : JointLimits
            The new joint limits.
        """
        return self._copy(limits=limits)

    def _copy(self, **attrs) -> PinocchioRobot:
        import copy

        new = copy.copy(self)
        new.data = self.model.createData()
        for key, value in attrs.items():
            setattr(new, key, value)
        return new

    @staticmethod
    def _existing(path) -> Path:
        p = Path(path)
        if not p.is_file():
            raise InputError(f"path: robot model file {str(p)!r} does not exist")
        return p

    # -------------------------------------------------------------- dynamics
    # compiled over whole batches (robots.rigid_body; checked against Pinocchio's own
    # algorithms and MuJoCo in tests/test_rigid_body.py)
    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        return self.dynamics.mass_matrix(q)

    def bias(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        return self.dynamics.bias(q, qd)

    def gravity(self, q: ArrayLike) -> np.ndarray:
        return self.dynamics.gravity(q)

    def path_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, c)`` of :meth:`Robot.path_dynamics`, in one compiled pass per sample.

        Parameters
        ----------
        q, dq, ddq : array_like, shape (n_samples, n_joints)
            ``q`` (rad), ``q'``, ``q''`` along the path.

        Returns
        -------
        a, b, c : ndarray, shape (n_samples, n_joints)
            ``M q'``, ``M q'' + h(q, q')``, ``g(q)`` (armature included).
        """
        return self.dynamics.path_coefficients(q, dq, ddq)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, friction: bool = True
                         ) -> np.ndarray:
        """Joint torques by the recursive Newton-Euler algorithm (armature included) plus
        friction and damping, N·m.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n_samples, n_joints)
            Positions (rad), velocities (rad/s), accelerations (rad/s²).
        friction : bool
            Add :attr:`friction` (Coulomb + viscous, the viscous part being the joint
            damping).

        Returns
        -------
        ndarray, shape (n_samples, n_joints)
        """
        tau = self.dynamics.inverse_dynamics(q, qd, qdd)
        return tau + self.friction.torque(as_samples("qd", qd, self.n_joints)) if friction else tau

    # ------------------------------------------------------------ kinematics
    def forward_kinematics(self, q: ArrayLike) -> np.ndarray:
        return self.dynamics.frame_pose(q, self.tool_frame_id)[:, :3, 3]

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        return self.dynamics.frame_jacobian(q, self.tool_frame_id)[:, :3]

    def jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """``J'(q, qd) qd`` of the tool point (its classical acceleration at ``qdd = 0``), m/s².

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint positions, rad.
        qd : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint velocities, rad/s.

        Returns
        -------
        ndarray, shape (n_samples, 3)
            World-frame tool-point acceleration at zero joint acceleration, m/s².
        """
        return self.dynamics.frame_jacobian_dot_qd(q, qd, self.tool_frame_id)[:, :3]

    # ------------------------------------------------- tool-frame pose kinematics
    # (for preshape.paths.tool.ToolPath; twists are (linear, angular) in world axes,
    # Pinocchio's LOCAL_WORLD_ALIGNED)
    def tool_pose(self, q: ArrayLike) -> np.ndarray:
        """Poses of ``tool_frame`` (tool to world), shape ``(n_samples, 4, 4)`` (m).

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint positions, rad.

        Returns
        -------
        ndarray, shape (n_samples, 4, 4)
            Homogeneous transforms: rotation ``[:3, :3]``, origin ``[:3, 3]`` (m).
        """
        return self.dynamics.frame_pose(q, self.tool_frame_id)

    def tool_jacobian(self, q: ArrayLike) -> np.ndarray:
        """Jacobian of ``tool_frame``, shape ``(n_samples, 6, n_joints)`` (LOCAL_WORLD_ALIGNED).

        Rows 0-2: velocity of the frame's origin (m/rad), rows 3-5: angular velocity
        (rad/rad), world axes.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint positions, rad.
        """
        return self.dynamics.frame_jacobian(q, self.tool_frame_id)

    def tool_pose_jacobian(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`tool_pose` and :meth:`tool_jacobian` from one kinematics pass per sample.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint positions, rad.

        Returns
        -------
        T : ndarray, shape (n_samples, 4, 4)
        J : ndarray, shape (n_samples, 6, n_joints)
        """
        T, J, _ = self.dynamics.frame_kinematics(q, np.zeros_like(as_samples("q", q, self.n_joints)),
                                                 self.tool_frame_id)
        return T, J

    def tool_jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """``J'(q, qd) qd`` of :meth:`tool_jacobian`, shape ``(n_samples, 6)``.

        The classical acceleration of the frame's origin (m/s²) and its angular
        acceleration (rad/s²), world axes, at zero joint acceleration.

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint positions, rad.
        qd : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint velocities, rad/s.
        """
        return self.dynamics.frame_jacobian_dot_qd(q, qd, self.tool_frame_id)

    def tool_jacobian_dot(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """``dJ/dt`` of :meth:`tool_jacobian` along ``qd``, shape ``(n_samples, 6, n_joints)``.

        ``computeJointJacobiansTimeVariation`` and ``getFrameJacobianTimeVariation``
        (LOCAL_WORLD_ALIGNED: the time derivative of the matrix itself, so
        ``tool_jacobian_dot(q, qd) @ qd == tool_jacobian_dot_qd(q, qd)``).

        Parameters
        ----------
        q : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint positions, rad.
        qd : array_like, shape (n_samples, n_joints) or (n_joints,)
            Joint velocities, rad/s.
        """
        q = as_samples("q", q, self.n_joints)
        qd = as_samples("qd", qd, self.n_joints)
        pin, out = self._pin, np.empty((q.shape[0], 6, self.n_joints))
        for i in range(q.shape[0]):
            pin.computeJointJacobiansTimeVariation(self.model, self.data, q[i], qd[i])
            pin.updateFramePlacement(self.model, self.data, self.tool_frame_id)
            out[i] = pin.getFrameJacobianTimeVariation(self.model, self.data, self.tool_frame_id,
                                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return out
