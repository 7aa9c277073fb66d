"""Studies around learning: the cost landscape, transfer to another path, structure choice.

Re-exported from :mod:`preshape.learning` (``from preshape.learning import cost_map``):

* :func:`cost_map` / :func:`plot_cost_map` -- the measured cost of one joint over a dense
  (Kp, Kv) grid and its contour map with a search path (Shiller & Chang 1995, Fig. 8).
* :func:`transfer` -- parameters learned on one path, run on another, next to learning on
  that path.
* :func:`choose_structure` -- learn several controller structures and keep the best by
  measured cost.

Each runs the plant (and, for the last two, :func:`preshape.learning.learn`); costs are
the learning's ``J_i = ∫ e_i(t)² dt`` (rad²·s). Arrays follow the package convention:
time is axis 0, shape ``(n_samples, n_joints)``.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import controllers as ctl
from ..exceptions import InputError, PlantError, PreshapeWarning, joint_name
from ..plants.base import Plant
from ..plotting import save_figure
from ..robots.base import Friction, Robot
from ..trajectory import Trajectory
from .common import (Structure, bind_shaper, check_structure, params_of, plant_cost,
                     quiet_unsettled, reference_for)
from .identification import identify
from .log import LearningResult
from .identification import Identification
from .search import LearnOptions, learn

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["CostMap", "cost_map", "plot_cost_map", "TransferResult", "transfer",
           "StructureChoice", "choose_structure"]


# ------------------------------------------------------------- cost map
@dataclass
class CostMap:
    """Measured cost of one joint over a (Kp, Kv) grid (Shiller & Chang 1995, Fig. 8).

    Attributes
    ----------
    joint : int
        Joint index (0-based).
    kp, kv : ndarray, shape (n_kp,), (n_kv,)
        Grid values (units of the structure).
    cost : ndarray, shape (n_kv, n_kp)
        Measured ``J`` of the joint, rad²·s (``inf`` where the plant run failed).
    cost_all : ndarray, shape (n_kv, n_kp, n_joints)
        Measured ``J`` of every joint.
    cost_baseline : ndarray, shape (n_joints,)
        Without preshaping.
    structure_name : str
        Class name of the controller structure (for the axis units).
    """

    joint: int
    kp: np.ndarray
    kv: np.ndarray
    cost: np.ndarray
    cost_all: np.ndarray
    cost_baseline: np.ndarray
    structure_name: str = ""

    @property
    def best(self) -> tuple[float, float, float]:
        """``(kp, kv, cost)`` of the best grid point."""
        i, k = np.unravel_index(np.argmin(self.cost), self.cost.shape)
        return float(self.kp[k]), float(self.kv[i]), float(self.cost[i, k])


def _fixed_params(structure, names, others, nj) -> dict:
    if others is None:
        return params_of(structure, names)
    if hasattr(others, "history") and hasattr(others, "params"):   # a LearningResult
        return {n: np.array(others.params[n], float) for n in names}
    if hasattr(others, "param_names"):
        return params_of(others, names)
    return {n: np.broadcast_to(np.asarray(others[n], float), (nj,)).copy() for n in names}


def cost_map(plant: Plant, desired: Trajectory, structure: Structure, joint: int,
             kp_values: ArrayLike, kv_values: ArrayLike, *,
             others: dict | Structure | LearningResult | None = None,
             friction: Friction | None = None, options: LearnOptions | None = None,
             chunk: int = 64) -> CostMap:
    """Dense grid of plant runs: the cost of ``joint`` over (Kp, Kv), others held fixed.

    Parameters
    ----------
    plant : Plant
        Runs the references in batches (``plant.run_batch``).
    desired : Trajectory
        Desired trajectory with nominal torques.
    structure : controller with ``param_names == ("kp", "kv")``
        Template.
    joint : int
        0-based joint index.
    kp_values, kv_values : array_like, shape (n_kp,), (n_kv,)
        Grid, units of the structure (> 0).
    others : dict, controller or LearningResult, optional
        Parameters of the other joints; default the template's.
    friction : Friction, optional
        Friction model added to the nominal torques.
    options : LearnOptions, optional
        The shaper (``shaper``, ``preshape_kw``), as for :func:`preshape.learning.learn`.
    chunk : int
        References per ``run_batch`` call.

    Returns
    -------
    CostMap
    """
    opt = options or LearnOptions()
    shaper = bind_shaper(opt.shaper, opt.preshape_kw)
    names = check_structure(structure)
    if names != ("kp", "kv"):
        raise InputError(f"structure: cost_map needs parameters ('kp', 'kv'), got {names}")
    nj = desired.n_joints
    if not 0 <= joint < nj:
        raise InputError(f"joint: index {joint} out of range for {nj} joints")
    kp_values = np.asarray(kp_values, float)
    kv_values = np.asarray(kv_values, float)
    if not (np.all(kp_values > 0) and np.all(kv_values > 0)):
        raise InputError("kp_values, kv_values: grid values must be > 0")
    fixed = _fixed_params(structure, names, others, nj)
    refs, idx = [], []
    for i, kv in enumerate(kv_values):
        for k, kp in enumerate(kp_values):
            p = {n: v.copy() for n, v in fixed.items()}
            p["kp"][joint], p["kv"][joint] = kp, kv
            with quiet_unsettled():  # a map explores slow gains on purpose
                refs.append(reference_for(desired, ctl.with_gains(structure, **p),
                                          friction=friction, shaper=shaper))
            idx.append((i, k))
    out = np.full((kv_values.size, kp_values.size, nj), np.inf)   # inf: the run failed
    for s in range(0, len(refs), chunk):
        runs: list[Trajectory | None]
        try:
            runs = list(plant.run_batch(refs[s:s + chunk]))
        except PlantError:                     # e.g. one diverged run: retry one by one
            runs = []
            for r in refs[s:s + chunk]:
                try:
                    runs.append(plant.run(r))
                except PlantError:
                    runs.append(None)
        for (i, k), run in zip(idx[s:s + chunk], runs, strict=True):
            if run is not None:
                out[i, k] = plant_cost(plant, run, desired)
    base = plant_cost(plant, plant.run(desired), desired)
    return CostMap(joint, kp_values, kv_values, out[..., joint], out, base, type(structure).__name__)


#: Units of (Kp, Kv) of each structure, for axis labels.
_GAIN_UNITS = {"DDACascade": (" [V/count]", " [V/(count/s)]"), "PD": (" [N·m/rad]", " [N·m·s/rad]"),
               "PositionServo": (" [N·m/rad]", " [N·m·s/rad]")}


def plot_cost_map(costmap: CostMap, result: LearningResult | None = None, ax: Axes | None = None,
                  levels: int = 15) -> Axes:
    """Contour map of a :class:`CostMap` on log axes, with the search path of ``result``.

    Parameters
    ----------
    costmap : CostMap
        From :func:`cost_map`.
    result : LearningResult, optional
        Draws its trials of the map's joint (square: first, star: learned).
    ax : matplotlib Axes, optional
        Default: a new figure.
    levels : int
        Number of contour levels of ``log10`` cost.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    j = costmap.joint
    c = np.ma.masked_invalid(np.log10(costmap.cost))   # failed runs (inf) left blank
    cs = ax.contour(costmap.kp, costmap.kv, c, levels=levels, cmap="viridis")
    ax.figure.colorbar(cs, ax=ax, label="log10 cost [rad²·s]")
    from matplotlib.ticker import NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):  # minor labels of a log axis overlap
        axis.set_minor_formatter(NullFormatter())
    units = _GAIN_UNITS.get(costmap.structure_name, ("", ""))
    ax.set_xlabel(f"Kp{units[0]}")
    ax.set_ylabel(f"Kv{units[1]}")
    ax.set_title(f"log10 ∫e² dt, {joint_name(j)}")
    kp, kv, _ = costmap.best
    ax.plot([kp], [kv], "k+", ms=10, label="grid best")
    if result is not None:
        path = [(t.params["kp"][j], t.params["kv"][j]) for t in result.history
                if t.params is not None and t.preshaped[j]]
        if path:
            xs, ys = zip(*path, strict=True)
            ax.plot(xs, ys, "o-", color="tab:red", ms=4, label="search")
            ax.plot([xs[0]], [ys[0]], "s", color="tab:red")
        ax.plot([result.params["kp"][j]], [result.params["kv"][j]], "*", color="tab:red",
                ms=12, label="learned")
    ax.legend(fontsize=8)
    return ax


