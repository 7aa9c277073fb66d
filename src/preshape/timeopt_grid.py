"""Grid design, problem set-up, the solution's representation and error messages of
:mod:`preshape.timeopt`.

Split from :mod:`preshape.timeopt` to keep it readable (the reachability kernels are in
:mod:`preshape.timeopt_kernels`, the in-segment margins in :mod:`preshape.timeopt_margins`).
Public here only :func:`path_coefficients` (re-exported by :mod:`preshape.timeopt`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import timeopt_kernels as _k
from .timeopt_kernels import BIG
from .exceptions import InfeasibleError, InputError, joint_name
from .paths import JointPath
from .robots.base import Robot, as_samples, per_joint
from .robots.planar import PlanarArm
from .timeopt_margins import _margins

def path_coefficients(robot: Robot, path: JointPath, s: np.ndarray, friction: bool = True):
    """Dynamics along the path, ``tau = a sdd + b sd² + c + Fc sign(q') + v sd``.

    Parameters
    ----------
    robot : Robot
    path : JointPath
    s : ndarray, shape (n_samples,)
        Path parameters (m for workspace paths).
    friction : bool
        Include the robot's friction (else ``fc`` and ``v`` are zero).

    Returns
    -------
    q, dq, ddq : ndarray, shape (n_samples, n_joints)
        ``q(s)`` (rad), ``q'(s)``, ``q''(s)``.
    a, b, c : ndarray, shape (n_samples, n_joints)
        ``a = M q'`` (N·m·s²/m), ``b = M q'' + h(q, q')`` (N·m·s²/m²), ``c = g(q)`` (N·m).
    fc, v : ndarray, shape (n_samples, n_joints)
        Coulomb torque ``Fc sign(q')`` (N·m) and viscous coefficient ``Fv q'`` (N·m·s/m).
    """
    q, dq, ddq = path.evaluate(s)
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    ddq = np.asarray(ddq, dtype=float)
    if (isinstance(robot, PlanarArm) and q.ndim == 2 and q.shape[1] == 2 and dq.shape == q.shape
            and ddq.shape == q.shape and robot._fast_ok("mass_matrix", "gravity", "bias")):
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            as_samples("q", q, 2)  # the validating route's error
            as_samples("qd", dq, 2)
        a, b, c = robot._path_dynamics(q, dq, ddq)
    else:
        M = robot.mass_matrix(q)
        c = robot.gravity(q)
        a = np.einsum("nij,nj->ni", M, dq)
        b = np.einsum("nij,nj->ni", M, ddq) + robot.bias(q, dq) - c
    if friction:
        fc = robot.friction.coulomb * np.sign(dq)
        v = robot.friction.viscous * dq
    else:
        fc = np.zeros_like(dq)
        v = np.zeros_like(dq)
    return q, dq, ddq, a, b, c, fc, v


_TOL = 1e-10  # feasibility tolerance of the 1-D steps, relative to the torque limit
_TOUCH = 0.995  # the coarse solution touches the velocity limit curve above this share of x
_ADAPT_BETA = 0.85  # weight of the adapted density against a uniform one


def _scales(tau_min: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """Torque scale per joint (the larger finite limit magnitude, else 1), N·m."""
    lim = np.where(np.isfinite(tau_max), np.abs(tau_max), 0.0)
    lim = np.maximum(lim, np.where(np.isfinite(tau_min), np.abs(tau_min), 0.0))
    return np.where(lim > 0, lim, 1.0)


def _azero(a: np.ndarray) -> np.ndarray:
    """Per-joint threshold below which ``a_j`` counts as a zero-inertia point."""
    # column by column: numpy's axis-0 reduction of a (N, 2) array is slow
    top = np.array([np.max(np.abs(a[:, j])) for j in range(a.shape[1])])
    return 1e-12 * np.maximum(top, 1e-300)


def _row_max(M: np.ndarray) -> np.ndarray:
    """``np.max(M, axis=1)`` of an (N, n) array (faster for few columns; NaN propagates)."""
    out = M[:, 0].copy()
    for j in range(1, M.shape[1]):
        np.maximum(out, M[:, j], out=out)
    return out


def _row_any(M: np.ndarray) -> np.ndarray:
    """``M.any(axis=1)`` of an (N, n) bool array (faster for few columns)."""
    out = M[:, 0].copy()
    for j in range(1, M.shape[1]):
        np.logical_or(out, M[:, j], out=out)
    return out


def _where(path, s: float) -> str:
    """``s = ...`` and, when the path has a robot, the tool point there."""
    text = f"s = {s:.4g}"
    if getattr(path, "robot", None) is not None:
        try:
            p = np.ravel(path.tool_points(np.array([s])))
            text += " (tool point (" + ", ".join(f"{v:.4g}" for v in p) + ") m)"
        except Exception:  # noqa: BLE001 - the location text is best effort
            pass
    return text


def _prepare(robot, path, s, friction, tmin, tmax, vmax, rest0, rest1):
    """Coefficients and torque bounds on the grid ``s``; checks rest at the ends."""
    _, dq, _, a, b, c, fc, v = path_coefficients(robot, path, s, friction)
    for name, arr in (("a", a), ("b", b), ("c", c)):
        if not np.isfinite(arr).all():
            i, j = np.argwhere(~np.isfinite(arr))[0]
            raise InputError(f"path: dynamics coefficient {name} of {joint_name(j)} is not finite "
                             f"at {_where(path, s[i])}")
    for i, rest in ((0, rest0), (s.size - 1, rest1)):
        msg = _static_message(path, s, c, tmin, tmax, i) if rest else None
        if msg:
            raise InfeasibleError(msg)
    fc_coef = np.asarray(robot.friction.coulomb if friction else np.zeros(robot.n_joints), float)
    # at a rest start the first instant has qd = 0 (no Coulomb torque in the model): its
    # constraint holds for both; the final instant of a rest end is sampled at rest
    U0, L0, vcap = limits_kernel(c, dq, fc_coef, tmin, tmax, vmax, rest0, False)
    return {"a": a, "b": b, "c": c, "v": v, "U0": U0, "L0": L0, "vcap": vcap,
            "azero": _azero(a), "dq": dq, "fc": fc_coef, "lim": (tmin, tmax, vmax, rest0)}


def _subsample(p, idx):
    """The problem of :func:`_prepare` on the grid points ``idx`` (no new evaluation)."""
    out = {k: p[k][idx] for k in ("a", "b", "c", "v", "dq")}
    tmin, tmax, vmax, rest0 = p["lim"]
    out["U0"], out["L0"], out["vcap"] = limits_kernel(out["c"], out["dq"], p["fc"], tmin, tmax,
                                                      vmax, rest0, False)
    out["azero"] = _azero(out["a"])
    return out


def _plain_solve(p, s, S, x0, x_end):
    """One solve without margins (the coarse pass); ``x = sd²`` or None if it fails.

    Sets ``p["touch"]``: the points where the solution is at the velocity limit curve.
    """
    H = np.diff(s)
    args = (p["a"], p["b"], p["v"], p["U0"], p["L0"], S)
    mvc = _k.mvc_kernel(*args, p["vcap"], p["azero"], _TOL)
    if (mvc < 0).any():
        return None
    cap = np.minimum(mvc, p["vcap"])
    # constant path acceleration per segment: a smooth estimate (for the grid design and
    # the first margin of the fine solve)
    cst = np.ones(H.size, dtype=np.bool_)
    lo, hi, fail, _, GS, MS = _k.backward_kernel(*args, p["azero"], cst, cap, min(x_end, cap[-1]), H,
                                         _TOL)
    if fail >= 0 or not (lo[0] - 1e-12 <= x0 <= hi[0] + 1e-12):
        return None
    x, fail = _k.forward_kernel(*args, p["azero"], cst, lo, hi, min(max(x0, lo[0]), hi[0]), H,
                                _TOL, GS, MS)
    if fail >= 0:
        return None
    p["touch"] = x >= _TOUCH * cap  # where the solution rides the velocity limit curve
    return x


def _adapted_grid(sc, xc, co, S, N):
    """``N + 1`` grid points with density ``(1 - beta) + beta sqrt(rho)`` (normalized).

    On a segment of constant path acceleration ``u`` the torque of joint ``j`` drifts
    at ``dtau_j/ds = a_j' u + b_j' x + 2 b_j u + c_j' + v_j' sd + v_j u / sd`` while only
    one end can be at the limit, so the segment loses time about ``h² rho`` with
    ``rho = max_j |dtau_j/ds| / (S_j sd)``; spacing ``h ∝ rho^(-1/2)`` minimizes the sum
    for a given number of segments. ``rho`` is taken from the coarse solution at its
    segment midpoints (the ``v u / sd`` term makes the grid fine near rest).
    """
    hc = np.diff(sc)[:, None]
    rho = _drift_kernel(sc, xc, co["a"], co["b"], co["c"], co["v"], S)
    dens = np.sqrt(rho)
    L = sc[-1] - sc[0]
    mean = np.sum(dens * hc[:, 0]) / L
    if not (np.isfinite(mean) and mean > 0):
        return np.linspace(sc[0], sc[-1], N + 1)
    n = (1 - _ADAPT_BETA) + _ADAPT_BETA * dens / mean
    cum = np.concatenate([[0.0], np.cumsum(n * hc[:, 0])])
    cum *= L / cum[-1]
    s = sc[0] + np.interp(np.linspace(0.0, L, N + 1), cum, sc - sc[0])
    s[0], s[-1] = sc[0], sc[-1]
    if not (np.diff(s) > 0).all():
        return np.linspace(sc[0], sc[-1], N + 1)
    return s


@njit(cache=True, error_model="numpy")
def _drift_kernel(sc, xc, A, B, C, V, S):
    """``rho`` of :func:`_adapted_grid` per coarse segment, shape (N_coarse,) (nan
    propagates, a zero speed everywhere gives inf or nan: the caller falls back)."""
    nc = sc.size - 1
    n = A.shape[1]
    sdm = np.empty(nc)
    top = -np.inf
    for i in range(nc):
        sdm[i] = 0.5 * (np.sqrt(xc[i]) + np.sqrt(xc[i + 1]))
        if sdm[i] > top or sdm[i] != sdm[i]:
            top = sdm[i]
    rho = np.empty(nc)
    for i in range(nc):
        h = sc[i + 1] - sc[i]
        u = (xc[i + 1] - xc[i]) / (2 * h)
        xm = 0.5 * (xc[i] + xc[i + 1])
        sm = sdm[i]
        m = -np.inf
        for j in range(n):
            bm = 0.5 * (B[i, j] + B[i + 1, j])
            vm = 0.5 * (V[i, j] + V[i + 1, j])
            drift = ((A[i + 1, j] - A[i, j]) / h * u + (B[i + 1, j] - B[i, j]) / h * xm
                     + 2 * bm * u + (C[i + 1, j] - C[i, j]) / h
                     + (V[i + 1, j] - V[i, j]) / h * sm)
            if sm > 0:
                drift += vm * u / sm
            val = abs(drift) / S[j]
            if val > m or val != val:
                m = val
            if m != m:
                break
        rho[i] = m / max(sm, 1e-6 * top)
    return rho


def _static_message(path, s, c, tmin, tmax, i):
    """Message for a joint that cannot hold still at grid point i, or None."""
    over = np.maximum(c[i] - tmax, tmin - c[i])
    j = int(np.argmax(over))
    if over[j] <= 0:
        return None
    lim = tmax[j] if c[i, j] > tmax[j] else tmin[j]
    return (f"{joint_name(j)} needs {c[i, j]:.4g} N·m to hold still at {_where(path, s[i])}, "
            f"beyond its limit {lim:.4g} N·m")


def _point_message(path, s, a, c, U, L, tmin, tmax, i):
    msg = _static_message(path, s, c, tmin, tmax, i)
    if msg:
        return msg
    # the acceleration intervals of two joints do not overlap even at rest
    n = a.shape[1]
    best, pair = -np.inf, (0, min(1, n - 1))
    for j in range(n):
        for kk in range(n):
            if j == kk or a[i, j] == 0 or a[i, kk] == 0:
                continue
            lj = sorted((L[i, j] / a[i, j], U[i, j] / a[i, j]))
            lk = sorted((L[i, kk] / a[i, kk], U[i, kk] / a[i, kk]))
            gap = lj[0] - lk[1]
            if gap > best:
                best, pair = gap, (j, kk)
    j, kk = pair
    return (f"no torques within the limits move along the path at {_where(path, s[i])}: "
            f"{joint_name(j)} and {joint_name(kk)} need incompatible path accelerations "
            f"even at rest (limits {tmax[j]:.4g} N·m and {tmax[kk]:.4g} N·m)")


def _stage_message(path, s, c, tmin, tmax, i):
    """Message for stage i whose controllable set is empty (no speed reaches the end)."""
    where = _where(path, s[i])
    over = np.maximum(c[i] - tmax, tmin - c[i])
    j = int(np.argmax(over))
    lim = tmax[j] if c[i, j] > 0 else tmin[j]
    if over[j] > 0:
        return (f"path cannot be traversed at {where}: {joint_name(j)} needs {c[i, j]:.4g} N·m "
                f"there even at rest, beyond its limit {lim:.4g} N·m, and no reachable speed "
                f"carries it across")
    ratio = np.abs(c[i]) / np.maximum(np.abs(np.where(c[i] > 0, tmax, tmin)), 1e-300)
    j = int(np.argmax(ratio))
    lim = tmax[j] if c[i, j] > 0 else tmin[j]
    return (f"path cannot be traversed at {where}: no path speed there reaches the end within "
            f"the torque limits (tightest: {joint_name(j)}, {c[i, j]:.4g} N·m at rest against "
            f"its limit {lim:.4g} N·m)")


# ------------------------------------------------------------ preparation
# ------------------------------------------------ arguments and one margin solve
def _check_args(robot, path, n_grid, sd_start, sd_end):
    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a preshape.robots.Robot, got {type(robot).__name__}")
    if not isinstance(path, JointPath):
        raise InputError(f"path: expected a preshape.paths.JointPath, got {type(path).__name__}")
    if path.n_joints != robot.n_joints:
        raise InputError(f"path: has {path.n_joints} joints, robot {robot.name} has "
                         f"{robot.n_joints}")
    if not (np.isfinite(path.length) and path.length > 0):
        raise InputError(f"path.length: must be a positive number, got {path.length}")
    if isinstance(n_grid, bool) or not isinstance(n_grid, (int, np.integer)) or n_grid < 2:
        raise InputError(f"n_grid: expected an integer >= 2, got {n_grid!r}")
    for name, v in (("sd_start", sd_start), ("sd_end", sd_end)):
        if not (np.isfinite(v) and v >= 0):
            raise InputError(f"{name}: expected a path speed >= 0, got {v}")


def _limits(robot, tau_min, tau_max, qd_max):
    n = robot.n_joints
    tmax = (robot.limits.tau_max if tau_max is None
            else per_joint("tau_max", tau_max, n, positive=True))
    tmin = robot.limits.tau_min if tau_min is None else per_joint("tau_min", tau_min, n)
    if tau_min is None and tau_max is not None:
        tmin = -tmax
    vmax = robot.limits.qd_max if qd_max is None else per_joint("qd_max", qd_max, n, positive=True)
    for j in range(n):
        if not tmin[j] < tmax[j]:
            raise InputError(f"tau_min of {joint_name(j)} is {tmin[j]:g} N·m, must be below "
                             f"tau_max {tmax[j]:g} N·m")
    return np.asarray(tmin, float), np.asarray(tmax, float), np.asarray(vmax, float)


def _margin_solve(a, b, c, v, U0, L0, S, vcap, azero, cst, H, margin, x0, x_end, brk=None):
    """One solve with the given margin: ``(x, u0, u1, bound, n_bisect)``, or None."""
    U = U0 - margin
    L = L0 + margin
    mvc = _k.mvc_kernel(a, b, v, U, L, S, vcap, azero, _TOL)
    if (mvc < 0).any():
        return None
    xcap = np.minimum(mvc, vcap)
    N = H.size
    if x_end > xcap[N] * (1 + 1e-9):
        return None
    lo, hi, fail, nbis, GS, MS = _k.backward_kernel(a, b, v, U, L, S, azero, cst, xcap,
                                            min(x_end, xcap[N]),
                                            H, _TOL)
    if fail >= 0 or not (lo[0] * (1 - 1e-9) - 1e-12 <= x0 <= hi[0] * (1 + 1e-9) + 1e-12):
        return None
    x, fail = _k.forward_kernel(a, b, v, U, L, S, azero, cst, lo, hi, min(max(x0, lo[0]), hi[0]),
                                H, _TOL, GS, MS)
    if fail >= 0:
        return None
    u0, u1 = segment_accels(a, b, v, U, L, azero, cst, x, H)
    if speed_dips(x, u0, u1, H).any():
        return None
    bound = _margins(x, u0, u1, xcap, H, a, b, c, v, U0, L0, azero, 1.0, False, brk) + 1e-12 * S
    return x, u0, u1, bound, nbis


@njit(cache=True)
def limits_kernel(c, dq, fc, tmin, tmax, qdmax, rest0, rest1):
    """Torque bounds on ``a u + b x + v sqrt(x)`` and the velocity cap on x.

    Coulomb friction ``fc_j sign(q'_j)`` is taken over both signs next to a sign change
    of ``q'_j`` (and including 0 at an end at rest). Returns ``(U, L, vcap)``.
    """
    N1, n = c.shape
    U = np.empty((N1, n))
    L = np.empty((N1, n))
    vcap = np.full(N1, BIG)
    for i in range(N1):
        for j in range(n):
            sg = np.sign(dq[i, j])
            lo = sg
            hi = sg
            if i > 0:
                sp = np.sign(dq[i - 1, j])
                lo = min(lo, sp)
                hi = max(hi, sp)
            if i < N1 - 1:
                sn = np.sign(dq[i + 1, j])
                lo = min(lo, sn)
                hi = max(hi, sn)
            if (i == 0 and rest0) or (i == N1 - 1 and rest1):
                lo = min(lo, 0.0)
                hi = max(hi, 0.0)
            U[i, j] = tmax[j] - c[i, j] - fc[j] * hi
            L[i, j] = tmin[j] - c[i, j] - fc[j] * lo
            d = abs(dq[i, j])
            if d > 0.0 and np.isfinite(qdmax[j]):
                w = (qdmax[j] / d) ** 2
                if w < vcap[i]:
                    vcap[i] = w
    return U, L, vcap


@njit(cache=True)
def _interval(A, B, V, U, L, azero, p, w):
    """Interval of path accelerations allowed at point p with x = w: (lo, hi)."""
    n = A.shape[1]
    lo = -np.inf
    hi = np.inf
    rw = np.sqrt(max(w, 0.0))
    for j in range(n):
        aj = A[p, j]
        if abs(aj) <= azero[j]:
            continue
        rest = B[p, j] * w + V[p, j] * rw
        Th = U[p, j] if aj > 0.0 else L[p, j]
        Tl = L[p, j] if aj > 0.0 else U[p, j]
        if np.isfinite(Th):
            hi = min(hi, (Th - rest) / aj)
        if np.isfinite(Tl):
            lo = max(lo, (Tl - rest) / aj)
    return lo, hi


@njit(cache=True)
def segment_accels(A, B, V, U, L, azero, cst, x, H):
    """Path accelerations ``u0`` (start) and ``u1`` (end) of every segment, shape (N,).

    ``u0 + u1 = (x_{i+1} - x_i)/h_i``; among the feasible pairs, the one closest to a
    constant acceleration (smallest ``|u1 - u0|``).
    """
    N = H.size
    u0 = np.empty(N)
    u1 = np.empty(N)
    for i in range(N):
        d = (x[i + 1] - x[i]) / H[i]
        if cst[i]:
            u0[i] = 0.5 * d
            u1[i] = 0.5 * d
            continue
        l0, h0 = _interval(A, B, V, U, L, azero, i, x[i])
        l1, h1 = _interval(A, B, V, U, L, azero, i + 1, x[i + 1])
        lo = max(l0, d - h1)
        hi = min(h0, d - l1)
        if lo > hi:  # within the feasibility tolerance
            v = 0.5 * (lo + hi)
        else:
            v = min(max(0.5 * d, lo), hi)
        u0[i] = v
        u1[i] = d - v
    return u0, u1


@njit(cache=True, inline="always")
def stumpff(z):
    """``(c0, c1, c2)(z)``: cosh(r), sinh(r)/r, (cosh(r) - 1)/r², r = sqrt(z) (z < 0:
    the circular functions)."""
    if abs(z) < 1e-3:
        c0 = 1.0 + z * (0.5 + z * (1.0 / 24.0 + z * (1.0 / 720.0 + z / 40320.0)))
        c1 = 1.0 + z * (1.0 / 6.0 + z * (1.0 / 120.0 + z * (1.0 / 5040.0 + z / 362880.0)))
        c2 = 0.5 + z * (1.0 / 24.0 + z * (1.0 / 720.0 + z * (1.0 / 40320.0 + z / 3628800.0)))
        return c0, c1, c2
    if z > 0.0:
        r = np.sqrt(z)
        sh = np.sinh(0.5 * r)
        return np.cosh(r), np.sinh(r) / r, 2.0 * sh * sh / z
    r = np.sqrt(-z)
    sn = np.sin(0.5 * r)
    return np.cos(r), np.sin(r) / r, 2.0 * sn * sn / (-z)


@njit(cache=True, inline="always")
def _advance(v0, u0, kap, tau):
    """Distance and speed after ``tau`` of ``sigma'' = u0 + kap sigma`` from (0, v0)."""
    c0, c1, c2 = stumpff(kap * tau * tau)
    return v0 * tau * c1 + u0 * tau * tau * c2, v0 * c0 + u0 * tau * c1


@njit(cache=True)
def speed_dips(x, u0, u1, H):
    """Segments whose quadratic ``x(s)`` falls below a tenth of its smaller end value
    inside (the path speed nearly stops there), shape (N,) bool."""
    N = H.size
    out = np.zeros(N, dtype=np.bool_)
    for i in range(N):
        kap = (u1[i] - u0[i]) / H[i]
        if kap > 0.0:
            sg = -u0[i] / kap
            if 0.0 < sg < H[i]:
                out[i] = x[i] - u0[i] * u0[i] / kap <= 0.1 * min(x[i], x[i + 1])
    return out


@njit(cache=True)
def segment_times(x, u0, u1, H):
    """Durations of the segments, shape (N,), s; -1 where the speed vanishes inside.

    On a segment ``sdd = u0 + kap sigma`` (``sigma = s - s_i``, ``kap = (u1 - u0)/h``), a
    linear ODE solved in closed form (:func:`stumpff`); the duration solves
    ``sigma(T) = h`` (safeguarded Newton from the slower end, where the root is simple).
    """
    N = H.size
    T = np.empty(N)
    for i in range(N):
        h = H[i]
        kap = (u1[i] - u0[i]) / h
        r0 = np.sqrt(max(x[i], 0.0))
        r1 = np.sqrt(max(x[i + 1], 0.0))
        if r0 <= r1:
            v, u = r0, u0[i]
        else:
            v, u = r1, -u1[i]
        # the speed inside: x(sigma) is quadratic; its interior minimum must be > 0
        xmin = min(x[i], x[i + 1])
        if kap > 0.0:
            sg = -u0[i] / kap
            if 0.0 < sg < h:
                xmin = min(xmin, x[i] - u0[i] * u0[i] / kap)
        if xmin <= 0.0 and not (x[i] == 0.0 or x[i + 1] == 0.0) or r0 + r1 <= 0.0:
            T[i] = -1.0
            continue
        t = 2.0 * h / (r0 + r1)
        # bracket [ta, tb] with sigma(ta) <= h <= sigma(tb)
        ta = 0.0
        tb = t
        for _ in range(200):
            sb, vb = _advance(v, u, kap, tb)
            if sb >= h:
                break
            ta = tb
            tb *= 2.0
        for _ in range(100):
            sg, vg = _advance(v, u, kap, t)
            f = sg - h
            if f > 0.0:
                tb = min(tb, t)
            else:
                ta = max(ta, t)
            if abs(f) <= 1e-15 * h:
                break
            tn = t - f / vg if vg > 0.0 else -1.0
            if not (ta < tn < tb):
                tn = 0.5 * (ta + tb)
            if abs(tn - t) <= 1e-15 * t:
                t = tn
                break
            t = tn
        T[i] = t
    return T


@njit(cache=True)
def sample_kernel(seg, tau, s, x, u0, u1, H):
    """Path parameter, speed and acceleration at ``tau`` after the start of segments
    ``seg`` (arrays of the same length)."""
    ns = seg.size
    so = np.empty(ns)
    vo = np.empty(ns)
    uo = np.empty(ns)
    for k in range(ns):
        i = seg[k]
        h = H[i]
        kap = (u1[i] - u0[i]) / h
        sg, v = _advance(np.sqrt(max(x[i], 0.0)), u0[i], kap, tau[k])
        sg = min(max(sg, 0.0), h)
        so[k] = s[i] + sg
        vo[k] = max(v, 0.0)
        uo[k] = u0[i] + kap * sg
    return so, vo, uo
