"""The surrogate step of the search: the best log-parameters predicted inside a trust box.

Around the anchor trial of each joint the error for other parameters is predicted as
``e(K) ≈ e_a - T (z(K) - z_a)`` with ``T`` the joint's closed-loop FIR model (see
:mod:`preshape.learning.search`); :func:`propose` minimizes it in a box of half-width
``rho`` (log units) by a coarse grid then a halving pattern search down to
:data:`RESOLUTION`.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ControllerError, LimitError
from ._trials import LearningProblem

#: Finest step of the surrogate search, log units.
RESOLUTION = 0.005


def propose(prob: LearningProblem, anchor: np.ndarray, rho: np.ndarray, active: np.ndarray,
             a_idx: list[int], models) -> tuple[np.ndarray, np.ndarray]:
    """Minimize the surrogate of every active joint in its trust box. Returns (theta, gain)."""
    from scipy import signal   # lazy: ~1 s to import, not needed to plan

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
            e = e_a[:, j] - signal.lfilter(b, a, dz[:, j])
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
