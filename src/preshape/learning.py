"""Learning the preshaping parameters from measured runs (PAPER.md §3, eq. 10-12).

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
and the no-preshaping run (:func:`preshape.identification.fit_closed_loop`). Its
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
that no trial is better on every joint; with ``accept_total_cost=True`` the answer is then
the trial with the lowest total cost ``sum_i J_i`` (the paper's eq. 10) below the
no-preshaping total, with a warning — never worse in total, though one joint may be.

Trial log (JSON lines, append-only, flush + fsync after each line): a header line, then
one line per trial with its parameters, costs, time stamp and the measured positions, so
a rerun with the same log replays completed trials instead of re-running them (format in
``docs/learning.md``). The results (:class:`Trial`, :class:`LearningResult`) and the log
are in :mod:`preshape.learning_log`; the cost map, transfer and structure choice in
:mod:`preshape.learning_studies`; all are re-exported here.
"""

from __future__ import annotations

import contextlib

import sys
import warnings
from collections.abc import Callable

import numpy as np
from scipy.signal import lfilter

from . import controllers as ctl
from .exceptions import (
    ControllerError,
    InputError,
    LimitError,
    PlantError,
    PreshapeWarning,
    joint_name,
)
from .identification import (
    Identification,
    _check_structure,
    _params_of,
    fit_closed_loop,
    identify,
)
from .learning_log import LOG_FORMAT, LOG_VERSION  # noqa: F401 (re-exported)
from .learning_log import (
    _TYPES,
    LearningResult,
    Trial,
    _log_header,
    _now,
    _same_params,
    _TrialLog,
)
from .trajectory import Trajectory

__all__ = ["Trial", "LearningResult", "learn", "reference_for", "ise"]

RHO0, RHO_MAX, RHO_MIN = 1.0, 3.0, 0.02   # trust-region half-width, log units
RESOLUTION = 0.005                        # finest step of the surrogate search, log units
CONVERGED = 1e-2                          # predicted relative gain below which a joint stops
MODEL_MEMORY = 0.3                        # length of the closed-loop FIR model, s
MAX_RETREATS = 2                          # retreats to higher gains per joint (e^3 each)
OVERESTIMATE = 2.5                        # default initial guess = 2.5 x nominal


# ----------------------------------------------------------------- helpers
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
    from .metrics import evaluate

    return evaluate(run, desired, t_end=np.inf if t_end is None else t_end).ise


def _plant_cost(plant, run: Trajectory, desired: Trajectory) -> np.ndarray:
    return ise(run, desired, t_end=float(plant.sample_times(desired)[-1]))


def _default_shaper(desired, controller, friction=None, **kw):
    from .preshaping import preshape

    return preshape(desired, controller, friction=friction, **kw)


@contextlib.contextmanager
def quiet_unsettled():
    """Silence preshaping's "correction not settled" warnings (exploratory references).

    A search or a cost map tries gains whose slow inverse modes outlast the reference's
    tail; the warning belongs to the reference that is finally sent, not to every trial.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"reference of joint \d+: the correction z is still",
                                category=PreshapeWarning)
        yield


def reference_for(desired: Trajectory, controller, preshaped=None, *, friction=None,
                  shaper: Callable | None = None, preshape_kw: dict | None = None) -> Trajectory:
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
        Friction model added to the nominal torques (PAPER.md Example 4).
    shaper : callable, optional
        ``shaper(desired, controller, friction=...)`` returning an object with
        ``.trajectory``; default :func:`preshape.preshaping.preshape`.
    preshape_kw : dict, optional
        More keyword arguments for the shaper (e.g. ``robot``, ``limits``,
        ``allow_out_of_limits`` of :func:`~preshape.preshaping.preshape`).
    """
    mask = np.ones(desired.n_joints, bool) if preshaped is None else np.asarray(preshaped, bool)
    if not mask.any():
        return desired
    ref = (shaper or _default_shaper)(desired, controller, friction=friction,
                                      **(preshape_kw or {})).trajectory
    if mask.all():
        return ref
    # keep the reference's own grid and tail (where z settles); unpreshaped joints get x_d,
    # held at rest after its end
    d = desired.sample(ref.t)
    q, qd = ref.q.copy(), ref.qd.copy()
    q[:, ~mask], qd[:, ~mask] = d.q[:, ~mask], d.qd[:, ~mask]
    return Trajectory(ref.t, q, qd, meta=dict(ref.meta))