# ------------------------------------------------ transfer and structure choice
@dataclass
class TransferResult:
    """Parameters learned on path A, run on path B, next to learning on B directly.

    Attributes
    ----------
    cost_transferred, cost_learned_b, cost_baseline_b : ndarray, shape (n_joints,)
        ``J`` on B (rad²·s) with A's parameters, with B's learned ones, and without
        preshaping.
    ratio : ndarray, shape (n_joints,)
        ``cost_transferred / cost_learned_b``.
    total_ratio : float
        Ratio of the sums over joints.
    learned_b : LearningResult
        The parameters learned on B (given, or learned here).
    """

    cost_transferred: np.ndarray
    cost_learned_b: np.ndarray
    cost_baseline_b: np.ndarray
    ratio: np.ndarray
    total_ratio: float
    learned_b: LearningResult


def transfer(learned: LearningResult | Structure, desired_b: Trajectory, plant: Plant, *,
             structure: Structure | None = None,
             initial: str | dict | Structure | Identification | None = None,
             budget: int = 15,
             learned_b: LearningResult | None = None, friction: Friction | None = None,
             options: LearnOptions | None = None,
             **learn_kw: Any) -> TransferResult:
    """Apply parameters learned on one path to another path of the same robot.

    Parameters
    ----------
    learned : LearningResult or controller
        Parameters learned on path A (a result's fell-back joints stay unpreshaped).
    desired_b : Trajectory
        Desired trajectory along path B, with nominal torques.
    plant : Plant
    structure : controller, optional
        Template for learning on B (default: ``learned.controller``).
    initial : optional
        Initial guess for learning on B (default: the one used on A), see :func:`learn`.
    budget : int
        Trial budget for learning on B (ignored when ``learned_b`` is given).
    learned_b : LearningResult, optional
        An existing learning on B.
    friction : Friction, optional
        Friction model added to the nominal torques.
    options : LearnOptions, optional
        As for :func:`preshape.learning.learn` (default: no progress lines).
    **learn_kw
        More arguments of :func:`preshape.learning.learn` for the learning on B.

    Returns
    -------
    TransferResult
    """
    opt = options or LearnOptions(progress=False)
    if isinstance(learned, LearningResult):
        ctrl_a, mask = learned.controller, learned.preshaped
    else:
        ctrl_a, mask = learned, None
    run = plant.run(reference_for(desired_b, ctrl_a, mask, friction=friction,
                                  shaper=bind_shaper(opt.shaper, opt.preshape_kw,
                                                     learn_kw.get("robot"))))
    c_a = plant_cost(plant, run, desired_b)
    if learned_b is None:
        init = initial
        if init is None and isinstance(learned, LearningResult):
            init = learned.initial
        learned_b = learn(plant, desired_b, structure or ctrl_a, initial=init, budget=budget,
                          friction=friction, options=opt, **learn_kw)
    c_b = learned_b.cost
    ratio = c_a / np.maximum(c_b, 1e-300)
    return TransferResult(c_a, c_b, learned_b.cost_baseline, ratio,
                          float(np.sum(c_a) / max(np.sum(c_b), 1e-300)), learned_b)


