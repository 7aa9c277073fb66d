"""The plant interface: a robot under its own controller, driven by a reference.

A plant takes a reference trajectory (what is sent to the controller: positions ``y``,
and velocities where the controller uses them) and returns a *run*: a
:class:`~preshape.trajectory.Trajectory` of the measured joint positions ``q`` and
velocities ``qd`` at the controller's sample times ``t_k = k * dt`` (``qdd`` is None),
with ``tau`` the applied torques where the plant can measure them (None otherwise).

Timing: the controller reads reference sample ``k`` at ``t_k``. A reference sampled on
another grid is interpolated (positions by Hermite splines with their velocities) onto
``t_k``; after its last sample the reference holds its final value. A run lasts the
reference's duration plus ``settle`` seconds (default :attr:`Plant.settle`).

Start: the robot is at rest at :meth:`Plant.initial_position` when the run starts: the
reference's ``meta["q0"]`` when present (a preshaped reference starts away from the
desired start ``x_d(0)``, where the robot actually is; :func:`preshape.preshaping.preshape`
records it), else the reference's first sample.

``run.meta`` carries what the plant observed: ``"plant"`` (its kind), ``"dt"``, and
``"events"``, a list of saturation/clipping events (``{"kind", "joint", "t", "amount"}``;
every such event is also issued as a :class:`~preshape.exceptions.SaturationWarning`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from ..exceptions import InputError
from ..trajectory import MAX_SAMPLES, Trajectory


class Plant(ABC):
    """Abstract plant.

    Attributes
    ----------
    n_joints : int
        Joint count.
    dt : float
        Controller sample period, s.
    settle : float
        Extra time recorded after the reference ends, s.
    has_torque_measurement : bool
        Whether runs carry measured torques.
    """

    n_joints: int
    dt: float
    settle: float = 0.0
    has_torque_measurement: bool = False

    @abstractmethod
    def run(self, reference: Trajectory) -> Trajectory:
        """Run one reference and return the measured run (see the module docstring).

        Parameters
        ----------
        reference : Trajectory
            Reference positions ``y`` (and velocities), shape (n_samples, n_joints), rad
            (rad/s), with its sample times ``t``, shape (n_samples,), s.

        Returns
        -------
        Trajectory
            The run: measured ``q`` (rad) and ``qd`` (rad/s), shape (K, n_joints), at
            :meth:`sample_times`; ``tau`` (N·m) where measured.
        """

    def run_batch(self, references: Sequence[Trajectory]) -> list[Trajectory]:
        """Run several references; the default runs them one after another.

        Plants that can, vectorize (one compiled loop over the whole batch).

        Parameters
        ----------
        references : sequence of Trajectory
            Each of shape (n_samples, n_joints), rad; durations may differ.

        Returns
        -------
        list of Trajectory
            One run per reference, as :meth:`run` returns it.
        """
        return [self.run(r) for r in references]

    # ---------------------------------------------------------------- helpers
    def sample_times(self, reference: Trajectory) -> np.ndarray:
        """Controller sample times ``k * dt`` covering the reference plus :attr:`settle`, shape (K,).

        Parameters
        ----------
        reference : Trajectory
            The reference; its last sample time ``t[-1]`` (s) sets the duration.

        Returns
        -------
        ndarray, shape (K,)
            Sample times, s, from 0.
        """
        t_end = reference.t[-1] + self.settle
        # up to the first sample at or after the end: a reference's last sample (its goal)
        # is always reached, even without settle time
        k = np.ceil(t_end / self.dt - 1e-9) + 1
        if k > MAX_SAMPLES:
            raise InputError(
                f"reference: {reference.t[-1]:.6g} s plus settle {self.settle:g} s at dt = {self.dt:g} s "
                f"is {k:.4g} samples, more than the {MAX_SAMPLES:,} a run may have "
                "(preshape.trajectory.MAX_SAMPLES)")
        return self.dt * np.arange(int(k))

    @staticmethod
    def initial_position(reference: Trajectory) -> np.ndarray:
        """Where the robot rests when the run starts, shape (n_joints,), rad.

        ``reference.meta["q0"]`` when present (validated), else ``reference.q[0]``.

        Parameters
        ----------
        reference : Trajectory
            Reference positions ``y`` (and velocities), shape (n_samples, n_joints), rad
            (rad/s), with its sample times ``t``, shape (n_samples,), s.
        """
        return _meta_position(reference, "q0")

    @staticmethod
    def reference_before(reference: Trajectory) -> np.ndarray:
        """The reference the robot rested under before the run, shape (n_joints,), rad.

        ``reference.meta["y_pre"]`` when present (a preshaped reference: the desired start
        plus the rest correction), else ``reference.q[0]``. Digital controllers start their
        error history from it (``e_{-1} = y_pre - q_0``, :mod:`preshape.controllers`).

        Parameters
        ----------
        reference : Trajectory
            Reference positions ``y`` (and velocities), shape (n_samples, n_joints), rad
            (rad/s), with its sample times ``t``, shape (n_samples,), s.
        """
        return _meta_position(reference, "y_pre")

    def reference_on_grid(self, reference: Trajectory) -> Trajectory:
        """The reference evaluated at :meth:`sample_times` (validated joint count).

        Parameters
        ----------
        reference : Trajectory
            Reference positions ``y`` (and velocities), shape (n_samples, n_joints), rad
            (rad/s), with its sample times ``t``, shape (n_samples,), s.

        Returns
        -------
        Trajectory
            ``reference`` itself when already on the grid, else its samples at
            :meth:`sample_times`, shape (K, n_joints).

        Raises
        ------
        InputError
            The joint count differs from the plant's, or the reference starts before t = 0.
        """
        if reference.n_joints != self.n_joints:
            raise InputError(
                f"reference has {reference.n_joints} joints, the plant has {self.n_joints}")
        if reference.t[0] < -1e-12:
            raise InputError(f"reference starts at t = {reference.t[0]:.6g} s; it must start at t >= 0")
        tk = self.sample_times(reference)
        on_grid = (reference.n_samples == tk.size and np.allclose(reference.t, tk, atol=1e-9 * self.dt))
        return reference if on_grid else reference.sample(tk)


def _meta_position(reference: Trajectory, key: str) -> np.ndarray:
    """``reference.meta[key]`` as joint positions (validated), else the first sample, rad."""
    value = reference.meta.get(key)
    if value is None:
        return reference.q[0].copy()
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        arr = np.full(0, np.nan)
    if arr.shape != (reference.n_joints,) or not np.isfinite(arr).all():
        raise InputError(f"reference meta {key}: expected {reference.n_joints} finite joint "
                         f"positions in rad, got {value!r}")
    return arr
