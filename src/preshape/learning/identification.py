"""Identification from recorded runs: the controller law from one run, the closed loop from trials.

* :func:`identify` -- the preshaping parameters of an assumed controller structure from
  one recorded run *without* preshaping, by least squares of the controller law on the
  recorded error (measured torques, or inverse dynamics of the measured motion). The
  learned parameters minimize the error rather than identify the controller (Shiller &
  Chang 1995, sec. 3); identification is a starting point that is usually close (``docs/learning.md``).
* :func:`fit_closed_loop` -- an FIR model of each joint's closed loop, reference to
  position, from the trial runs; the learning search (:mod:`preshape.learning`) predicts
  with it how the error changes when the reference changes (its surrogate).

The studies around learning (cost map, transfer, structure choice) are in
:mod:`preshape.learning.studies`.

Controller laws, per joint, written as ``target = sum_p K_p * regressor_p`` (``e = y - q``,
``ed`` the controller's derivative of the error, see :mod:`preshape.controllers`)::

    PD             tau                               = kp e + kv ed
    PositionServo  tau                               = kp e - kv qd   (qd, e per feedback:
                                                                      servo_signals)
    PID            tau                               = kp e + ki I(e) + kd ed
    DDACascade     (tau / (kt kva) + kfb qd) / kdc   = kp (c e) + kv (c ed),  c = counts/rad

Arrays follow the package convention: time is axis 0, shape ``(n_samples, n_joints)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from .._jit import njit

from .. import controllers as ctl
from ..exceptions import InputError, joint_name
from ..robots.base import Robot
from ..trajectory import Trajectory
from .common import Structure, check_structure


__all__ = ["Identification", "identify", "law_regressors", "error_derivative",
           "fit_closed_loop", "servo_signals"]


def law_regressors(structure: Structure, e: np.ndarray, ed: np.ndarray, qd: np.ndarray,
                   tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The controller law of ``structure`` as a linear regression in its parameters.

    Parameters
    ----------
    structure : PD, PositionServo, PID or DDACascade
        Template controller; its ``param_names`` are the unknowns.
    e : ndarray, shape (n_samples, n_joints)
        Position error ``y - q``, rad.
    ed : ndarray, shape (n_samples, n_joints)
        The controller's derivative of the error, rad/s.
    qd : ndarray, shape (n_samples, n_joints)
        Measured joint velocity, rad/s.
    tau : ndarray, shape (n_samples, n_joints)
        Joint torque, N·m.
    dt : float
        Sample period, s (for the PID integral).

    Returns
    -------
    target : ndarray, shape (n_samples, n_joints)
        Left-hand side of the law (N·m, or V for the cascade).
    regressors : ndarray, shape (n_samples, n_joints, n_params)
        One column per entry of ``structure.param_names``.
    """
    names = check_structure(structure)
    if isinstance(structure, ctl.DDACascade):
        c = structure.counts_per_rad
        target = (tau / (structure.kt * structure.kva) + structure.kfb * qd) / structure.kdc
        cols = {"kp": c * e, "kv": c * ed}
    else:
        target = tau
        cols = {"kp": e, "kv": -qd if isinstance(structure, ctl.PositionServo) else ed,
                "kd": ed, "ki": np.cumsum(e, axis=0) * dt}
    return target, np.stack([cols[n] for n in names], axis=-1)


