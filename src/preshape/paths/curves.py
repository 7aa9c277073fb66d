"""Workspace curves (planar or 3-D) parameterized by arc length, and the arc-length table.

A :class:`Curve` is a tool-point curve ``p(s)`` for ``s`` in ``[0, length]``, the arc
length (m), with exact derivatives ``p'(s)`` (unit tangent) and ``p''(s)`` (curvature
vector), in the plane (``dim == 2``) or in space (``dim == 3``): :class:`Line`,
:class:`Arc` (planar, by centre, radius and angles), :class:`ThreePointArc` (the circular
arc through three points, 2-D or 3-D), :class:`Polyline` (segments joined by tangent
circular blends), :class:`Spline` (C2 cubic spline, reparameterized by arc length).
:mod:`preshape.paths` maps a planar curve to joint space
(:class:`~preshape.paths.CartesianPath`) and re-exports these names, so
``from preshape.paths import Spline`` keeps working; :class:`~preshape.paths.tool.ToolPath`
maps a 3-D curve and a tool orientation to the joints of a six- or seven-joint arm.

The arc length of a parametric curve and its inverse (used by :class:`Spline` and by
:class:`~preshape.paths.JointSpline`) are tabulated by ``ArcLengthTable``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from .._jit import njit
from numpy.typing import ArrayLike

from .._ahead import ahead
from ..exceptions import InputError

if TYPE_CHECKING:
    from ._cubic import Pieces

__all__ = ["Arc", "Curve", "Line", "Polyline", "Spline", "ThreePointArc"]

#: Tolerance (relative to the length) for ``s`` slightly outside ``[0, length]``.
_S_TOL = 1e-9

# 8-point Gauss-Legendre rule on [0, 1]
_GX, _GW = np.polynomial.legendre.leggauss(8)
_GX = 0.5 * (_GX + 1.0)
_GW = 0.5 * _GW
_GX4, _GW4 = np.polynomial.legendre.leggauss(4)
_GX4 = 0.5 * (_GX4 + 1.0)
_GW4 = 0.5 * _GW4
#: Largest error (relative to the length) of the first guess of the arc-length inverse.
_HERMITE_TOL = 1e-9


# ------------------------------------------------------------------- helpers
def check_points(name: str, points: ArrayLike | Sequence[ArrayLike], dim: int | None = None,
                 min_points: int = 2, dims: tuple[int, ...] | None = None) -> np.ndarray:
    """Points as float64, checked: shape, finiteness, no two consecutive points coinciding.

    Parameters
    ----------
    name : str
        What the points are, named in errors (e.g. ``"Spline points"``).
    points : array_like, shape (n_points, n_dims)
        The points (m, or rad for joint waypoints).
    dim : int, optional
        Required ``n_dims``.
    min_points : int, optional
        Fewest points.
    dims : tuple of int, optional
        Allowed ``n_dims`` when ``dim`` is not given (e.g. ``(2, 3)``).

    Returns
    -------
    ndarray, shape (n_points, n_dims)

    Raises
    ------
    InputError
        A wrong shape, a non-finite point, or coinciding neighbours (named by number).
    """
    try:
        pts = np.asarray(points, dtype=float)
    except ValueError:      # ragged: points of different dimensions
        raise InputError(f"{name}: the points must all have the same dimension") from None
    bad_dim = (dim is not None and pts.shape[-1] != dim) or \
        (dims is not None and pts.shape[-1] not in dims)
    if pts.ndim != 2 or pts.shape[0] < min_points or bad_dim:
        d = dim if dim is not None else (" or ".join(map(str, dims)) if dims else "n_dims")
        want = f"(n >= {min_points}, {d})"
        raise InputError(f"{name}: expected shape {want}, got {pts.shape}")
    if not np.isfinite(pts).all():
        i = int(np.argwhere(~np.isfinite(pts))[0, 0])
        raise InputError(f"{name}: point {i + 1} is not finite: {pts[i].tolist()}")
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(gaps <= 1e-12):
        i = int(np.argmax(gaps <= 1e-12))
        raise InputError(f"{name}: points {i + 1} and {i + 2} coincide at {pts[i].tolist()}")
    return pts


def as_path_parameters(s: ArrayLike, length: float) -> np.ndarray:
    """Validate path parameters: 1-D, finite, within ``[0, length]`` (clipped within tolerance).

    Parameters
    ----------
    s : array_like, shape (n_samples,)
        Path parameters (a scalar is one sample).
    length : float
        Upper end of the path parameter.

    Returns
    -------
    ndarray, shape (n_samples,)
        ``s`` clipped to ``[0, length]`` (values within ``1e-9 length`` outside are accepted).

    Raises
    ------
    InputError
        Not 1-D, not finite, or outside the path by more than the tolerance.
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if s.ndim != 1:
        raise InputError(f"s: expected shape (n_samples,), got {s.shape}")
    if not s.size:
        return s.copy()
    lo, hi = float(s.min()), float(s.max())   # a NaN or inf makes one of them non-finite
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"s: value {s[~np.isfinite(s)][0]} is not finite")
    tol = _S_TOL * max(length, 1.0)
    if lo < -tol or hi > length + tol:
        bad = s[(s < -tol) | (s > length + tol)][0]
        raise InputError(f"s: value {bad:.9g} is outside the path [0, {length:.9g}]")
    return np.minimum(np.maximum(s, 0.0), length)   # np.clip, without its overhead


