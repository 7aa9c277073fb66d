"""What every learning tool shares: the cost, the references, the controller structures.

The cost of a run is the integral squared tracking error per joint (Shiller & Chang 1995,
eq. 10-12; :func:`ise`, :func:`plant_cost`); a reference preshapes some joints and leaves
the others at ``x_d`` (:func:`reference_for`); a structure is a controller template whose
``param_names`` are learned (:func:`check_structure`).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from .. import controllers as ctl
from ..exceptions import InputError, PreshapeWarning
from ..robots.base import Friction, Robot
from ..trajectory import Trajectory

# metrics and preshaping are imported by the functions that use them: the scenario files read
# STRUCTURE_TYPES and CHOICES to check a [learn] table, also when they only plan
if TYPE_CHECKING:
    from ..plants.base import Plant
    from ..preshaping.reference import Reference

#: Controller classes and their ``type`` in scenario files (docs/scenario.md), which is
#: also the format of the ``"controller"`` table of a learning result.
STRUCTURE_TYPES = {"PD": "pd", "PositionServo": "servo", "PID": "pid", "DDACascade": "dda_cascade"}

#: The rules that choose the answer among the measured trials (``choose`` of
#: :func:`~preshape.learning.search.learn`).
CHOICES = ("joint", "total", "task")

#: A controller template whose gains are learned (:func:`check_structure`).
Structure: TypeAlias = ctl.PD | ctl.PositionServo | ctl.PID | ctl.DDACascade


def ise(run: Trajectory, desired: Trajectory, t_end: float | None = None) -> np.ndarray:
    """Integral squared tracking error per joint, shape (n_joints,), rad²·s.

    :func:`preshape.metrics.evaluate`'s ``ise`` (``dt sum_k e_k²``, ``e = x_d - q``) of
    the run cut at ``t_end``. :func:`learn` measures ``t_end = desired.t[-1] +
    plant.settle`` for every trial, whatever the length of the preshaped reference.

    Parameters
    ----------
    run : Trajectory
        Measured run (``q`` shape (n_samples, n_joints), rad).
    desired : Trajectory
        Desired trajectory (held at its final value after it ends).
    t_end : float, optional
        Last time counted, s (default: the whole run).
    """
    from ..metrics import evaluate

    return evaluate(run, desired, t_end=np.inf if t_end is None else t_end).ise


def plant_cost(plant: Plant, run: Trajectory, desired: Trajectory) -> np.ndarray:
    """The learning cost of a run: :func:`ise` up to the plant's last sample time of ``desired``.

    Parameters
    ----------
    plant : Plant
        Gives the sample times (the motion plus ``plant.settle``).
    run : Trajectory
        The measured run.
    desired : Trajectory
        The desired trajectory.

    Returns
    -------
    ndarray, shape (n_joints,)
        rad²·s.
    """
    return ise(run, desired, t_end=float(plant.sample_times(desired)[-1]))


def default_shaper(desired: Trajectory, controller: ctl.LinearController,
                   friction: Friction | None = None, **kw: Any) -> Reference:
    """:func:`preshape.preshaping.preshape` with a friction model: the shaper learning uses.

    Parameters
    ----------
    desired : Trajectory
        Desired trajectory with nominal torques.
    controller : controller
        The controller model inverted.
    friction : Friction, optional
        Friction model added to the nominal torques.
    **kw
        More keyword arguments of :func:`~preshape.preshaping.preshape`.
    """
    from ..preshaping.shape import preshape

    return preshape(desired, controller, friction=friction, **kw)


@contextlib.contextmanager
def quiet_unsettled() -> Iterator[None]:
    """Silence preshaping's "correction not settled" warnings (exploratory references).

    A search or a cost map tries gains whose slow inverse modes outlast the reference's
    tail; the warning belongs to the reference that is finally sent, not to every trial.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"reference of joint \d+: the correction z is still",
                                category=PreshapeWarning)
        yield


