"""The simulated plant: a robot under independent joint controllers, integrated accurately.

Model
-----
The true robot (:class:`~preshape.robots.base.Robot`, possibly with friction the planner
does not know) is driven by one of the controllers of :mod:`preshape.controllers` (or an
:class:`~preshape.controllers.industrial.IndustrialController`), simulated with exactly the
timing semantics documented there: a digital law reads the reference sample ``y_k``
(``yd_k``) and the measured state at ``t_k = k dt``, and its output is held until
``t_{k+1}``; a continuous law (``controller.dt is None``) sees the reference as the cubic
Hermite interpolant of its samples on the plant grid (positions with velocities as
slopes). The DDA driver's velocity loop is continuous: its torque
``kt kva (kdc v_k - kfb qd(t))`` is part of the integrated dynamics, not held.

Unmodeled dynamics (:class:`Unmodeled`, each switchable):

* ``friction``: extra motor friction (Coulomb + viscous) added to the robot's own.
  Coulomb friction uses a stick/slip model with equal static and kinetic levels: a
  sliding joint whose velocity reaches zero is stopped exactly there (the crossing is
  located inside the substep); it stays stuck while the torque needed to hold it is
  within its Coulomb level and otherwise slides on in the direction of the net torque;
  a stuck joint breaks away once the holding torque exceeds the Coulomb level. There is
  no smoothing and no chatter: within a mode the dynamics are smooth.
* ``counts_per_rev``: encoder quantization. The measured position is the nearest count,
  ``round(q cpr / 2 pi) 2 pi / cpr``. Digital laws that use a measured velocity (``PD``
  with ``derivative="velocity"``, ``PositionServo``, ``PID``) then get the backward
  difference of the quantized positions (``0`` at ``k = 0``), as an encoder-only servo
  does (a ``PositionServo`` with ``feedback="backward"`` uses that difference always;
  the other feedbacks, MuJoCo's integrators, are refused). The DDA driver's velocity
  loop uses the true motor speed (the driver's internal tachometer signal); it is not
  quantized.
* ``tau_limit``: symmetric saturation of the commanded torque, per joint (N·m). Clipping
  is checked at every integration substep; each saturated joint is reported once per
  run in ``run.meta["events"]`` (kind ``"torque_saturation"``, the joint, the first time,
  the number of saturated control intervals ``count`` and the largest excess
  ``amount``, N·m) and by one :class:`~preshape.exceptions.SaturationWarning` (unless
  ``warn=False``).
* ``current_lag``: first-order lag (time constant, s) between the commanded and the
  motor torque, ``tau_a' = (tau_c - tau_a) / T``, starting at ``tau_a = 0``.
* ``delay``: computation delay in control samples: the digital law's output computed at
  ``t_k`` is applied from ``t_{k+delay}``; zero torque is applied before the first one.

Integration: ``substeps`` classical RK4 steps per control interval over the state
``q, qd`` (plus the lagged torque and the continuous PID integral), in compiled numba
kernels (:mod:`preshape.plants.kernels`). A :class:`~preshape.robots.planar.PlanarArm`
uses the closed-form dynamics of its lumped parameters; any other robot goes through its
numpy ``mass_matrix``/``bias`` (slower, same integrator).

Run
---
``run.q``, ``run.qd``: measured positions and velocities at ``t_k`` (``record="true"``:
the true state); ``run.tau``: the torque applied at ``t_k`` (commanded, after saturation
and current lag) — for a digital law without velocity loop or lag, the torque held over
``[t_k, t_{k+1})``; for the DDA, the driver's torque monitor sampled at ``t_k``.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import controllers as C
from ..controllers.industrial import IndustrialController
from ..exceptions import ControllerError, InputError, PlantError, SaturationWarning
from ..robots.base import Friction, Robot, as_samples, per_joint
from ..robots.planar import PlanarArm
from ..trajectory import Trajectory
from ._layout import (LAW_CONT, LAW_DDA, LAW_DTF, LAW_INDUSTRIAL, LAW_PD, LAW_PID, LAW_SERVO,
                     pack)
from .base import Plant

#: Most integration substeps per control period (a short ``current_lag`` needs
#: ``2 dt / current_lag`` of them): beyond it a run takes minutes per second of motion.
MAX_SUBSTEPS = 1000


@dataclass(frozen=True)
class Unmodeled:
    """Unmodeled dynamics of a simulated plant (each switchable; see the module docstring).

    Parameters
    ----------
    friction : Friction, optional
        Extra (motor) friction, added to the robot's own.
    counts_per_rev : float, optional
        Encoder resolution of the measurement, counts per revolution (DDA: 65,536).
    tau_limit : array_like, shape (n_joints,), optional
        Symmetric torque saturation, N·m (DDA: 30).
    current_lag : float, optional
        Time constant of the first-order torque lag, s.
    delay : int
        Computation delay, control samples.
    """

    friction: Friction | None = None
    counts_per_rev: float | None = None
    tau_limit: np.ndarray | float | None = None
    current_lag: float | None = None
    delay: int = 0

    def __post_init__(self) -> None:
        if self.counts_per_rev is not None and not (np.isfinite(self.counts_per_rev)
                                                    and self.counts_per_rev > 0):
            raise InputError(f"unmodeled.counts_per_rev: must be > 0, got {self.counts_per_rev}")
        if self.current_lag is not None and not (np.isfinite(self.current_lag)
                                                 and self.current_lag > 0):
            raise InputError(f"unmodeled.current_lag: must be > 0 s, got {self.current_lag}")
        if int(self.delay) != self.delay or self.delay < 0:
            raise InputError(f"unmodeled.delay: must be a whole number of samples >= 0, "
                             f"got {self.delay}")


def _law(controller, n: int):
    """Kernel law code, gain rows (n, 8) and transfer-function rows (n, L)."""
    g = np.zeros((n, 8))
    tf = np.zeros((n, 1)), np.ones((n, 1))
    cont = controller.dt is None
    deriv = 1.0 if getattr(controller, "derivative", "difference") == "velocity" else 0.0
    if isinstance(controller, C.PD):
        if cont:
            g[:, 0], g[:, 1] = controller.kp, controller.kv
            return LAW_CONT, g, tf
        g[:, 0], g[:, 1], g[:, 2] = controller.kp, controller.kv, deriv
        return LAW_PD, g, tf
    if isinstance(controller, C.PositionServo):
        if controller.feedback not in ("sampled", "backward"):
            raise InputError(
                f"controller: a PositionServo with feedback={controller.feedback!r} is how a MuJoCo "
                "integrator applies a position actuator, not a law a drive runs; SimulatedPlant "
                "simulates 'sampled' and 'backward' servos (run the MuJoCo model with MujocoPlant)")
        if cont:
            g[:, 0], g[:, 3] = controller.kp, controller.kv
            return LAW_CONT, g, tf
        g[:, 0], g[:, 1] = controller.kp, controller.kv
        g[:, 2] = 1.0 if controller.feedback == "backward" else 0.0
        return LAW_SERVO, g, tf
    if isinstance(controller, C.PID):
        if cont:
            g[:, 0], g[:, 1], g[:, 2] = controller.kp, controller.kd, controller.ki
            return LAW_CONT, g, tf
        g[:, 0], g[:, 1], g[:, 2], g[:, 3] = controller.kp, controller.ki, controller.kd, deriv
        return LAW_PID, g, tf
    if isinstance(controller, C.DDACascade):
        if cont:
            kp, kv, kb = controller.equivalent_pd()
            g[:, 0], g[:, 1], g[:, 3] = kp, kv, kb
            return LAW_CONT, g, tf
        g[:, :6] = np.stack([controller.kp, controller.kv, controller.kdc, controller.kva,
                             controller.kt, controller.kfb], axis=1)
        g[:, 6], g[:, 7] = controller.counts_per_rad, deriv
        return LAW_DDA, g, tf
    if isinstance(controller, C.TransferFunction):
        if cont:
            raise InputError("controller: a continuous TransferFunction is not simulated by "
                             "SimulatedPlant; give it a sample period dt (discrete in z)")
        length = max(len(a) for a in controller.den)
        b_rows, a_rows = np.zeros((n, length)), np.zeros((n, length))
        for j, (b, a) in enumerate(zip(controller.num, controller.den, strict=True)):
            if len(b) > len(a):
                raise ControllerError(
                    f"controller.num of joint {j + 1} has degree {len(b) - 1} above the "
                    f"denominator's {len(a) - 1}: the law is not causal")
            # descending powers of z -> coefficients of z^-i (i = 0..len(a)-1)
            a_rows[j, :len(a)] = a
            b_rows[j, len(a) - len(b):len(a)] = b
        return LAW_DTF, g, (b_rows, a_rows)
    if isinstance(controller, IndustrialController):
        return LAW_INDUSTRIAL, controller.kernel_gains(), tf
    raise InputError(f"controller: unsupported type {type(controller).__name__}")


def _trusted_trajectory(t, q, qd, tau, meta) -> Trajectory:
    """A Trajectory from arrays the plant has already validated (finite — checked after
    the kernel —, float64 of shape (K, n), ``t`` the increasing grid ``k dt``), without
    the constructor's second validation pass (a third of a batch's cost per run)."""
    traj = object.__new__(Trajectory)
    for f in dataclasses.fields(Trajectory):
        if f.default is not dataclasses.MISSING:
            setattr(traj, f.name, f.default)
        elif f.default_factory is not dataclasses.MISSING:
            setattr(traj, f.name, f.default_factory())
    traj.t, traj.q, traj.qd, traj.tau, traj.meta = t, q, qd, tau, meta
    return traj


class SimulatedPlant(Plant):
    """A simulated robot under its joint controllers (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The true robot (its friction is part of the plant).
    controller : PD, PositionServo, PID, DDACascade, TransferFunction or IndustrialController
        The joint controller, simulated with the timing semantics of
        :mod:`preshape.controllers`.
    unmodeled : Unmodeled, optional
        Unmodeled dynamics (default none).
    dt : float, optional
        Control (and recording) period, s. Default ``controller.dt``; required for a
        continuous controller; must equal ``controller.dt`` for a digital one.
    substeps : int, optional
        RK4 substeps per control period. Default: 1 for a digital law (its torque is
        held, so the motion over one period is smooth: 1e-11 rad against solve_ivp on the
        DDA), 4 for a continuous law, and at least ``2 dt / current_lag`` with a current
        lag (RK4 needs steps well below the lag's time constant).
    settle : float
        Time recorded after the reference ends, s.
    q0 : array_like, shape (n_joints,), optional
        Initial position (at rest), rad. Default: :meth:`Plant.initial_position` — the
        reference's ``meta["q0"]`` (set by preshaping: the desired start) or its first
        sample. (Under gravity the loop is not in equilibrium there; see
        :meth:`rest_position` for the loop's own rest.)
    record : {"measured", "true"}
        Whether runs report the measured (quantized) or the true joint state.
    warn : bool
        Issue a :class:`SaturationWarning` per saturated joint and run.
    parallel : bool
        Spread the runs of a batch over numba's threads (results are identical; off by
        default: on a machine with 2 shared cores it was measured slower).

    Examples
    --------
    >>> import numpy as np
    >>> from preshape.controllers import PD
    >>> from preshape.robots import PlanarArm
    >>> arm = PlanarArm(0.4, 0.3, 1.0, 0.2, 0.1)
    >>> plant = SimulatedPlant(arm, PD([200.0, 50.0], [20.0, 5.0], dt=1e-3))
    >>> t = np.arange(0, 0.2, 1e-3)
    >>> ref = Trajectory(t, np.c_[0.5 * t, -t], np.tile([0.5, -1.0], (t.size, 1)))
    >>> plant.run(ref).n_samples
    300
    """

    has_torque_measurement = True

    def __init__(self, robot: Robot, controller: C.Controller, *, unmodeled: Unmodeled | None = None,
                 dt: float | None = None, substeps: int | None = None, settle: float = 0.1,
                 q0: ArrayLike | None = None, record: str = "measured", warn: bool = True,
                 parallel: bool = False) -> None:
        if not isinstance(robot, Robot):
            raise InputError(f"robot: expected a preshape Robot, got {type(robot).__name__}")
        n = robot.n_joints
        if controller.n_joints != n:
            raise InputError(f"controller has {controller.n_joints} joints, the robot has {n}")
        cdt = controller.dt
        if cdt is None:
            if dt is None:
                raise InputError("dt: a continuous controller needs the recording period dt (s)")
        elif dt is None:
            dt = cdt
        elif abs(dt - cdt) > 1e-12 * cdt:
            raise InputError(f"dt: {dt} s differs from the digital controller's period {cdt} s")
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt: must be > 0 s, got {dt}")
        lag = (unmodeled or Unmodeled()).current_lag
        if substeps is None:
            substeps = 4 if cdt is None else 1
            if lag:
                need = np.ceil(2 * dt / lag - 1e-9)
                if need > MAX_SUBSTEPS:
                    raise InputError(
                        f"unmodeled.current_lag: {lag:g} s needs {need:.4g} integration substeps per "
                        f"control period of {dt:g} s, more than {MAX_SUBSTEPS} (MAX_SUBSTEPS): "
                        f"give current_lag >= {2 * dt / MAX_SUBSTEPS:g} s")
                substeps = max(substeps, int(need))
        if int(substeps) != substeps or not 1 <= substeps <= MAX_SUBSTEPS:
            raise InputError(f"substeps: must be a whole number in [1, {MAX_SUBSTEPS}], got {substeps}")
        if not (np.isfinite(settle) and settle >= 0):
            raise InputError(f"settle: must be >= 0 s, got {settle}")
        if record not in ("measured", "true"):
            raise InputError(f"record: expected 'measured' or 'true', got {record!r}")
        self.robot, self.controller = robot, controller
        self.unmodeled = unmodeled or Unmodeled()
        self.n_joints, self.dt, self.substeps, self.settle = n, dt, int(substeps), float(settle)
        self.record, self.warn, self.parallel = record, warn, bool(parallel)
        self.q0 = None if q0 is None else as_samples("q0", q0, n)[0]
        um = self.unmodeled
        if cdt is None and (um.counts_per_rev or um.delay):
            raise InputError("unmodeled: quantization and delay need a digital controller (dt)")
        self._law, self._gains, (self._tf_b, self._tf_a) = _law(controller, n)
        fr = robot.friction
        coul, visc = fr.coulomb.astype(float).copy(), fr.viscous.astype(float).copy()
        rotor = np.zeros(n)
        if um.friction is not None:
            coul = coul + per_joint("unmodeled.friction.coulomb", um.friction.coulomb, n)
            visc = visc + per_joint("unmodeled.friction.viscous", um.friction.viscous, n)
        tau_lim = np.full(n, np.inf)
        if um.tau_limit is not None:
            tau_lim = per_joint("unmodeled.tau_limit", um.tau_limit, n, positive=True)
        if isinstance(controller, IndustrialController):
            r_rot, r_c, r_v = controller.reflected()
            rotor, coul, visc = rotor + r_rot, coul + r_c, visc + r_v
            if controller.tau_max is not None:
                tau_lim = np.minimum(tau_lim, controller.tau_max)
        self._coul, self._visc, self._rotor, self._tau_lim = coul, visc, rotor, tau_lim
        if isinstance(robot, PlanarArm):
            kp = robot.kernel_params
            self._model, self._rp = int(kp[0]), kp[1:6].copy()
        else:
            self._model, self._rp = 2, np.zeros(5)
        self._cpr = 0.0 if not um.counts_per_rev else um.counts_per_rev / (2 * np.pi)
        self._lag = 0.0 if um.current_lag is None else float(um.current_lag)
        h = dt / self.substeps
        if self._lag and self._lag < h:
            raise InputError(
                f"unmodeled.current_lag: {self._lag:g} s is shorter than the integration step "
                f"{h:g} s; use substeps >= {int(np.ceil(dt / self._lag))}")

    # ------------------------------------------------------------------ runs
    def run(self, reference: Trajectory) -> Trajectory:
        """Run one reference; see the module docstring for what the run holds.

        Parameters
        ----------
        reference : Trajectory
            Reference positions (and velocities), shape (n_samples, n_joints), rad.
        """
        return self.run_batch([reference])[0]

    def run_batch(self, references: Sequence[Trajectory]) -> list[Trajectory]:
        """Run many references in one compiled loop (e.g. one per candidate gain set).

        Parameters
        ----------
        references : sequence of Trajectory
            Each of shape (n_samples, n_joints); durations may differ.

        Returns
        -------
        list of Trajectory
            One run per reference, identical to :meth:`run` of each.
        """
        # here: a scenario that only checks its plant (a plan) does not load the 16 kernels
        from . import kernels as K

        if isinstance(references, Trajectory):
            raise InputError("references: expected a sequence of Trajectory, got one Trajectory")
        grids = [self._on_grid(r) for r in references]
        if not grids:
            return []
        n, nb = self.n_joints, len(grids)
        ks = np.array([g[0].size for g in grids], dtype=np.int64)
        kmax = int(ks.max())
        Y, YD = np.empty((nb, kmax, n)), np.empty((nb, kmax, n))
        Q0, YPRE = np.empty((nb, n)), np.empty((nb, n))
        for b, (_t, y, yd) in enumerate(grids):
            Q0[b] = self.initial_position(references[b]) if self.q0 is None else self.q0
            YPRE[b] = self.reference_before(references[b])
            if isinstance(self.controller, IndustrialController):
                y, yd = self.controller.setpoints(y)
                YPRE[b] = y[0]
            Y[b, :y.shape[0]], YD[b, :y.shape[0]] = y, yd
            Y[b, y.shape[0]:], YD[b, y.shape[0]:] = y[-1], 0.0
        Q, QD, QM, QDM, TAU = (np.zeros((nb, kmax, n)) for _ in range(5))
        sat_count = np.zeros((nb, n), dtype=np.int64)
        sat_first, sat_max = np.full((nb, n), -1.0), np.zeros((nb, n))
        dyn: K.DynamicsCallback | None = None
        if self._model == 2:
            robot = self.robot

            def dyn_robot(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                return (np.ascontiguousarray(robot.mass_matrix(q[None])[0], dtype=float),
                        np.ascontiguousarray(robot.bias(q[None], qd[None])[0], dtype=float))

            dyn = dyn_robot
        with K.generic_dynamics(dyn):
            P = pack(self._model, self._rp, n, self._law, self._lag, self.dt, self._rotor,
                       self._coul, self._visc, self._tau_lim, self._gains)
            kernel = K.simulate_batch if self._model == 2 or nb < 2 or not self.parallel \
                else K.simulate_batch_parallel
            kernel(P, self._tf_b, self._tf_a, self.substeps, Y, YD, ks, Q0, YPRE, self._cpr,
                   int(self.unmodeled.delay), Q, QD, QM, QDM, TAU, sat_count, sat_first, sat_max)
        if not (np.isfinite(Q).all() and np.isfinite(TAU).all()):
            b, k, j = np.argwhere(~(np.isfinite(Q) & np.isfinite(TAU)))[0]
            raise PlantError(f"simulation diverged: joint {j + 1} of run {b + 1} is not finite "
                             f"at t = {k * self.dt:.6g} s (unstable loop or step too long)")
        runs = []
        for b, (tk, _y, _yd) in enumerate(grids):
            kb = ks[b]
            events = [{"kind": "torque_saturation", "joint": j + 1, "t": float(sat_first[b, j]),
                       "count": int(sat_count[b, j]), "amount": float(sat_max[b, j]),
                       "limit": float(self._tau_lim[j])}
                      for j in range(n) if sat_count[b, j] > 0]
            if self.record == "measured":
                q, qd = QM[b, :kb], QDM[b, :kb]
            else:
                q, qd = Q[b, :kb], QD[b, :kb]
            meta = {"plant": "simulated", "dt": self.dt,
                    "controller": type(self.controller).__name__, "substeps": self.substeps,
                    "record": self.record, "events": events}
            runs.append(_trusted_trajectory(tk.copy(), q.copy(), qd.copy(), TAU[b, :kb].copy(),
                                            meta))
        if self.warn:
            self._warn(runs)
        return runs

    def rest_position(self, y0: ArrayLike) -> np.ndarray:
        """Where the loop holds the robot at rest under the constant reference ``y0``.

        The controller's first output for a constant error ``e`` is ``k0 e`` (PD,
        PositionServo: ``kp``; PID and the industrial PID: ``kp + ki dt``; DDACascade:
        its equivalent ``Kp``; a discrete transfer function: ``b0 / a0``); at rest it
        balances gravity, ``k0 (y0 - q0) = g(q0)``, solved by Newton's method. Without
        gravity this is ``y0``.

        Parameters
        ----------
        y0 : array_like, shape (n_joints,)
            First reference sample, rad.

        Returns
        -------
        ndarray, shape (n_joints,)
            Rest position, rad.
        """
        y0 = as_samples("y0", y0, self.n_joints)[0, :]
        if not np.any(self.robot.gravity(y0)):
            return y0.copy()
        k0 = self._first_gain()
        q = y0.copy()
        eye = np.eye(self.n_joints)
        for _ in range(50):
            r = k0 * (y0 - q) - self.robot.gravity(q)[0]
            jac = -np.diag(k0) - np.stack(
                [(self.robot.gravity(q + 1e-7 * eye[j])[0] - self.robot.gravity(q)[0]) / 1e-7
                 for j in range(self.n_joints)], axis=1)
            step = np.linalg.solve(jac, -r)
            q = q + step
            if np.max(np.abs(step)) < 1e-14:
                break
        return q

    def _first_gain(self) -> np.ndarray:
        """``k0``: the law's first output per unit of constant error, N·m/rad."""
        c, dt = self.controller, self.dt
        if isinstance(c, (C.PD, C.PositionServo)):
            return c.kp.copy()
        if isinstance(c, (C.PID, IndustrialController)):
            return c.kp + (0.0 if c.dt is None else c.ki * dt)
        if isinstance(c, C.DDACascade):
            return c.equivalent_pd()[0]
        return self._tf_b[:, 0] / self._tf_a[:, 0]

    def _on_grid(self, reference: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, y, yd)`` of :meth:`reference_on_grid`, with a shortcut for a reference
        already sampled on the first ``k dt``: its samples are kept and the settle time
        appended at rest (exactly what the interpolation gives there, without its cost)."""
        if not isinstance(reference, Trajectory):
            raise InputError(f"references: expected Trajectory objects, got "
                             f"{type(reference).__name__}")
        tk = self.sample_times(reference)
        m = reference.n_samples
        if (reference.n_joints == self.n_joints and m <= tk.size
                and np.max(np.abs(reference.t - tk[:m])) <= 1e-9 * self.dt):
            q = np.empty((tk.size, self.n_joints))
            qd = np.zeros((tk.size, self.n_joints))
            q[:m], q[m:] = reference.q, reference.q[-1]
            qd[:m] = reference.qd
            return tk, q, qd
        g = self.reference_on_grid(reference)
        return g.t, g.q, g.qd

    def _warn(self, runs: list[Trajectory]) -> None:
        """One SaturationWarning per saturated joint (aggregated over the runs)."""
        for j in range(self.n_joints):
            ev = [e for r in runs for e in r.meta["events"] if e["joint"] == j + 1]
            if not ev:
                continue
            first = min(e["t"] for e in ev)
            worst = max(e["amount"] for e in ev)
            count = sum(e["count"] for e in ev)
            where = f" in {len(ev)} of {len(runs)} runs" if len(runs) > 1 else ""
            warnings.warn(
                f"torque of joint {j + 1} saturated at ±{self._tau_lim[j]:g} N·m in {count} "
                f"control intervals{where}, first at t = {first:.4f} s, largest excess "
                f"{worst:.3g} N·m", SaturationWarning, stacklevel=3)