@dataclass
class StructureChoice:
    """Result of :func:`choose_structure`.

    Attributes
    ----------
    best : LearningResult
        The result of the structure with the lowest total normalized cost.
    best_name : str
        Its key in ``results``.
    results : dict of str to LearningResult
        Per candidate (keyed by class name, numbered when repeated).
    score : dict of str to float
        ``sum_i J_i / J_i(no preshaping)`` per candidate (lower is better).
    trials_used : int
        Plant runs over all candidates (the no-preshaping run is shared).
    """

    best: LearningResult
    best_name: str
    results: dict
    score: dict
    trials_used: int


def choose_structure(plant: Plant, desired: Trajectory, candidates: Sequence[Structure], *,
                     budget: int = 15, identify_first: bool = True, robot: Robot | None = None,
                     friction: Friction | None = None,
                     options: LearnOptions | None = None, **learn_kw: Any) -> StructureChoice:
    """Fit several controller structures and keep the best by measured cost.

    Each candidate (a template of :mod:`preshape.controllers`, e.g. ``PD``,
    ``PositionServo``, ``DDACascade``) is learned on ``plant`` with ``budget`` trials,
    all sharing one no-preshaping run; with ``identify_first`` each starts from
    :func:`~preshape.learning.identification.identify` on that run when the plant measures
    torques (or ``robot`` is given), else from the candidate's default.

    Parameters
    ----------
    plant : Plant
    desired : Trajectory
        Desired trajectory with nominal torques (shape (n_samples, n_joints), N·m).
    candidates : sequence of controller objects
        Templates (their gains are the nominal values of each structure).
    budget : int
        Trial budget of each candidate's learning (the shared no-preshaping run apart).
    identify_first : bool
        Start each candidate from its identification on the no-preshaping run.
    robot : Robot, optional
        For identification by inverse dynamics when the plant measures no torques, and
        given to each learning (the rest torque under gravity, :func:`learn`).
    friction : Friction, optional
        Friction model added to the nominal torques.
    options : LearnOptions, optional
        As for :func:`preshape.learning.learn` (default: no progress lines).
    **learn_kw
        More arguments of :func:`preshape.learning.learn`.

    Returns
    -------
    StructureChoice
    """
    if not candidates:
        raise InputError("candidates: give at least one controller structure")
    base_run = plant.run(desired)
    used = 1
    results: dict[str, LearningResult] = {}
    score: dict[str, float] = {}
    for cand in candidates:
        name = type(cand).__name__
        name = name if name not in results else f"{name}#{len(results) + 1}"
        init = None
        if identify_first and (base_run.tau is not None or robot is not None):
            try:
                init = identify(base_run, desired, cand, robot=robot)
            except InputError as exc:
                warnings.warn(f"{name}: identification failed ({exc}); starting from its default",
                              PreshapeWarning, stacklevel=2)
        res = learn(plant, desired, cand, initial=init, budget=budget, baseline=base_run,
                    friction=friction, robot=robot, options=options or LearnOptions(progress=False),
                    **learn_kw)
        results[name] = res
        used += res.trials_used
        score[name] = float(np.sum(res.cost / np.maximum(res.cost_baseline, 1e-300)))
    best_name = min(score, key=score.__getitem__)
    return StructureChoice(results[best_name], best_name, results, score, used)