def reference_for(desired: Trajectory, controller: ctl.LinearController,
                  preshaped: ArrayLike | None = None, *, friction: Friction | None = None,
                  shaper: Callable | None = None, preshape_kw: dict | None = None,
                  robot: Robot | None = None) -> Trajectory:
    """The reference to send: preshaped for the joints in ``preshaped``, ``x_d`` for the others.

    Parameters
    ----------
    desired : Trajectory
        Desired trajectory with nominal torques ``tau`` (shape (n_samples, n_joints), N·m).
    controller : controller object
        Controller model used for preshaping.
    preshaped : array_like of bool, shape (n_joints,), optional
        Default: every joint.
    friction : Friction, optional
        Friction model added to the nominal torques (the paper's Example 4).
    shaper : callable, optional
        ``shaper(desired, controller, friction=...)`` returning an object with
        ``.trajectory``; default :func:`preshape.preshaping.preshape`.
    preshape_kw : dict, optional
        More keyword arguments for the shaper (e.g. ``robot``, ``limits``,
        ``allow_out_of_limits`` of :func:`~preshape.preshaping.preshape`).
    robot : Robot, optional
        Given to the default shaper for the rest torque under gravity (see
        :func:`bind_shaper`).
    """
    mask = np.ones(desired.n_joints, bool) if preshaped is None else np.asarray(preshaped, bool)
    if not mask.any():
        return desired
    ref = bind_shaper(shaper, preshape_kw, robot)(desired, controller, friction=friction).trajectory
    return ref if mask.all() else keep_unshaped(ref, desired, mask)


def keep_unshaped(reference: Trajectory, desired: Trajectory, preshaped: ArrayLike) -> Trajectory:
    """``reference`` with the joints not in ``preshaped`` replaced by ``x_d``.

    The reference's own grid and tail (where ``z`` settles) are kept; an unpreshaped joint
    gets ``x_d`` sampled on that grid, held at rest after its end.

    Parameters
    ----------
    reference : Trajectory
        A preshaped reference (``q``, ``qd`` shape (n_samples, n_joints), rad, rad/s).
    desired : Trajectory
        The desired trajectory it was made from.
    preshaped : array_like of bool, shape (n_joints,)
        True for the joints whose preshaped reference is kept.

    Returns
    -------
    Trajectory
        ``t``, ``q``, ``qd`` (no accelerations or torques), the reference's ``meta``.
    """
    mask = np.asarray(preshaped, bool)
    d = desired.sample(reference.t)
    q, qd = reference.q.copy(), reference.qd.copy()
    q[:, ~mask], qd[:, ~mask] = d.q[:, ~mask], d.qd[:, ~mask]
    return Trajectory(reference.t, q, qd, meta=dict(reference.meta))


def bind_shaper(shaper: Callable | None, preshape_kw: dict | None,
                robot: Robot | None = None) -> Callable:
    """The shaper with extra keyword arguments bound (see :func:`reference_for`).

    Parameters
    ----------
    shaper : callable or None
        ``shaper(desired, controller, friction=...)``; default :func:`default_shaper`.
    preshape_kw : dict or None
        Keyword arguments bound to it.
    robot : Robot, optional
        For the default shaper: bound as ``robot=`` (unless ``preshape_kw`` has one), so
        that the reference holds the arm's gravity after the motion
        (:func:`~preshape.preshaping.rest_torque`); its joint limits are then reported in
        the reference's safety report, not enforced (``allow_out_of_limits=True``), as
        without a robot, unless ``preshape_kw`` gives ``limits`` or
        ``allow_out_of_limits``. A shaper of one's own gets no robot: bind it there.

    Returns
    -------
    callable
        ``(desired, controller, friction=None)`` -> an object with ``.trajectory``.
    """
    kw = dict(preshape_kw or {})
    if shaper is None and robot is not None and "robot" not in kw:
        kw["robot"] = robot
        if "limits" not in kw:
            kw.setdefault("allow_out_of_limits", True)
    base = shaper or default_shaper
    if not kw:
        return base
    return lambda d, c, friction=None: base(d, c, friction=friction, **kw)


def check_structure(structure: ctl.Controller) -> tuple[str, ...]:
    """The learnable parameter names of a controller template.

    Parameters
    ----------
    structure : PD, PositionServo, PID or DDACascade
        The template.

    Returns
    -------
    tuple of str
        Its ``param_names`` (e.g. ``("kp", "kv")``).

    Raises
    ------
    InputError
        ``structure`` has no learnable parameters.
    """
    names = tuple(getattr(structure, "param_names", ()))
    learnable = (ctl.PD, ctl.PositionServo, ctl.PID, ctl.DDACascade)
    if not names or not isinstance(structure, learnable):
        raise InputError(
            f"structure: {type(structure).__name__} has no learnable parameters "
            "(expected PD, PositionServo, PID or DDACascade)")
    return names


def params_of(controller: ctl.Controller, names: Sequence[str]) -> dict:
    """``{name: gains of the controller, shape (n_joints,)}``.

    Parameters
    ----------
    controller : controller
        A controller model.
    names : sequence of str
        Parameter names to read.
    """
    return {n: np.array(getattr(controller, n), dtype=float) for n in names}