class ArcLengthTable:
    """Arc length ``s(u)`` of a parametric curve ``c(u)`` and its inverse ``u(s)``.

    ``speed(u)`` returns ``|c'(u)|``. The table holds ``s`` at ``n_sub`` sub-intervals of
    every knot interval, each integrated by 8-point Gauss-Legendre quadrature; between
    table entries ``s(u)`` is integrated again by the same rule.

    Inverse ``u(s)``, vectorized over all ``s`` at once (no per-point loop): a dense table
    (every table interval split in :attr:`n_dense` parts, so no dense interval crosses a
    knot and ``u(s)`` is smooth on each) holds ``u`` and its exact derivative
    ``du/ds = 1 / speed(u)``; a cubic Hermite interpolant of it is the first guess, checked
    at construction against the converged inverse at the middle of every dense interval
    (the table is refined until that error is below :data:`_HERMITE_TOL` times the
    length). One Newton step on ``s(u) - s`` (the integral from the dense node by 8-point
    Gauss) follows; from that start its error ``~ e² |speed'| / speed`` is below rounding.
    A second step is taken only for points whose residual is not yet at rounding level.

    Parameters
    ----------
    speed : callable
        ``speed(u)`` -> ``|c'(u)|``, vectorized over ``u`` of shape (n,).
    knots : ndarray, shape (n_knots,)
        Increasing curve parameters where ``c`` may be non-smooth (spline knots).
    n_sub : int, optional
        Table entries per knot interval.
    deriv : preshape.paths._cubic.Pieces, optional
        ``c'(u)`` as a piecewise polynomial on the knots (faster polish).
    """

    def __init__(self, speed: Callable[[np.ndarray], np.ndarray], knots: np.ndarray,
                 n_sub: int = 16, deriv: Pieces | None = None) -> None:
        self.speed = speed
        # with the derivative c'(u) as a piecewise polynomial on the knots (highest power
        # first, as scipy's PPoly), the polish evaluates |c'| directly on the known knot
        # interval
        self._dc = None if deriv is None else (np.asarray(deriv.x, float),
                                               np.asarray(deriv.c, float))
        self._n_sub = n_sub
        edges = [np.linspace(knots[i], knots[i + 1], n_sub + 1)[:-1] for i in range(knots.size - 1)]
        self.u = np.append(np.concatenate(edges), knots[-1])
        self.s = np.concatenate([[0.0], np.cumsum(self._integral(self.u[:-1], self.u[1:]))])
        self.length = float(self.s[-1])
        self._rtol = 1e-14 * max(self.length, 1.0)
        m = 4
        while True:
            self._build_dense(m)
            # Hermite error at the middle of every dense interval against the converged
            # inverse (safeguarded Newton from the linear guess)
            mid = 0.5 * (self._sd[:-1] + self._sd[1:])
            k = np.arange(mid.size)
            err = np.abs(self._hermite(mid, k) - self._newton(mid, k, None))
            if err.max() <= _HERMITE_TOL * max(self.length, 1.0) or m >= 256:
                break
            m *= 2
        self.n_dense = m

    def _build_dense(self, m: int) -> None:
        frac = np.arange(m) / m
        lo, hi = self.u[:-1], self.u[1:]
        ud = np.append((lo[:, None] + (hi - lo)[:, None] * frac[None, :]).ravel(), self.u[-1])
        self._ud = ud
        self._sd = self.s_of_u(ud)
        self._sd[-1] = self.length
        self._dd = 1.0 / self.speed(ud)  # du/ds at the dense nodes
        # knot interval of every dense interval (no dense interval crosses a knot)
        self._iv = np.arange(ud.size - 1) // (m * self._n_sub)

    def _speed_on(self, u: np.ndarray, iv: np.ndarray) -> np.ndarray:
        """``|c'(u)|`` with ``u`` (any shape) on knot intervals ``iv`` (broadcast)."""
        if self._dc is None:
            return self.speed(u.ravel()).reshape(u.shape)
        x, c = self._dc
        t = u - x[iv]
        out = np.zeros(())
        for d in range(c.shape[2]):
            v = c[0, iv, d]
            for p in range(1, c.shape[0]):
                v = v * t + c[p, iv, d]
            out = out + v * v
        return np.sqrt(out)

    def _integral_on(self, a: np.ndarray, b: np.ndarray, iv: np.ndarray) -> np.ndarray:
        """``s(b) - s(a)`` for ``a, b`` in one knot interval ``iv``: 4-point Gauss-Legendre
        (exact to rounding on a dense interval: its error is ``O(h^8)`` of the speed's
        eighth derivative)."""
        h = b - a
        uu = a[:, None] + h[:, None] * _GX4[None, :]
        return h * (self._speed_on(uu, iv[:, None]) @ _GW4)

    def _integral(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        h = b - a
        uu = a[:, None] + h[:, None] * _GX[None, :]
        return h * (self.speed(uu.ravel()).reshape(uu.shape) @ _GW)

    def s_of_u(self, u: np.ndarray) -> np.ndarray:
        """Arc length ``s(u)``.

        Parameters
        ----------
        u : ndarray, shape (n,)
            Curve parameters within the knots.
        """
        k = np.clip(np.searchsorted(self.u, u, side="right") - 1, 0, self.u.size - 2)
        return self.s[k] + self._integral(self.u[k], u)

    def _hermite(self, s: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Cubic Hermite interpolant of ``u(s)`` on dense interval ``k``."""
        s0, s1 = self._sd[k], self._sd[k + 1]
        h = s1 - s0
        t = (s - s0) / h
        u0, u1 = self._ud[k], self._ud[k + 1]
        m0, m1 = self._dd[k] * h, self._dd[k + 1] * h
        t2 = t * t
        t3 = t2 * t
        return (u0 * (2 * t3 - 3 * t2 + 1) + m0 * (t3 - 2 * t2 + t)
                + u1 * (3 * t2 - 2 * t3) + m1 * (t3 - t2))

    def _newton(self, s: np.ndarray, k: np.ndarray, u: np.ndarray | None,
                max_iter: int = 30) -> np.ndarray:
        """Newton on ``s(u) = s`` inside dense interval ``k`` (vectorized, safeguarded).

        From ``u`` (default: the linear guess), until the residual is at rounding level.
        """
        lo, hi = self._ud[k], self._ud[k + 1]
        base = self._sd[k]
        if u is None:
            u = lo + (s - base) / (self._sd[k + 1] - base) * (hi - lo)
        u = np.clip(u, lo, hi)
        todo = np.arange(s.size)
        for _ in range(max_iter):
            uu = u[todo]
            r = base[todo] + self._integral(lo[todo], uu) - s[todo]
            u[todo] = np.clip(uu - r / self.speed(uu), lo[todo], hi[todo])
            todo = todo[np.abs(r) > self._rtol]
            if todo.size == 0:
                break
        return u

    def u_of_s(self, s: np.ndarray) -> np.ndarray:
        """Curve parameter ``u(s)``.

        Parameters
        ----------
        s : ndarray, shape (n,)
            Arc lengths in ``[0, length]``.
        """
        return self.u_and_interval(s)[0]

    def u_and_interval(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``u(s)`` and the index of the knot interval of each (right-continuous).

        Parameters
        ----------
        s : ndarray, shape (n,)
            Arc lengths in ``[0, length]``.
        """
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(self._sd, s, side="right") - 1, 0, self._sd.size - 2)
        return self._polish(s, k, self._hermite(s, k)), self._iv[k]

    def _polish(self, s: np.ndarray, k: np.ndarray, u: np.ndarray) -> np.ndarray:
        lo, hi = self._ud[k], self._ud[k + 1]
        iv = self._iv[k]
        r = self._sd[k] + self._integral_on(lo, u, iv) - s
        u = np.clip(u - r / self._speed_on(u, iv), lo, hi)
        # the Hermite start is within _HERMITE_TOL: one step reaches rounding level; a
        # point whose residual was not tiny gets the full iteration
        bad = np.abs(r) > _HERMITE_TOL * max(self.length, 1.0)
        if bad.any():
            u[bad] = self._newton(s[bad], k[bad], u[bad])
        return u


# ------------------------------------------------------------ workspace curves
class Curve(ABC):
    """A workspace curve ``p(s)`` parameterized by its arc length ``s`` (m).

    Attributes
    ----------
    length : float
        Total arc length, m.
    dim : int
        Dimension of the points: 2 (planar) or 3.
    """

    length: float
    dim: int = 2

    @property
    def knots(self) -> np.ndarray:
        """Interior arc lengths where ``d³p/ds³`` may jump (spline knots), shape
        (n_knots,), m. Default: none."""
        return np.empty(0)

    @abstractmethod
    def _derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Derivatives at validated ``s``."""

    def derivatives(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, dp, ddp)`` at arc lengths ``s``.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Arc length along the curve, m, in ``[0, length]``.

        Returns
        -------
        p : ndarray, shape (n_samples, dim)
            Points, m.
        dp : ndarray, shape (n_samples, dim)
            Unit tangents ``dp/ds`` (dimensionless).
        ddp : ndarray, shape (n_samples, dim)
            Curvature vectors ``d²p/ds²``, 1/m.
        """
        return self._derivatives(as_path_parameters(s, self.length))

    def points(self, s: ArrayLike) -> np.ndarray:
        """Points ``p(s)``, shape ``(n_samples, dim)``, m.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Arc length along the curve, m, in ``[0, length]``.
        """
        return self.derivatives(s)[0]


class Line(Curve):
    """Straight segment from ``p0`` to ``p1``.

    Parameters
    ----------
    p0, p1 : array_like, shape (2,) or (3,)
        End points, m (both of the same dimension).
    """

    def __init__(self, p0: ArrayLike, p1: ArrayLike) -> None:
        pts = check_points("Line points", [p0, p1], dims=(2, 3))
        self.dim = pts.shape[1]
        self.p0, self.p1 = pts
        d = self.p1 - self.p0
        self.length = float(np.linalg.norm(d))
        self.tangent = d / self.length

    def _derivatives(self, s):
        p = self.p0 + s[:, None] * self.tangent
        return p, np.broadcast_to(self.tangent, p.shape).copy(), np.zeros_like(p)


class Arc(Curve):
    """Circular arc ``center + radius (cos a, sin a)`` for ``a`` from ``angle0`` to ``angle1``.

    The arc runs counter-clockwise if ``angle1 > angle0``, clockwise otherwise.

    Parameters
    ----------
    center : array_like, shape (2,)
        Centre, m.
    radius : float
        Radius, m, > 0.
    angle0, angle1 : float
        Start and end angles, rad (``angle1 != angle0``).
    """

    def __init__(self, center: ArrayLike, radius: float, angle0: float, angle1: float) -> None:
        self.center = check_points("Arc center", [center], dim=2, min_points=1)[0]
        if not (np.isfinite(radius) and radius > 0):
            raise InputError(f"Arc radius: must be a positive number of metres, got {radius}")
        if not (np.isfinite(angle0) and np.isfinite(angle1)) or angle0 == angle1:
            raise InputError(f"Arc angles: need finite angle0 != angle1, got {angle0}, {angle1}")
        self.radius, self.angle0, self.angle1 = float(radius), float(angle0), float(angle1)
        self.sense = 1.0 if angle1 > angle0 else -1.0
        self.length = self.radius * abs(angle1 - angle0)

    def _derivatives(self, s):
        a = self.angle0 + self.sense * s / self.radius
        e = np.stack([np.cos(a), np.sin(a)], axis=1)
        n = np.stack([-np.sin(a), np.cos(a)], axis=1)
        return self.center + self.radius * e, self.sense * n, -e / self.radius


class _CircleArc(Curve):
    """Circular arc ``center + radius (cos a e1 + sin a e2)``, ``a = s / radius`` from 0 to
    ``angle``, in the plane of the orthonormal ``e1``, ``e2`` (2-D or 3-D)."""

    def __init__(self, center, radius: float, e1, e2, angle: float):
        self.center = np.asarray(center, dtype=float)
        self.e1, self.e2 = np.asarray(e1, dtype=float), np.asarray(e2, dtype=float)
        self.dim = self.center.size
        self.radius, self.angle = float(radius), float(angle)
        self.length = self.radius * self.angle

    def _derivatives(self, s):
        a = (s / self.radius)[:, None]
        c, sn = np.cos(a), np.sin(a)
        e = c * self.e1 + sn * self.e2
        return self.center + self.radius * e, c * self.e2 - sn * self.e1, -e / self.radius


class ThreePointArc(_CircleArc):
    """The circular arc from ``p0`` through ``p1`` to ``p2`` (2-D or 3-D).

    The circle is the circumcircle of the three points; the arc runs from ``p0`` to
    ``p2`` the way that passes ``p1`` (so it may be longer than a half circle).

    Parameters
    ----------
    p0, p1, p2 : array_like, shape (2,) or (3,)
        Start point, a point on the way, end point, m (all of the same dimension).

    Attributes
    ----------
    center : ndarray, shape (dim,)
        Centre of the circle, m.
    radius : float
        Radius, m.
    angle : float
        Angle swept, rad, in ``(0, 2 pi)``.
    normal : ndarray, shape (3,)
        Unit normal of the arc's plane, the arc turning counter-clockwise about it (for a
        planar arc ``(0, 0, 1)`` or ``(0, 0, -1)``).

    Raises
    ------
    InputError
        Two points coincide or the three are (nearly) collinear.
    """

    def __init__(self, p0: ArrayLike, p1: ArrayLike, p2: ArrayLike) -> None:
        pts = check_points("ThreePointArc points", [p0, p1, p2], dims=(2, 3), min_points=3)
        if np.linalg.norm(pts[2] - pts[0]) <= 1e-12:
            raise InputError(f"ThreePointArc points: points 1 and 3 coincide at "
                             f"{pts[0].tolist()} (a full circle is not an arc)")
        a, b = pts[1] - pts[0], pts[2] - pts[0]
        aa, bb, ab = a @ a, b @ b, a @ b
        gram = aa * bb - ab * ab          # |a x b|²
        if gram <= 1e-18 * aa * bb:
            raise InputError(f"ThreePointArc points: {pts.tolist()} are collinear, no circle "
                             "passes through them")
        # centre p0 + x a + y b with (c - p0)·a = |a|²/2, (c - p0)·b = |b|²/2
        x = bb * (aa - ab) / (2 * gram)
        y = aa * (bb - ab) / (2 * gram)
        center = pts[0] + x * a + y * b
        r = float(np.linalg.norm(pts[0] - center))
        e1 = (pts[0] - center) / r
        if pts.shape[1] == 3:
            n = np.cross(a, b)
            n /= np.linalg.norm(n)
            e2 = np.cross(n, e1)
        else:
            turn = 1.0 if a[0] * b[1] - a[1] * b[0] > 0 else -1.0
            n = np.array([0.0, 0.0, turn])
            e2 = turn * np.array([-e1[1], e1[0]])
        # the points p0, p1, p2 turn counter-clockwise about n: the arc from p0 along e2
        # meets p1 before p2
        d2 = pts[2] - center
        angle = float(np.arctan2(d2 @ e2, d2 @ e1)) % (2 * np.pi)
        self.normal = n
        super().__init__(center, r, e1, e2, angle)


class _Composite(Curve):
    """Curves joined end to end (arc lengths add)."""

    def __init__(self, pieces: list[Curve]):
        self.pieces = pieces
        self.dim = pieces[0].dim
        self.breaks = np.concatenate([[0.0], np.cumsum([c.length for c in pieces])])
        self.length = float(self.breaks[-1])

    def _derivatives(self, s):
        k = np.clip(np.searchsorted(self.breaks, s, side="right") - 1, 0, len(self.pieces) - 1)
        out = [np.empty((s.size, self.dim)) for _ in range(3)]
        for i in np.unique(k):
            m = k == i
            piece = self.pieces[i]
            local = np.clip(s[m] - self.breaks[i], 0.0, piece.length)
            for o, v in zip(out, piece._derivatives(local), strict=True):
                o[m] = v
        return tuple(out)


class Polyline(_Composite):
    """Straight segments through ``points``, corners rounded by tangent circular blends.

    At each interior corner a circular arc of radius ``blend_radius`` tangent to both
    segments replaces the corner, in the plane of the two segments (the curve is C1;
    curvature jumps at blend ends: :attr:`breaks`).

    Parameters
    ----------
    points : array_like, shape (n_points, 2) or (n_points, 3)
        Corner points, m (the curve passes through the first and last only).
    blend_radius : float
        Blend radius, m, > 0 (needed when there is a corner).

    Attributes
    ----------
    breaks : ndarray, shape (n_pieces + 1,)
        Arc lengths of the ends of the pieces (segments and blends), ``0`` and
        :attr:`length` included, m: the curvature jumps at the interior ones.

    Raises
    ------
    InputError
        The blends of two neighbouring corners overlap, or ``blend_radius`` is not positive.
    """

    def __init__(self, points: ArrayLike, blend_radius: float) -> None:
        pts = check_points("Polyline points", points, dims=(2, 3))
        d = np.diff(pts, axis=0)
        seg = np.linalg.norm(d, axis=1)
        u = d / seg[:, None]
        r = float(blend_radius)
        trim = np.zeros(pts.shape[0])       # tangent distance cut at each corner
        arcs: list[Curve | None] = [None] * pts.shape[0]
        for i in range(1, pts.shape[0] - 1):
            a, b = u[i - 1], u[i]
            if pts.shape[1] == 2:
                cross = a[0] * b[1] - a[1] * b[0]
            else:
                inward = b - (a @ b) * a          # towards the inside of the turn
                cross = float(np.linalg.norm(inward))
            phi = np.arctan2(abs(cross), float(a @ b))   # turn angle
            if phi < 1e-12:
                continue
            if not (np.isfinite(r) and r > 0):
                raise InputError(
                    f"Polyline blend_radius: must be > 0 m at a corner, got {blend_radius}")
            if phi > np.pi - 1e-9:
                raise InputError(
                    f"Polyline points: the path reverses at point {i + 1} {pts[i].tolist()}")
            trim[i] = r * np.tan(phi / 2)
            t1 = pts[i] - trim[i] * a
            if pts.shape[1] == 2:
                turn = 1.0 if cross > 0 else -1.0
                center = t1 + turn * r * np.array([-a[1], a[0]])
                a0 = np.arctan2(t1[1] - center[1], t1[0] - center[0])
                arcs[i] = Arc(center, r, a0, a0 + turn * phi)
            else:
                n = inward / cross
                arcs[i] = _CircleArc(t1 + r * n, r, -n, a, phi)
        pieces: list[Curve] = []
        for i in range(pts.shape[0] - 1):
            if trim[i] + trim[i + 1] > seg[i] * (1 + 1e-12):
                raise InputError(
                    f"Polyline blend_radius: {r:g} m is too large, the blends at points {i + 1} "
                    f"and {i + 2} overlap on a segment of {seg[i]:.4g} m")
            arc = arcs[i]
            if arc is not None:
                pieces.append(arc)
            if seg[i] - trim[i] - trim[i + 1] > 1e-12:
                pieces.append(Line(pts[i] + trim[i] * u[i], pts[i + 1] - trim[i + 1] * u[i]))
        self.corner_points = pts
        self.blend_radius = r
        super().__init__(pieces)


class Spline(Curve):
    """C2 cubic spline through ``points``, reparameterized by arc length.

    The spline is the cubic spline ``c(u)`` of ``scipy.interpolate.CubicSpline`` in the
    chord-length parameter ``u`` with natural end conditions (so the ends have zero
    curvature), computed by :func:`preshape.paths._cubic.natural_cubic`. The arc
    length ``s(u)`` is tabulated by Gauss quadrature and inverted by Newton's method; the
    derivatives with respect to ``s`` follow exactly from the chain rule,
    ``p' = c_u / |c_u|`` and ``p'' = (c_uu - (c_uu·t) t) / |c_u|²``.

    Parameters
    ----------
    points : array_like, shape (n_points, 2) or (n_points, 3)
        Points to pass through, m (n_points >= 2).
    """

    def __init__(self, points: ArrayLike) -> None:
        from ._cubic import natural_cubic

        pts = check_points("Spline points", points, dims=(2, 3))
        self.dim = pts.shape[1]
        knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        self.knot_points = pts
        self._cs = natural_cubic(knots, pts)
        d1 = self._cs.derivative(1)
        self._table = ArcLengthTable(lambda u: np.linalg.norm(d1(u), axis=-1), knots, deriv=d1)
        self.length = self._table.length
        #: arc length of each knot point, m, shape (n_points,)
        self.knot_s = self._table.s_of_u(knots)

    @property
    def knots(self) -> np.ndarray:
        """The interior knot points' arc lengths (``knot_s[1:-1]``), m."""
        return self.knot_s[1:-1].copy()

    def _derivatives(self, s):
        tb = self._table
        if tb._dc is not None:
            # compiled: arc-length inverse (Hermite guess + one Newton step) and Horner
            s = np.ascontiguousarray(s, dtype=float)
            p, t, ddp, bad = _spline_kernel(s, tb._sd, tb._ud, tb._dd, tb._iv, tb._dc[0],
                                            tb._dc[1], self._cs.x, self._cs.c, _GX4, _GW4,
                                            _HERMITE_TOL * max(tb.length, 1.0))
            if not bad.any():
                return p, t, ddp
        return self._derivatives_np(s)

    def _derivatives_np(self, s):
        u, iv = self._table.u_and_interval(s)
        # the cubic pieces of c(u) on their (known) knot intervals, by Horner
        c = self._cs.c[:, iv]
        w = (u - self._cs.x[iv])[:, None]
        p = ((c[0] * w + c[1]) * w + c[2]) * w + c[3]
        cu = (3.0 * c[0] * w + 2.0 * c[1]) * w + c[2]
        cuu = 6.0 * c[0] * w + 2.0 * c[1]
        sq = cu[:, 0] ** 2
        for d in range(1, self.dim):
            sq = sq + cu[:, d] ** 2
        sp = np.sqrt(sq)[:, None]
        t = cu / sp
        dot = cuu[:, :1] * t[:, :1]
        for d in range(1, self.dim):
            dot = dot + cuu[:, d:d + 1] * t[:, d:d + 1]
        ddp = (cuu - dot * t) / sp**2
        return p, t, ddp


@njit(cache=True, inline="always")
def interval(x, v):
    """Index ``i`` of the interval ``[x[i], x[i+1])`` of the sorted breakpoints ``x`` holding
    ``v`` (right-continuous; clipped to the first and last interval)."""
    lo = 0
    hi = x.size
    while lo < hi:
        mid = (lo + hi) // 2
        if x[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo - 1, 0), x.size - 2)


