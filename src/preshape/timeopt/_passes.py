"""One solve of the reachability problem: velocity limit curve, backward pass, forward pass.

:func:`plain_solve` is the coarse pass (constant path acceleration per segment, no
margin); :func:`margin_solve` one fine solve with given in-segment margins, returning the
solution with its own in-segment bound.
"""

from __future__ import annotations

import numpy as np

from ._margins import stretch_margins
from ._problem import TOL
from ._reachability import backward_kernel, forward_kernel, mvc_kernel
from ._segments import segment_accels, speed_dips

#: The coarse solution touches the velocity limit curve above this share of its ``x``.
TOUCH = 0.995


def cold_backward(a, b, v, U, L, S, azero, cst, xcap, x_end, H, tol):
    """:func:`~preshape.timeopt._reachability.backward_kernel` of a first solve (nothing
    to reuse): ``(lo, hi, fail, n_bisect, nb, GS, MS)``."""
    N = H.size
    return backward_kernel(a, b, v, U, L, S, azero, cst, xcap, x_end, H, tol,
                           np.ones(N, dtype=np.bool_), np.zeros(N + 1), np.zeros(N + 1),
                           np.zeros(N, dtype=np.int64), np.empty((0, 0, 5)),
                           np.zeros(0, dtype=np.int64))


def cold_forward(a, b, v, U, L, S, azero, cst, lo, hi, x_start, H, tol, GS, MS):
    """:func:`~preshape.timeopt._reachability.forward_kernel` of a first solve:
    ``(x, fail)``."""
    N = H.size
    return forward_kernel(a, b, v, U, L, S, azero, cst, lo, hi, x_start, H, tol, GS, MS,
                          np.ones(N, dtype=np.bool_), lo, hi, np.zeros(N + 1))


def plain_solve(p, s, S, x0, x_end):
    """One solve without margins (the coarse pass); ``x = sd²`` or None if it fails.

    Sets ``p.touch``: the points where the solution is at the velocity limit curve.
    """
    H = np.diff(s)
    args = (p.a, p.b, p.v, p.U0, p.L0, S)
    mvc = mvc_kernel(*args, p.vcap, p.azero, TOL)
    if (mvc < 0).any():
        return None
    cap = np.minimum(mvc, p.vcap)
    # constant path acceleration per segment: a smooth estimate (for the grid design and
    # the first margin of the fine solve)
    cst = np.ones(H.size, dtype=np.bool_)
    lo, hi, fail, _, _, GS, MS = cold_backward(*args, p.azero, cst, cap, min(x_end, cap[-1]),
                                               H, TOL)
    if fail >= 0 or not (lo[0] - 1e-12 <= x0 <= hi[0] + 1e-12):
        return None
    x, fail = cold_forward(*args, p.azero, cst, lo, hi, min(max(x0, lo[0]), hi[0]), H, TOL,
                           GS, MS)
    if fail >= 0:
        return None
    p.touch = x >= TOUCH * cap  # where the solution rides the velocity limit curve
    return x


def margin_solve(a, b, c, v, U0, L0, S, vcap, azero, cst, H, margin, x0, x_end, brk=None,
                 dev=None):
    """One solve with the given margin: ``(x, u0, u1, bound, n_bisect)``, or None."""
    U = U0 - margin
    L = L0 + margin
    mvc = mvc_kernel(a, b, v, U, L, S, vcap, azero, TOL)
    if (mvc < 0).any():
        return None
    xcap = np.minimum(mvc, vcap)
    N = H.size
    if x_end > xcap[N] * (1 + 1e-9):
        return None
    lo, hi, fail, nbis, _, GS, MS = cold_backward(a, b, v, U, L, S, azero, cst, xcap,
                                                  min(x_end, xcap[N]), H, TOL)
    if fail >= 0 or not (lo[0] * (1 - 1e-9) - 1e-12 <= x0 <= hi[0] * (1 + 1e-9) + 1e-12):
        return None
    x, fail = cold_forward(a, b, v, U, L, S, azero, cst, lo, hi, min(max(x0, lo[0]), hi[0]),
                           H, TOL, GS, MS)
    if fail >= 0:
        return None
    u0, u1 = segment_accels(a, b, v, U, L, azero, cst, x, H)
    if speed_dips(x, u0, u1, H).any():
        return None
    bound = stretch_margins(x, u0, u1, xcap, H, a, b, c, v, U0, L0, azero, 1.0, False, brk,
                            dev) + 1e-12 * S
    return x, u0, u1, bound, nbis