def error_derivative(structure: Structure, e: np.ndarray, yd: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """The derivative of the error the controller uses, shape (n_samples, n_joints), rad/s.

    Digital laws with ``derivative="difference"`` use the backward difference
    ``(e_k - e_{k-1}) / dt`` with ``e_{-1} = 0``; the others ``yd - qd``.

    Parameters
    ----------
    structure : controller object
        Gives ``dt`` and ``derivative``.
    e : ndarray, shape (n_samples, n_joints)
        Position error ``y - q``, rad.
    yd : ndarray, shape (n_samples, n_joints)
        Reference velocity, rad/s.
    qd : ndarray, shape (n_samples, n_joints)
        Measured velocity, rad/s.
    """
    if structure.dt is not None and getattr(structure, "derivative", "velocity") == "difference":
        return np.diff(e, axis=0, prepend=np.zeros_like(e[:1])) / structure.dt
    return yd - qd


def servo_signals(structure: Structure, e: np.ndarray, q: np.ndarray, qd: np.ndarray,
                  tau: np.ndarray, yd: np.ndarray, dt: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The error and velocity a :class:`~preshape.controllers.PositionServo` law reads.

    Per its ``feedback``: ``"sampled"`` and ``"continuous"`` the measured ``qd_k`` (the
    continuous law holds at ``t_k`` too, where a plant samples its torque); ``"backward"``
    ``(q_k - q_{k-1}) / dt``; ``"forward"`` ``(q_{k+1} - q_k) / dt`` and ``"forward_state"``
    also the error ``y_k - q_{k+1}``, the last sample dropped. Other structures: unchanged.

    Parameters
    ----------
    structure : controller object
        The assumed controller.
    e, q, qd, tau, yd : ndarray, shape (n_samples, n_joints)
        Error ``y - q`` (rad), measured position (rad) and velocity (rad/s), torque (N·m),
        reference velocity (rad/s).
    dt : float
        Sample period, s.

    Returns
    -------
    e, qd, tau, yd : ndarray
        The same, shape (n_samples, n_joints) or (n_samples - 1, n_joints).
    """
    fb = getattr(structure, "feedback", "sampled") if isinstance(structure, ctl.PositionServo) \
        else "sampled"
    if fb in ("sampled", "continuous"):
        return e, qd, tau, yd
    if fb == "backward":
        return e, np.diff(q, axis=0, prepend=q[:1]) / dt, tau, yd
    ahead = np.diff(q, axis=0) / dt
    e = e[:-1] - (dt * ahead if fb == "forward_state" else 0.0)
    return e, ahead, tau[:-1], yd[:-1]


@dataclass
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    params : dict of str to ndarray, shape (n_joints,)
        Estimated parameters, keyed by ``structure.param_names`` (units of the structure).
    controller : controller object
        ``structure`` with the estimated parameters.
    torque_source : str
        ``"measured"`` (run.tau) or ``"inverse dynamics"``.
    fit_rms : ndarray, shape (n_joints,)
        RMS residual of the law fit (units of the law's left-hand side).
    notes : list of str
        Parameters the run did not determine (``fallback=True``).
    """

    params: dict
    controller: object
    torque_source: str
    fit_rms: np.ndarray = field(default_factory=lambda: np.zeros(0))
    notes: list = field(default_factory=list)


def identify(run: Trajectory, desired: Trajectory, structure: Structure, *,
             robot: Robot | None = None,
             torque: np.ndarray | None = None, window: float = 0.02,
             fallback: bool = False) -> Identification:
    """Estimate the preshaping parameters from one recorded run without preshaping.

    The reference of such a run is the desired trajectory itself, so the controller saw
    the error ``e = x_d - q``. The law of ``structure`` (module docstring) is fitted by
    linear least squares, per joint, to the torque: the measured torque ``run.tau`` when
    the plant provides it, else the inverse dynamics ``robot.inverse_dynamics`` of the
    measured motion, with velocity and acceleration from a Savitzky-Golay smoother of the
    measured positions (for a digital controller, whose torque is held over a sample, the
    acceleration is taken at mid-sample).

    Parameters
    ----------
    run : Trajectory
        The measured run (``t`` shape (n_samples,), ``q``/``qd`` shape
        (n_samples, n_joints) in rad, rad/s; ``tau`` in N·m if measured).
    desired : Trajectory
        The desired trajectory that was sent as the reference.
    structure : PD, PositionServo, PID or DDACascade
        Assumed controller; only its ``param_names`` are estimated, the other fields
        (sample period, derivative mode, cascade constants) are taken as known.
    robot : Robot, optional
        Needed when the run has no measured torques.
    torque : ndarray, shape (n_samples, n_joints), optional
        Torque to fit instead (N·m), e.g. the nominal torques on the run's grid; used by
        :func:`preshape.learning.learn` for its run-based initial guess.
    window : float
        Smoother window for the inverse-dynamics path, s.
    fallback : bool
        When the fit gives a parameter <= 0 (the run does not determine it, or the
        structure is wrong): refit with nonnegative least squares, and give a parameter
        that is still zero the value that alone would explain the rms torque,
        ``rms(target) / rms(regressor)`` (noted in ``notes``). Default: raise.

    Returns
    -------
    Identification
    """
    names = check_structure(structure)
    if run.n_joints != desired.n_joints or structure.n_joints != run.n_joints:
        raise InputError(f"run has {run.n_joints} joints, desired {desired.n_joints}, "
                         f"structure {structure.n_joints}")
    dt = float(np.median(np.diff(run.t))) if run.n_samples > 1 else 0.0
    ref = desired.sample(run.t)
    e = ref.q - run.q
    if torque is not None:
        tau, source, qd = np.asarray(torque, dtype=float), "given", run.qd
        if tau.shape != run.q.shape:
            raise InputError(f"torque: expected shape {run.q.shape}, got {tau.shape}")
    elif run.tau is not None:
        tau, source, qd = run.tau, "measured", run.qd
    elif robot is not None:
        tau, qd = _inverse_dynamics(run, robot, dt, window, structure.dt is not None)
        source = "inverse dynamics"
    else:
        raise InputError("run.tau: the run has no measured torques; give robot= for inverse "
                         "dynamics")
    e, qd, tau, yd = servo_signals(structure, e, run.q, qd, tau, ref.qd, dt)
    ed = error_derivative(structure, e, yd, qd)
    target, reg = law_regressors(structure, e, ed, qd, tau, dt)
    params = {n: np.zeros(run.n_joints) for n in names}
    rms = np.zeros(run.n_joints)
    notes: list[str] = []
    for j in range(run.n_joints):
        sol, rms[j] = _fit_joint(reg[:, j, :], target[:, j], names, j, fallback, notes)
        for k, n in enumerate(names):
            params[n][j] = sol[k]
    return Identification(params, ctl.with_gains(structure, **params), source, rms, notes)


def _fit_joint(a: np.ndarray, target: np.ndarray, names, j: int, fallback: bool,
               notes: list[str]) -> tuple[np.ndarray, float]:
    """Least squares of one joint's law ``target = a @ params``; ``(params, rms residual)``."""
    scale = np.linalg.norm(a, axis=0)
    if not np.all(scale > 0):
        raise InputError(f"run of {joint_name(j)}: the error is zero, nothing to identify")
    sol, *_ = np.linalg.lstsq(a / scale, target, rcond=None)
    sol = sol / scale
    bad = [k for k in range(len(names)) if not sol[k] > 0]
    if bad and not fallback:
        k = bad[0]
        raise InputError(
            f"identified {names[k]} of {joint_name(j)} is {sol[k]:.4g}, must be > 0: the "
            "run does not determine it; give initial= explicitly")
    if bad:
        from scipy.optimize import nnls   # lazy (scipy's import time)

        sol = nnls(a / scale, target)[0] / scale
        for k in range(len(names)):
            if not sol[k] > 0:
                sol[k] = np.sqrt(np.mean(target ** 2) / np.mean(a[:, k] ** 2))
                notes.append(f"{names[k]} of {joint_name(j)}: not determined by the run; "
                             f"set to rms(torque) / rms(regressor) = {sol[k]:.4g}")
    return sol, float(np.sqrt(np.mean((a @ sol - target) ** 2)))


def _inverse_dynamics(run: Trajectory, robot, dt: float, window: float, digital: bool):
    from scipy.signal import savgol_filter   # lazy: ~1 s to import, not needed to plan

    n = run.n_samples
    w = int(round(window / dt)) | 1
    w = max(5, min(w, n - (1 - n % 2)))
    if w > n:
        raise InputError(f"run: {n} samples are too few to differentiate (need {w})")
    qd = savgol_filter(run.q, w, 3, deriv=1, delta=dt, axis=0, mode="interp")
    qdd = savgol_filter(run.q, w, 3, deriv=2, delta=dt, axis=0, mode="interp")
    if digital:  # torque tau_k is held over [t_k, t_k+1): accelerations at mid-sample
        qdd = 0.5 * (qdd + np.vstack([qdd[1:], qdd[-1:]]))
        qd = qd + 0.5 * dt * qdd
    return robot.inverse_dynamics(run.q, qd, qdd), qd


# ------------------------------------------------------------- closed loop
def fit_closed_loop(ys: list[np.ndarray], qs: list[np.ndarray], taps: int = 250,
                    smooth: float = 1e-3, cache: dict | None = None
                    ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Fit each joint's closed loop, reference -> position, as an FIR filter.

    The fit uses the *differences* of every run from the first one (the no-preshaping
    run): ``dq_r = q_r - q_0`` against ``dy_r = y_r - y_0``. Disturbances common to the
    runs (friction along nearly the same motion, the error of the unshaped loop) cancel
    in the differences, and the preshaping corrections excite the loop with the sharp
    features of the torque switches. The impulse response ``h`` (``taps`` samples, one
    sample of input delay: a digital controller reads ``y_k`` at ``t_k`` and acts until
    ``t_{k+1}``) minimizes ``||dq - h * dy||² + smooth * s² ||D² h||²`` (``D²`` the second
    difference, ``s²`` the mean squared regressor, so ``smooth`` is scale-free).

    Parameters
    ----------
    ys, qs : list of ndarray, each shape (n_samples, n_joints)
        Reference sent and measured position of every run, rad (first: the baseline).
    taps : int
        FIR length, samples.
    smooth : float
        Relative weight of the smoothness penalty.
    cache : dict, optional
        Normal-equation terms of runs already seen, keyed by (run index, joint, taps);
        pass the same dict as runs are appended (the first run must stay the same).

    Returns
    -------
    list of (b, a)
        Per joint, coefficients for ``scipy.signal.lfilter(b, a, dy)``: the predicted
        change of position for a change ``dy`` of the reference. With fewer than two
        runs, a one-sample delay ``([0, 1], [1])``.
    """
    nj = ys[0].shape[1]
    delay = (np.array([0.0, 1.0]), np.array([1.0]))
    if len(ys) < 2:
        return [delay] * nj
    out = []
    d2 = np.diff(np.eye(taps), 2, axis=0)
    penalty = d2.T @ d2
    cache = {} if cache is None else cache
    for j in range(nj):
        ata, atb, s2 = np.zeros((taps, taps)), np.zeros(taps), 0.0
        for r in range(1, len(ys)):
            key = (r, j, taps)
            if key not in cache:
                cache[key] = _fir_terms(ys[r][:, j] - ys[0][:, j], qs[r][:, j] - qs[0][:, j],
                                        taps)
            if cache[key] is None:
                continue                               # a diverged run: no information
            ata += cache[key][0]
            atb += cache[key][1]
            s2 += cache[key][2]
        if not s2 > 0:
            out.append(delay)
            continue
        h = _cholesky_solve_kernel(ata + smooth * s2 / taps * penalty, atb)
        out.append((np.r_[0.0, h], np.array([1.0])))
    return out


def _fir_terms(dy: np.ndarray, dq: np.ndarray, taps: int):
    """``(A^T A, A^T dq, sum A²)`` of the delayed-input FIR regression, or None."""
    if not (np.all(np.isfinite(dy)) and np.all(np.isfinite(dq))):
        return None
    return _fir_normal_kernel(np.ascontiguousarray(dy, float), np.ascontiguousarray(dq, float),
                              int(taps))


@njit(cache=True)
def _fir_normal_kernel(dy, dq, taps):  # pragma: no cover - compiled
    """Normal equations of ``dq_t = sum_i h_i dy_{t-1-i}`` without forming the matrix.

    Column ``i`` of the regression matrix is ``dy`` delayed by ``i + 1`` samples, so
    ``(A^T A)_{ik} = sum_{u=0}^{n-2-k} dy_{u+k-i} dy_u`` for ``i <= k``: partial sums of
    the lagged products.
    """
    n = dy.size
    ata = np.zeros((taps, taps))
    atb = np.zeros(taps)
    part = np.zeros(n + 1)
    for d in range(min(taps, n)):
        part[0] = 0.0
        for u in range(n - d):
            part[u + 1] = part[u] + dy[u + d] * dy[u]
        for i in range(taps - d):
            k = i + d
            m = n - 1 - k
            if m > 0:
                ata[i, k] = part[min(m, n - d)]
                ata[k, i] = ata[i, k]
    for i in range(taps):
        s = 0.0
        for tt in range(i + 1, n):
            s += dy[tt - 1 - i] * dq[tt]
        atb[i] = s
    s2 = 0.0
    for i in range(taps):
        s2 += ata[i, i]
    return ata, atb, s2


@njit(cache=True)
def _cholesky_solve_kernel(a, b):  # pragma: no cover - compiled
    """Solve ``a x = b`` for a symmetric positive definite ``a`` (Cholesky, in numba: no
    BLAS threads, which oversubscribe a loaded machine for matrices this small)."""
    n = b.size
    el = np.zeros((n, n))
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= el[j, k] * el[j, k]
        el[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= el[i, k] * el[j, k]
            el[i, j] = s / el[j, j]
    y = np.zeros(n)
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= el[i, k] * y[k]
        y[i] = s / el[i, i]
    x = np.zeros(n)
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= el[k, i] * x[k]
        x[i] = s / el[i, i]
    return x