def _bind(shaper: Callable | None, preshape_kw: dict | None) -> Callable:
    """The shaper with extra keyword arguments bound (see :func:`reference_for`)."""
    base = shaper or _default_shaper
    if not preshape_kw:
        return base
    return lambda d, c, friction=None: base(d, c, friction=friction, **preshape_kw)


# ---------------------------------------------------------------- learning
class _Problem:
    """Everything one learning run needs: grid, desired on grid, references, trials."""

    def __init__(self, plant, desired, structure, names, friction, shaper, log, progress, budget,
                 stop_on_plant_error=False):
        self.plant, self.desired, self.structure, self.names = plant, desired, structure, names
        self.friction, self.shaper, self.log, self.progress = friction, shaper, log, progress
        self.budget, self.stop_on_plant_error = budget, stop_on_plant_error
        self.tk = plant.sample_times(desired)
        self.dt = float(plant.dt)
        self.xd = plant.reference_on_grid(desired).q
        self.nj = desired.n_joints
        self.model_cache: dict = {}
        self.taps = int(np.clip(round(MODEL_MEMORY / self.dt), 10, max(10, self.tk.size // 2)))
        self.trials: list[Trial] = []
        self.thetas: list[np.ndarray] = []  # log-parameters, shape (n_joints, m), per trial
        self.ys: list[np.ndarray] = []   # reference on the grid, per trial
        self.qs: list[np.ndarray] = []   # measured position on the grid, per trial
        self.used = 0

    def controller(self, theta: np.ndarray):
        gains = {n: np.exp(theta[:, k]) for k, n in enumerate(self.names)}
        return ctl.with_gains(self.structure, **gains)

    def y_of(self, theta, mask) -> tuple[np.ndarray, Trajectory]:
        """Reference positions on ``tk`` (and the reference) for log-parameters ``theta``
        of shape (n_joints, m), preshaping the joints in ``mask``."""
        with quiet_unsettled():  # exploratory gains; the answer's reference is checked
            ref = reference_for(self.desired, self.controller(theta), mask,
                                friction=self.friction, shaper=self.shaper)
        m = min(ref.n_samples, self.tk.size)
        if ref.n_joints == self.nj and np.allclose(ref.t[:m], self.tk[:m], atol=1e-9 * self.dt):
            return self._fit(ref.q), ref      # already on the plant grid (held after its end)
        return self._fit(self.plant.reference_on_grid(ref).q), ref

    def _fit(self, a: np.ndarray) -> np.ndarray:
        """Cut or extend (holding the last value) a signal on the plant grid to ``tk``."""
        n = self.tk.size
        return a[:n] if len(a) >= n else np.vstack([a, np.repeat(a[-1:], n - len(a), axis=0)])

    def cost_of(self, q: np.ndarray) -> np.ndarray:
        """``J`` per joint (metrics' ISE on the grid); a diverged run costs ``inf``."""
        with np.errstate(over="ignore", invalid="ignore"):
            c = np.sum((self.xd - q) ** 2, axis=0) * self.dt
        return np.where(np.isfinite(c), c, np.inf)

    def on_grid(self, run: Trajectory) -> np.ndarray:
        m = min(run.n_samples, self.tk.size)
        if np.allclose(run.t[:m], self.tk[:m], atol=1e-9 * self.dt):
            return self._fit(run.q)
        return np.stack([np.interp(self.tk, run.t, run.q[:, j]) for j in range(self.nj)], axis=1)

    def trial(self, theta, mask, role, baseline_run=None) -> Trial:
        """Run (or replay, or reuse) one trial."""
        index = len(self.trials)
        params = None if not mask.any() else {n: np.exp(theta[:, k]).tolist()
                                                for k, n in enumerate(self.names)}
        y, ref = (self.xd, self.desired) if not mask.any() else self.y_of(theta, mask)
        # the log is the record: a logged trial is replayed even when a baseline run is given
        logged = self.log.replay(index)
        replayed = reused = False
        error = None
        if logged is not None:
            if not _same_params(logged.get("params"), params) or \
                    logged.get("preshaped") != mask.tolist():
                raise InputError(f"log {self.log.path}: trial {index} has parameters "
                                 f"{logged.get('params')}, this learning asks {params}: "
                                 "the log belongs to other settings (give another log path, or "
                                 "delete this one to start afresh)")
            lq = logged["run"]["q"]
            q = np.full((self.tk.size, self.nj), np.nan) if lq is None else np.asarray(lq, float)
            stamp, replayed = logged["time"], True
            reused = bool(logged.get("reused", False))
            self.used += 0 if reused else 1
        elif baseline_run is not None:
            q, stamp, reused = self.on_grid(baseline_run), _now(), True
        else:
            stamp = _now()
            self.used += 1
            try:
                q = self.on_grid(self.plant.run(ref))
            except PlantError as exc:
                if self.stop_on_plant_error:
                    raise
                q, error = np.full((self.tk.size, self.nj), np.nan), str(exc)
                warnings.warn(f"trial {index}: the plant run failed ({exc}); it counts as an "
                              "infinite cost", PreshapeWarning, stacklevel=4)
        cost = self.cost_of(q)
        tr = Trial(index, role, params, mask.tolist(), cost.tolist(), stamp, replayed, reused)
        if not replayed:  # a reused baseline is logged too, so that a resume finds trial 0
            self.log.record(tr, float(self.tk[0]), self.dt, q, error)
        self.trials.append(tr)
        self.thetas.append(np.array(theta, float))
        self.ys.append(y)
        self.qs.append(q)
        if self.progress:
            c = "  ".join(f"{joint_name(j)} {cost[j]:.4g}" for j in range(self.nj))
            tag = " (replayed)" if replayed else " (reused)" if reused else ""
            print(f"learn: trial {index}/{self.budget} {role:8s} cost [rad²·s] {c}{tag}",
                  file=sys.stderr, flush=True)
        return tr


def _propose(prob: _Problem, anchor: np.ndarray, rho: np.ndarray, active: np.ndarray,
             a_idx: list[int], models) -> tuple[np.ndarray, np.ndarray]:
    """Minimize the surrogate of every active joint in its trust box. Returns (theta, gain)."""
    nj, m = anchor.shape
    e_a = np.stack([prob.xd[:, j] - prob.qs[a_idx[j]][:, j] for j in range(nj)], axis=1)
    z_a = np.stack([prob.ys[a_idx[j]][:, j] - prob.xd[:, j] for j in range(nj)], axis=1)
    j_a = np.sum(e_a**2, axis=0) * prob.dt
    mask = np.ones(nj, bool)

    def predict(offsets):  # offsets shape (nj, m), in units of rho
        theta = anchor + offsets * (rho * active)[:, None]
        try:
            y, _ = prob.y_of(theta, mask)
        except (LimitError, ControllerError):
            return np.full(nj, np.inf)
        dz = (y - prob.xd) - z_a
        pred = np.empty(nj)
        for j in range(nj):
            b, a = models[j]
            e = e_a[:, j] - lfilter(b, a, dz[:, j])
            pred[j] = np.sum(e**2) * prob.dt
        pred[~np.isfinite(pred)] = np.inf
        return pred

    best_off, best = np.zeros((nj, m)), j_a.copy()

    def scan(center, axis):
        grid = np.stack(np.meshgrid(*[axis] * m, indexing="ij"), axis=-1).reshape(-1, m)
        for g in grid:
            off = np.clip(center + g, -1.0, 1.0)
            pred = predict(off)
            better = pred < best
            best[better] = pred[better]
            best_off[better] = off[better]

    n_side = 7 if m <= 2 else 5               # coarse grid over the whole box ...
    scan(np.zeros((nj, m)), np.linspace(-1.0, 1.0, n_side))
    step = 1.0 / (n_side - 1)                 # ... then a halving 3^m pattern search
    while step * float(np.max(rho * active)) >= RESOLUTION:
        scan(best_off.copy(), np.array([-step, 0.0, step]))
        step /= 2.0
    theta = anchor + best_off * (rho * active)[:, None]
    gain = np.where(active, (j_a - best) / np.maximum(j_a, 1e-300), 0.0)
    return theta, gain


def _resolve_initial(initial, structure, names, prob, base_q, factor):
    nj = prob.nj
    if initial is None or (isinstance(initial, str) and initial == "nominal"):
        p = _params_of(structure, names)
        return {n: factor * v for n, v in p.items()}, \
            f"{factor:g} x the nominal gains of the structure template (a safe overestimate)"
    if isinstance(initial, str) and initial == "from_run":
        run0 = Trajectory(prob.tk, base_q, np.gradient(base_q, prob.dt, axis=0))
        tau = prob.desired.sample(prob.tk).tau
        ident = identify(run0, prob.desired, structure, torque=tau, fallback=True)
        note = f" ({'; '.join(ident.notes)})" if ident.notes else ""
        return {n: factor * v for n, v in ident.params.items()}, (
            f"{factor:g} x the law fitted to the nominal torques on the no-preshaping "
            f"error{note}")
    if isinstance(initial, Identification):
        return {n: np.array(initial.params[n], float) for n in names}, \
            f"identified from one run ({initial.torque_source} torques)"
    if hasattr(initial, "param_names"):
        return _params_of(initial, names), "given controller"
    if isinstance(initial, dict):
        out = {}
        for n in names:
            if n not in initial:
                raise InputError(f"initial: missing parameter {n!r} (expected {list(names)})")
            out[n] = np.broadcast_to(np.asarray(initial[n], float), (nj,)).copy()
        return out, "given"
    raise InputError(f"initial: expected None, 'nominal', 'from_run', a dict, a controller or an "
                     f"Identification, got {type(initial).__name__}")


def learn(plant, desired: Trajectory, structure, *, initial=None, budget: int = 15, log=None,
          friction=None, progress: bool = True, rng_seed: int = 0,
          baseline: Trajectory | None = None, factor: float = OVERESTIMATE,
          shaper: Callable | None = None, preshape_kw: dict | None = None,
          stop_on_plant_error: bool = False, accept_total_cost: bool = False,
          task_robot=None) -> LearningResult:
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
        Initial guess. Default: ``factor`` x the template's gains (a safe overestimate,
        PAPER.md §3.1). ``"from_run"``: ``factor`` x the controller law fitted to the
        nominal torques on the no-preshaping error. A dict ``{name: value per joint}``
        (e.g. the paper's Example 3, ``{"kp": 0.085, "kv": 0.006}``), a controller, or
        the result of :func:`preshape.identification.identify`.
    budget : int
        Maximum number of plant runs of this call, the no-preshaping run included unless
        ``baseline`` is given (>= 2).
    log : path-like, optional
        JSON-lines trial log; an existing log of the same problem is replayed (resume).
    friction : Friction, optional
        Friction model added to the nominal torques when preshaping.
    progress : bool
        Print one line per trial on stderr.
    rng_seed : int
        Recorded in the log header; the search itself is deterministic (no random draws).
    baseline : Trajectory, optional
        An existing no-preshaping run of ``desired`` on this plant (saves one trial).
    factor : float
        Overestimation factor of the default initial guesses.
    shaper : callable, optional
        ``shaper(desired, controller, friction=...)`` -> object with ``.trajectory``;
        default :func:`preshape.preshaping.preshape`.
    preshape_kw : dict, optional
        More keyword arguments for the shaper (e.g. ``robot=``, ``limits=``).
    stop_on_plant_error : bool
        Re-raise a :class:`~preshape.exceptions.PlantError` of a trial run. Default: the
        trial counts as an infinite cost (a :class:`PreshapeWarning` says so; the log
        records the error) and the search goes on.
    accept_total_cost : bool
        When no trial is better than no preshaping on every joint, return the trial with
        the lowest total cost (the paper's eq. 10) below the no-preshaping total instead
        of no preshaping. Off by default: then no joint is ever worse than without
        preshaping.
    task_robot : Robot, optional
        Choose the answer by the error in the task space, as the paper did for the
        AdeptOne: the measured trial with the lowest tool-point ISE ``∫ |p_d - p|² dt``
        (m²·s, ``p = robot.forward_kinematics(q)``) among those not above the trial
        without preshaping. The search itself still works per joint; one joint may end
        worse than without preshaping, the tool point never does (in this measure).

    Returns
    -------
    LearningResult
    """
    names = _check_structure(structure)
    if desired.tau is None:
        raise InputError("desired.tau: nominal torques are required for preshaping")
    if structure.n_joints != desired.n_joints or plant.n_joints != desired.n_joints:
        raise InputError(f"structure has {structure.n_joints} joints, desired {desired.n_joints}, "
                         f"plant {plant.n_joints}")
    if not (isinstance(budget, (int, np.integer)) and budget >= 2):
        raise InputError(f"budget: expected an integer >= 2 trials, got {budget!r}")
    trial_log = _TrialLog(log, _log_header(desired, structure, names, plant, friction, rng_seed))
    prob = _Problem(plant, desired, structure, names, friction, _bind(shaper, preshape_kw),
                    trial_log, progress, budget, stop_on_plant_error)
    nj, m = desired.n_joints, len(names)
    none = np.zeros(nj, bool)
    full = np.ones(nj, bool)

    base = prob.trial(np.zeros((nj, m)), none, "baseline", baseline_run=baseline)
    j0 = np.asarray(base.cost)
    init, init_source = _resolve_initial(initial, structure, names, prob, prob.qs[0], factor)
    for n, v in init.items():
        for j in range(nj):
            if not (np.isfinite(v[j]) and v[j] > 0):
                raise InputError(f"initial {n} of {joint_name(j)} is {v[j]:g}, must be > 0")
    theta0 = np.stack([np.log(init[n]) for n in names], axis=1)

    def room() -> int:
        return budget - prob.used

    # per-joint state: the best measured preshaped trial (search anchor), trust radius
    rho = np.full(nj, RHO0)
    active = np.ones(nj, bool)
    retreats = np.zeros(nj, int)
    tr = prob.trial(theta0, full, "initial")
    s_idx = [tr.index] * nj

    def best_trials() -> set:
        return {min(range(len(prob.trials)), key=lambda i: prob.trials[i].cost[j])
                for j in range(nj)}

    while active.any() and room() > 0:
        if room() == 1 and len(best_trials()) > 1:
            break            # keep the last trial to measure the per-joint bests together
        models = fit_closed_loop(prob.ys, prob.qs, taps=prob.taps, cache=prob.model_cache)
        anchor = np.stack([prob.thetas[s_idx[j]][j] for j in range(nj)])
        j_anchor = np.array([prob.trials[s_idx[j]].cost[j] for j in range(nj)])
        # signals of the anchor; a diverged anchor (infinite cost) predicts from trial 0
        sig = [s_idx[j] if np.isfinite(j_anchor[j]) else 0 for j in range(nj)]
        theta, gain = _propose(prob, anchor, rho, active, sig, models)
        # a joint still worse than no preshaping whose surrogate sees no way down retreats
        # to higher gains, the safe side (PAPER.md §3.1), instead of stopping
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
    converged = not active.any()

    # ----------------------------------------------- choose a measured answer
    best_idx = [min(range(len(prob.trials)), key=lambda i: prob.trials[i].cost[j])
                for j in range(nj)]
    combo_mask = np.array([i != 0 for i in best_idx])
    combo_theta = np.stack([prob.thetas[best_idx[j] or s_idx[j]][j] for j in range(nj)])
    measured = any(t.preshaped == combo_mask.tolist()
                   and np.allclose(prob.thetas[t.index][combo_mask], combo_theta[combo_mask],
                                   rtol=0, atol=1e-12) for t in prob.trials)
    if not measured and room() >= 1:
        prob.trial(combo_theta, combo_mask, "verify")
    messages = []
    ok = [t for t in prob.trials if all(t.cost[j] <= j0[j] for j in range(nj))]
    chosen = min(ok, key=lambda t: float(np.sum(np.asarray(t.cost) / np.maximum(j0, 1e-300))))
    if accept_total_cost and not any(chosen.preshaped):
        # Opt-in: no trial is better on every joint (through the arm's coupling, preshaping
        # one joint can raise another's error); take the paper's total cost (eq. 10), never
        # worse than no preshaping in total, though one joint may be worse.
        total = [t for t in prob.trials if any(t.preshaped) and np.sum(t.cost) < np.sum(j0)]
        if total:
            chosen = min(total, key=lambda t: float(np.sum(t.cost)))
            msg = (f"no trial beat no preshaping on every joint; trial {chosen.index} is "
                   f"chosen by the total cost (eq. 10): {np.sum(chosen.cost):.4g} vs "
                   f"{np.sum(j0):.4g} rad²·s without preshaping")
            messages.append(msg)
            warnings.warn(msg, PreshapeWarning, stacklevel=2)
    if task_robot is not None:
        chosen = _by_task_cost(prob, task_robot, chosen, messages)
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
        msg = f"{joint_name(j)}: {why}; returning no preshaping for it"
        messages.append(msg)
        warnings.warn(msg, PreshapeWarning, stacklevel=2)
    params = {n: np.exp(theta_c[:, k]) for k, n in enumerate(names)}
    return LearningResult(
        params=params, controller=prob.controller(theta_c), cost=np.asarray(chosen.cost),
        cost_baseline=j0, trials_used=prob.used, budget=budget, history=list(prob.trials),
        initial=init, initial_source=init_source, fell_back=fell, chosen_trial=chosen.index,
        converged=converged, param_names=names, messages=messages)


def _by_task_cost(prob: _Problem, robot, chosen: Trial, messages: list) -> Trial:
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
        warnings.warn(msg, PreshapeWarning, stacklevel=3)
    return prob.trials[best]


# --------------------------------------------------------------- scenario
#: ``[learn].structure`` of a scenario -> controller class (the scenario ``type`` names)
_STRUCTURES = {kind: getattr(ctl, name) for name, kind in _TYPES.items()}


def learn_scenario(sc, *, log=None, budget: int | None = None, identify: bool = False,
                   progress: bool = True, figures=None) -> LearningResult:
    """Learn on a scenario's plant (``preshape learn``; ``[learn]`` in docs/scenario.md).

    Parameters
    ----------
    sc : preshape.scenario.Scenario
        Gives the desired trajectory (its time-optimal plan at ``plan.dt``), the plant,
        and the ``[learn]`` table: ``structure`` (pd, servo, pid, dda_cascade; default:
        the type of ``[preshape].controller`` when it is one of these, else pd),
        ``initial`` (a table of per-joint values, ``"nominal"`` or ``"from_run"``),
        ``budget``, ``friction``, ``choose`` (``"joint"``: never worse on any joint, the
        default; ``"task"``: by the tool-point error, ``task_robot`` of :func:`learn`).
        The template's gains are ``[preshape].controller`` when
        it has the structure's type (``dda_cascade``: Table 1 otherwise); without them the
        default initial guess is ``"from_run"``.
    log : path-like, optional
        Trial log (resumed when it exists).
    budget : int, optional
        Overrides ``[learn].budget`` (default 15).
    identify : bool
        Start from :func:`~preshape.identification.identify` on the no-preshaping run.
    progress : bool
        One line per trial on stderr.
    figures : path-like, optional
        Directory for a cost map per joint around the learned parameters (13 x 13 plant
        runs each) with the search path, ``cost_map_joint<j>.png``.
    """
    from .identification import identify as identify_run
    from .scenario import _Fields, _friction

    f = _Fields(dict(sc.learn_table or {}), "learn", str(sc.source))
    n = sc.robot.n_joints
    model = sc.controller_model()
    # default structure: that of the [preshape] controller model, else a PD
    kind = f.str("structure", _TYPES.get(type(model).__name__, "pd"), choices=set(_STRUCTURES))
    names = _STRUCTURES[kind].param_names
    choose = f.str("choose", "joint", choices={"joint", "task"})
    table_budget = f.num("budget", 15, positive=True, integer=True)
    budget = table_budget if budget is None else budget
    initial = f.get("initial")
    if isinstance(initial, str):
        initial = f.str("initial", choices={"nominal", "from_run"})
    elif isinstance(initial, dict):
        fi = f.sub("initial")
        initial = {name: fi.vec(name, n, positive=True) for name in names if fi.has(name)}
        fi.check_unknown()
    elif initial is not None:
        f.fail("initial", f"expected a table of per-joint values or 'nominal'/'from_run', got {initial!r}")
    friction = _friction(f.sub("friction"), n)
    f.check_unknown()
    desired = sc.plan().trajectory(sc.dt)
    plant = sc.plant()
    if isinstance(model, _STRUCTURES[kind]):
        template = model
    elif kind == "dda_cascade":
        template = ctl.DDACascade.paper(dt=plant.dt)
    else:
        template = _STRUCTURES[kind](**{name: np.ones(n) for name in names}, dt=plant.dt)
        initial = "from_run" if initial is None else initial
    baseline = None
    if identify:
        baseline = plant.run(desired)
        initial = identify_run(baseline, desired, template, robot=sc.robot)
    result = learn(plant, desired, template, initial=initial, budget=budget, log=log,
                   friction=friction, progress=progress, baseline=baseline,
                   task_robot=sc.robot if choose == "task" else None)
    if figures is not None:
        from .learning_studies import _cost_map_figures

        _cost_map_figures(plant, desired, template, result, figures, friction=friction,
                          progress=progress)
    return result


# re-exported: the cost map and the tools beyond the paper live in learning_studies.py
from .learning_studies import (  # noqa: E402,F401
    CostMap,
    StructureChoice,
    TransferResult,
    choose_structure,
    cost_map,
    plot_cost_map,
    transfer,
)