@ahead
@njit(cache=True)
def _spline_kernel(s, sd, ud, dd, ivd, dx, dc, cx, cc, gx, gw, tol):
    """:meth:`Spline._derivatives` for a planar or 3-D spline, compiled: ``u(s)`` by the
    Hermite guess of ``ArcLengthTable`` and one Newton step (4-point Gauss), then ``p``,
    the unit tangent and the curvature vector by Horner. ``bad[k]``: the Newton residual
    of point ``k`` was above ``tol`` (the caller then takes the full iteration)."""
    n = s.size
    nd = cc.shape[2]
    p = np.empty((n, nd))
    tt = np.empty((n, nd))
    ddp = np.empty((n, nd))
    cu = np.empty(nd)
    cv = np.empty(nd)
    bad = np.zeros(n, dtype=np.bool_)
    nq = dc.shape[0]
    for m in range(n):
        sv = s[m]
        k = interval(sd, sv)  # dense interval
        s0 = sd[k]
        h = sd[k + 1] - s0
        w = (sv - s0) / h
        w2 = w * w
        w3 = w2 * w
        u0 = ud[k]
        u1 = ud[k + 1]
        u = (u0 * (2 * w3 - 3 * w2 + 1) + dd[k] * h * (w3 - 2 * w2 + w)
             + u1 * (3 * w2 - 2 * w3) + dd[k + 1] * h * (w3 - w2))
        iv = ivd[k]
        x0 = dx[iv]
        # one Newton step on s(u) = s from the Hermite guess
        hu = u - u0
        acc = 0.0
        for g in range(gx.size):
            tq = u0 + hu * gx[g] - x0
            sq = 0.0
            for d in range(nd):
                v = dc[0, iv, d]
                for q in range(1, nq):
                    v = v * tq + dc[q, iv, d]
                sq += v * v
            acc += np.sqrt(sq) * gw[g]
        r = s0 + hu * acc - sv
        tq = u - x0
        sq = 0.0
        for d in range(nd):
            v = dc[0, iv, d]
            for q in range(1, nq):
                v = v * tq + dc[q, iv, d]
            sq += v * v
        u = min(max(u - r / np.sqrt(sq), u0), u1)
        if abs(r) > tol:
            bad[m] = True
        # the cubic piece of c(u) on its knot interval
        wv = u - cx[iv]
        for d in range(nd):
            c0 = cc[0, iv, d]
            c1 = cc[1, iv, d]
            c2 = cc[2, iv, d]
            c3 = cc[3, iv, d]
            p[m, d] = ((c0 * wv + c1) * wv + c2) * wv + c3
            cu[d] = (3.0 * c0 * wv + 2.0 * c1) * wv + c2
            cv[d] = 6.0 * c0 * wv + 2.0 * c1
        # (sums in the order of the planar formulas: bit-for-bit the same in 2-D)
        sq = cu[0] * cu[0]
        for d in range(1, nd):
            sq += cu[d] * cu[d]
        sp = np.sqrt(sq)
        for d in range(nd):
            tt[m, d] = cu[d] / sp
        dot = cv[0] * tt[m, 0]
        for d in range(1, nd):
            dot += cv[d] * tt[m, d]
        sp2 = sp * sp
        for d in range(nd):
            ddp[m, d] = (cv[d] - dot * tt[m, d]) / sp2
    return p, tt, ddp, bad
