"""Learning the preshaping parameters from measured runs (Shiller & Chang 1995, sec. 3, eq. 10-12).

The controller structure is assumed (a template controller of
:mod:`preshape.controllers`); its parameters (``param_names``, e.g. ``kp``, ``kv``) are
chosen, per joint, to minimize the measured integral squared error
``J_i = ∫ e_i(t)² dt`` (rad²·s, ``e = x_d - q``) from ``t = 0`` to the end of the desired
trajectory plus the plant's ``settle`` time. One trial = one plant run, with one
reference carrying every joint's candidate parameters (the per-joint problems of eq. 12
are solved side by side).

Algorithm (derivation and measurements in ``docs/learning.md``): a trust-region search
in log-parameters on a *surrogate of the error signal*. Around the best measured trial
``a`` of joint ``i`` the error for other parameters ``K`` is predicted as

    e_i(K) ≈ e_i^a - T_i (z_i(K) - z_i^a)

where ``z(K) = y(K) - x_d`` is the preshaping correction (computed exactly by
:func:`preshape.preshaping.preshape`, no plant run) and ``T_i`` the joint's closed loop
(reference to position), an FIR model fitted on the differences between every run so far
and the no-preshaping run (:func:`preshape.learning.identification.fit_closed_loop`). Its
gradient is the Gauss-Newton gradient of ``J_i`` with the sensitivities ``de_i/dK``
estimated from the trials, but the surrogate is minimized globally inside a box of
half-width ``rho`` (log units, a grid search refined to :data:`RESOLUTION`), which copes
with the steep/flat landscape of Fig. 8. The step is then measured, accepted only if
``J_i`` decreased, and ``rho`` grows or shrinks with the agreement of prediction and
measurement. A joint stops when its surrogate promises less than :data:`CONVERGED`.

Guarantee: trial 0 is the run without preshaping; the parameters returned were measured
in one trial (all joints together) with ``J_i`` at most the no-preshaping value for
every joint; a joint that never beat no preshaping is returned unpreshaped
(``fell_back``, with a :class:`~preshape.exceptions.PreshapeWarning`). When the per-joint
best values come from different trials, the last trial of the budget measures them
together. Through the arm's coupling, preshaping one joint can raise another's error, so
that no trial is better on every joint; ``choose="total"`` then takes the trial with the
lowest total cost ``sum_i J_i`` (the paper's eq. 10) below the no-preshaping total, with a
warning — never worse in total, though one joint may be — and ``choose="task"`` the trial
with the lowest tool-point error, as the paper did for the AdeptOne.

Trial log (JSON lines, append-only, flush + fsync after each line): a header line, then
one line per trial with its parameters, costs, time stamp and the measured positions, so
a rerun with the same log replays completed trials instead of re-running them (format in
``docs/learning.md``). The results (:class:`Trial`, :class:`LearningResult`) and the log
are in :mod:`preshape.learning.log`, the trials in :mod:`preshape.learning._trials`, the
surrogate step in :mod:`preshape.learning._surrogate`; the cost map, transfer and structure
choice in :mod:`preshape.learning.studies`; all public names are in :mod:`preshape.learning`.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError, PreshapeWarning, joint_name
from ..plants.base import Plant
from ..preshaping.shape import rest_torque
from ..robots.base import Friction, Robot
from ..trajectory import Trajectory
from .common import CHOICES, Structure, bind_shaper, check_structure, params_of
from .identification import Identification, fit_closed_loop, identify
from ._trial_log import shaping_key, TrialLog, log_header
from .log import LearningResult, Trial
from ._surrogate import RESOLUTION, propose
from ._trials import LearningProblem

__all__ = ["CHOICES", "LearnOptions", "learn"]

#: Trust-region half-width: start, largest, smallest, log units.
RHO0, RHO_MAX, RHO_MIN = 1.0, 3.0, 0.02
#: Predicted relative gain below which a joint stops.
CONVERGED = 1e-2
#: Retreats to higher gains per joint (e^3 each).
MAX_RETREATS = 2
#: Default initial guess: this many times the nominal gains.
OVERESTIMATE = 2.5


@dataclass(frozen=True)
class LearnOptions:
    """Settings of :func:`learn` that most uses leave at their defaults.

    Parameters
    ----------
    progress : bool
        Print one line per trial on stderr.
    factor : float
        Overestimation factor of the default initial guesses (a safe overestimate,
        Shiller & Chang 1995, sec. 3.1).
    shaper : callable, optional
        ``shaper(desired, controller, friction=...)`` -> object with ``.trajectory``;
        default :func:`preshape.preshaping.preshape`.
    preshape_kw : dict, optional
        More keyword arguments for the shaper (e.g. ``limits=``,
        ``allow_out_of_limits=``).
    stop_on_plant_error : bool
        Re-raise a :class:`~preshape.exceptions.PlantError` of a trial run. Default: the
        trial counts as an infinite cost (a :class:`PreshapeWarning` says so; the log
        records the error) and the search goes on.
    """

    progress: bool = True
    factor: float = OVERESTIMATE
    shaper: Callable | None = None
    preshape_kw: dict | None = None
    stop_on_plant_error: bool = False


def learn(plant: Plant, desired: Trajectory, structure: Structure, *,
          initial: str | dict | Structure | Identification | None = None, budget: int = 15,
          log: str | os.PathLike | None = None, friction: Friction | None = None,
          robot: Robot | None = None, choose: str = "joint", baseline: Trajectory | None = None,
          options: LearnOptions | None = None) -> LearningResult:
    """Learn the preshaping parameters of an assumed controller structure from plant runs.

    Parameters
    ----------
    plant : Plant
        Runs references (``plant.run``); every run is one trial.
    desired : Trajectory
        Desired trajectory with nominal torques ``tau`` (shape (n_samples, n_joints), N·m).
    structure : PD, PositionServo, PID or DDACascade
        Template; only its ``param_names`` are learned, per joint (log scale).
    initial : None, "nominal", "from_run", dict, controller or Identification
        Initial guess. Default: ``options.factor`` x the template's gains (a safe
        overestimate, Shiller & Chang 1995, sec. 3.1). ``"from_run"``: ``factor`` x the
        controller law fitted to the nominal torques on the no-preshaping error. A dict
        ``{name: value per joint}`` (e.g. the paper's Example 3, ``{"kp": 0.085, "kv":
        0.006}``), a controller, or the result of
        :func:`preshape.learning.identification.identify`.
    budget : int
        Maximum number of plant runs of this call, the no-preshaping run included unless
        ``baseline`` is given (>= 2).
    log : path-like, optional
        JSON-lines trial log; an existing log of the same problem is replayed (resume).
    friction : Friction, optional
        Friction model added to the nominal torques when preshaping.
    robot : Robot, optional
        The robot model: its gravity is the rest torque the default shaper holds after
        the motion (:func:`~preshape.learning.common.bind_shaper`; without it a desired
        trajectory that does not end at rest is preshaped to rest at ``x_d(T)``, and an
        arm under gravity sags after the motion, with a warning), the rest torque of the
        ``"from_run"`` guess, and the tool point of ``choose="task"``.
    choose : {"joint", "total", "task"}
        How the answer is chosen among the measured trials: ``"joint"`` (default) never
        worse than no preshaping on any joint (a joint that never beat it is returned
        unpreshaped); ``"total"``: when no trial is better on every joint, the trial with
        the lowest total cost (the paper's eq. 10) below the no-preshaping total;
        ``"task"``: the measured trial with the lowest tool-point ISE ``∫ |p_d - p|² dt``
        (m²·s, ``p = robot.forward_kinematics(q)``) among those not above the trial
        without preshaping, as the paper did for the AdeptOne — one joint may end worse
        than without preshaping, the tool point never does (in this measure).
    baseline : Trajectory, optional
        An existing no-preshaping run of ``desired`` on this plant (saves one trial).
    options : LearnOptions, optional
        Progress lines, the overestimation factor, the shaper and plant-error handling.

    Returns
    -------
    LearningResult
    """
    opt = options or LearnOptions()
    prob, names, j0, theta0, init, init_source = _set_up(plant, desired, structure, initial, budget,
                                                       log, friction, robot, choose, baseline, opt)
    s_idx, converged = _search(prob, theta0, j0)
    combo_mask, combo_theta = _measure_best_together(prob, s_idx)
    messages: list[str] = []
    chosen = _choose(prob, j0, choose, robot, messages)
    fell = ~np.asarray(chosen.preshaped, bool)
    theta_c = prob.thetas[chosen.index].copy()
    theta_c[fell] = combo_theta[fell]
    for j in np.flatnonzero(fell):
        tried = [t.cost[j] for t in prob.trials if t.preshaped[j]]
        best = min(tried, default=np.inf)
        why = (f"it beat no preshaping (best cost {best:.4g} vs {j0[j]:.4g} rad²·s) only in "
               "trials where another joint got worse than without preshaping (coupling)"
               if best < j0[j] else
               f"the learned parameters did not beat no preshaping (best cost {best:.4g} vs "
               f"{j0[j]:.4g} rad²·s)")
        msg = f"{joint_name(int(j))}: {why}; returning no preshaping for it"
        messages.append(msg)
        warnings.warn(msg, PreshapeWarning, stacklevel=2)
    params = {n: np.exp(theta_c[:, k]) for k, n in enumerate(names)}
    return LearningResult(
        params=params, controller=prob.controller(theta_c), cost=np.asarray(chosen.cost),
        cost_baseline=j0, trials_used=prob.used, budget=budget, history=list(prob.trials),
        initial=init, initial_source=init_source, fell_back=fell, chosen_trial=chosen.index,
        converged=converged, param_names=names, messages=messages)


def _set_up(plant, desired, structure, initial, budget, log, friction, robot, choose, baseline,
            opt: LearnOptions):
    """Validate, open the log, run (or replay) the no-preshaping trial, resolve the guess."""
    names = check_structure(structure)
    if desired.tau is None:
        raise InputError("desired.tau: nominal torques are required for preshaping")
    if structure.n_joints != desired.n_joints or plant.n_joints != desired.n_joints:
        raise InputError(f"structure has {structure.n_joints} joints, desired {desired.n_joints}, "
                         f"plant {plant.n_joints}")
    if not (isinstance(budget, (int, np.integer)) and budget >= 2):
        raise InputError(f"budget: expected an integer >= 2 trials, got {budget!r}")
    if choose not in CHOICES:
        raise InputError(f"choose: expected one of {', '.join(CHOICES)}, got {choose!r}")
    if choose == "task" and robot is None:
        raise InputError("robot: choose='task' needs the robot model (its tool point)")
    trial_log = TrialLog(log, log_header(desired, structure, names, plant, friction,
                                         shaping=shaping_key(opt.shaper, opt.preshape_kw)))
    prob = LearningProblem(plant, desired, structure, names, friction,
                           bind_shaper(opt.shaper, opt.preshape_kw, robot), trial_log, opt.progress,
                           budget, opt.stop_on_plant_error)
    nj, m = desired.n_joints, len(names)
    base = prob.trial(np.zeros((nj, m)), np.zeros(nj, bool), "baseline", baseline_run=baseline)
    j0 = np.asarray(base.cost)
    init, init_source = _resolve_initial(initial, structure, names, prob, prob.qs[0], opt.factor,
                                         robot)
    for n, v in init.items():
        for j in range(nj):
            if not (np.isfinite(v[j]) and v[j] > 0):
                raise InputError(f"initial {n} of {joint_name(j)} is {v[j]:g}, must be > 0")
    theta0 = np.stack([np.log(init[n]) for n in names], axis=1)
    return prob, names, j0, theta0, init, init_source


def _best_trials(prob: LearningProblem) -> set:
    return {min(range(len(prob.trials)), key=lambda i: prob.trials[i].cost[j])
            for j in range(prob.nj)}


def _search(prob: LearningProblem, theta0: np.ndarray, j0: np.ndarray) -> tuple[list[int], bool]:
    """The trust-region search from ``theta0``: the anchor trial of every joint, converged."""
    nj = prob.nj
    full = np.ones(nj, bool)
    # per-joint state: the best measured preshaped trial (search anchor), trust radius
    rho = np.full(nj, RHO0)
    active = np.ones(nj, bool)
    retreats = np.zeros(nj, int)
    tr = prob.trial(theta0, full, "initial")
    s_idx = [tr.index] * nj
    while active.any() and prob.budget - prob.used > 0:
        if prob.budget - prob.used == 1 and len(_best_trials(prob)) > 1:
            break            # keep the last trial to measure the per-joint bests together
        models = fit_closed_loop(prob.ys, prob.qs, taps=prob.taps, cache=prob.model_cache)
        anchor = np.stack([prob.thetas[s_idx[j]][j] for j in range(nj)])
        j_anchor = np.array([prob.trials[s_idx[j]].cost[j] for j in range(nj)])
        # signals of the anchor; a diverged anchor (infinite cost) predicts from trial 0
        sig = [s_idx[j] if np.isfinite(j_anchor[j]) else 0 for j in range(nj)]
        theta, gain = propose(prob, anchor, rho, active, sig, models)
        # a joint still worse than no preshaping whose surrogate sees no way down retreats
        # to higher gains, the safe side (Shiller & Chang 1995, sec. 3.1), instead of stopping
        retreat = active & (gain <= CONVERGED) & ~(j_anchor < j0) & (retreats < MAX_RETREATS)
        retreats += retreat
        theta[retreat] = anchor[retreat] + RHO_MAX
        rho[retreat] = RHO_MAX
        gain[retreat] = 1.0
        active &= gain > CONVERGED
        if not active.any():
            break
        theta[~active] = anchor[~active]
        if any(t.preshaped == full.tolist() and np.allclose(prob.thetas[t.index], theta, rtol=0,
                                                            atol=RESOLUTION / 4)
               for t in prob.trials):
            # already measured: a plant run would teach nothing; search closer instead
            rho[active] *= 0.25
            active &= rho >= RHO_MIN
            continue
        tr = prob.trial(theta, full, "step")
        _update_trust(tr, theta, anchor, j_anchor, gain, rho, active, s_idx)
    return s_idx, not active.any()


def _update_trust(tr: Trial, theta, anchor, j_anchor, gain, rho, active, s_idx) -> None:
    """Accept or reject the step per joint; grow or shrink its trust radius (in place)."""
    c = np.asarray(tr.cost)
    for j in np.flatnonzero(active):
        step = np.max(np.abs(theta[j] - anchor[j])) / rho[j]
        if c[j] < j_anchor[j]:
            ratio = ((j_anchor[j] - c[j]) / max(gain[j] * j_anchor[j], 1e-300)
                     if np.isfinite(j_anchor[j]) else 1.0)
            if ratio > 0.75 and step > 0.99:
                rho[j] = min(2 * rho[j], RHO_MAX)
            elif ratio < 0.25:
                rho[j] *= 0.5
            s_idx[j] = tr.index
        else:
            rho[j] *= 0.25
            if rho[j] < RHO_MIN:
                active[j] = False


def _measure_best_together(prob: LearningProblem, s_idx: list[int]):
    """The per-joint best parameters, measured together in one more trial if they come
    from different trials and the budget allows. Returns ``(mask, theta)``."""
    nj = prob.nj
    best_idx = [min(range(len(prob.trials)), key=lambda i: prob.trials[i].cost[j])
                for j in range(nj)]
    combo_mask = np.array([i != 0 for i in best_idx])
    combo_theta = np.stack([prob.thetas[best_idx[j] or s_idx[j]][j] for j in range(nj)])
    measured = any(t.preshaped == combo_mask.tolist()
                   and np.allclose(prob.thetas[t.index][combo_mask], combo_theta[combo_mask],
                                   rtol=0, atol=1e-12) for t in prob.trials)
    if not measured and prob.budget - prob.used >= 1:
        prob.trial(combo_theta, combo_mask, "verify")
    return combo_mask, combo_theta


def _choose(prob: LearningProblem, j0: np.ndarray, choose: str, robot, messages: list) -> Trial:
    """The measured trial returned, by the rule ``choose`` (see :func:`learn`)."""
    nj = prob.nj
    ok = [t for t in prob.trials if all(t.cost[j] <= j0[j] for j in range(nj))]
    chosen = min(ok, key=lambda t: float(np.sum(np.asarray(t.cost) / np.maximum(j0, 1e-300))))
    if choose == "total" and not any(chosen.preshaped):
        # no trial is better on every joint (through the arm's coupling, preshaping one
        # joint can raise another's error); take the paper's total cost (eq. 10), never
        # worse than no preshaping in total, though one joint may be worse.
        total = [t for t in prob.trials if any(t.preshaped) and np.sum(t.cost) < np.sum(j0)]
        if total:
            chosen = min(total, key=lambda t: float(np.sum(t.cost)))
            msg = (f"no trial beat no preshaping on every joint; trial {chosen.index} is "
                   f"chosen by the total cost (eq. 10): {np.sum(chosen.cost):.4g} vs "
                   f"{np.sum(j0):.4g} rad²·s without preshaping")
            messages.append(msg)
            warnings.warn(msg, PreshapeWarning, stacklevel=3)
    if choose == "task":
        chosen = _by_task_cost(prob, robot, chosen, messages)
    return chosen


def _by_task_cost(prob: LearningProblem, robot, chosen: Trial, messages: list) -> Trial:
    """The measured trial with the lowest tool-point ISE, not above trial 0's."""
    p_d = robot.forward_kinematics(prob.xd)
    with np.errstate(over="ignore", invalid="ignore"):
        cost = [float(np.sum((robot.forward_kinematics(q) - p_d) ** 2) * prob.dt) for q in prob.qs]
    cost = [c if np.isfinite(c) else np.inf for c in cost]
    best = min((i for i in range(len(cost)) if cost[i] <= cost[0]), key=lambda i: cost[i])
    if best != chosen.index:
        t, j0 = prob.trials[best], prob.trials[0].cost
        worse = [f"{joint_name(j)} {t.cost[j]:.4g} vs {j0[j]:.4g} rad²·s" for j in range(prob.nj)
                 if t.cost[j] > j0[j]]
        msg = (f"trial {best} is chosen by the task-space cost: tool-point ISE {cost[best]:.4g} m²·s "
               f"against {cost[chosen.index]:.4g} for trial {chosen.index} and {cost[0]:.4g} without "
               "preshaping" + (f"; worse than without preshaping: {', '.join(worse)}" if worse else ""))
        messages.append(msg)
        warnings.warn(msg, PreshapeWarning, stacklevel=4)
    return prob.trials[best]


def _resolve_initial(initial, structure, names, prob, base_q, factor, robot=None):
    nj = prob.nj
    if initial is None or (isinstance(initial, str) and initial == "nominal"):
        p = params_of(structure, names)
        return {n: factor * v for n, v in p.items()}, \
            f"{factor:g} x the nominal gains of the structure template (a safe overestimate)"
    if isinstance(initial, str) and initial == "from_run":
        run0 = Trajectory(prob.tk, base_q, np.gradient(base_q, prob.dt, axis=0))
        tau = prob.desired.sample(prob.tk).tau
        tau[prob.tk > prob.desired.t[-1]] = rest_torque(prob.desired, robot)  # held at rest after
        ident = identify(run0, prob.desired, structure, torque=tau, fallback=True)
        note = f" ({'; '.join(ident.notes)})" if ident.notes else ""
        return {n: factor * v for n, v in ident.params.items()}, (
            f"{factor:g} x the law fitted to the nominal torques on the no-preshaping "
            f"error{note}")
    if isinstance(initial, Identification):
        return {n: np.array(initial.params[n], float) for n in names}, \
            f"identified from one run ({initial.torque_source} torques)"
    if hasattr(initial, "param_names"):
        return params_of(initial, names), "given controller"
    if isinstance(initial, dict):
        out = {}
        for n in names:
            if n not in initial:
                raise InputError(f"initial: missing parameter {n!r} (expected {list(names)})")
            out[n] = np.broadcast_to(np.asarray(initial[n], float), (nj,)).copy()
        return out, "given"
    raise InputError(f"initial: expected None, 'nominal', 'from_run', a dict, a controller or an "
                     f"Identification, got {type(initial).__name__}")