def cost_map_figures(plant: Plant, desired: Trajectory, structure: Structure,
                     result: LearningResult, figures: str | os.PathLike, *,
                     friction: Friction | None = None, progress: bool = True,
                     options: LearnOptions | None = None) -> None:
    """A cost map per joint around ``result.params`` (``preshape learn --figures``).

    13 x 13 plant runs per joint, 1/4 to 4 times the learned (Kp, Kv), with the search
    path, written to ``figures/cost_map_joint<j>.png`` and noted in ``result.messages``;
    nothing for a structure whose parameters are not ``("kp", "kv")``.

    Parameters
    ----------
    plant : Plant
        The plant learned on.
    desired : Trajectory
        Its desired trajectory.
    structure : controller
        The template learned.
    result : LearningResult
        The learning (its parameters centre the maps; its messages get the file names).
    figures : path-like
        Folder of the PNG files (created if missing).
    friction : Friction, optional
        Friction model added to the nominal torques.
    progress : bool
        One line per map on stderr.
    options : LearnOptions, optional
        The shaper of the learning (``shaper``, ``preshape_kw``: e.g. a ``delay``), so that
        the maps' runs are shaped as its trials were.
    """
    out = Path(figures)
    out.mkdir(parents=True, exist_ok=True)
    joints = range(desired.n_joints) if structure.param_names == ("kp", "kv") else ()
    for j in joints:
        grid = np.geomspace(0.25, 4.0, 13)
        if progress:
            print(f"learn: cost map of {joint_name(j)} ({len(joints)} maps): {grid.size ** 2} plant "
                  "runs beyond the learning budget", file=sys.stderr, flush=True)
        cm = cost_map(plant, desired, structure, j, result.params["kp"][j] * grid,
                      result.params["kv"][j] * grid, others=result, friction=friction,
                      options=options)
        ax = plot_cost_map(cm, result)
        save_figure(ax.figure, out / f"cost_map_joint{j + 1}.png", dpi=120)
        result.messages.append(f"cost map of {joint_name(j)}: "
                               f"{out / f'cost_map_joint{j + 1}.png'}")
