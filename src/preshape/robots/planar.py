"""Planar two-joint arms: serial 2R arms and parallelogram (five-bar) arms.

Both are described by the same five lumped dynamic parameters, which is also what the
compiled plant kernels use (:attr:`PlanarArm.kernel_params`):

* serial 2R (``coords="relative"``; q2 is the elbow angle relative to link 1)::

      M = [[J1 + J2 + 2 R cos q2,  J2 + R cos q2],
           [J2 + R cos q2,         J2          ]]
      h = R sin q2 [-(2 qd1 qd2 + qd2²), qd1²]
      g = [G1 cos q1 + G2 cos(q1 + q2),  G2 cos(q1 + q2)]
      p = l1 e(q1) + l2 e(q1 + q2)

* parallelogram / five-bar with both motors at the base (``coords="absolute"``; q2 is
  the absolute angle of the forearm, driven through the parallelogram)::

      M = [[J1, R cos(q2 - q1)], [R cos(q2 - q1), J2]]
      h = R sin(q2 - q1) [-qd2², qd1²]
      g = [G1 cos q1, G2 cos q2]
      p = l1 e(q1) + l2 e(q2)

with ``e(a) = (cos a, sin a)``. Rotor inertias add to the diagonal of M. Gravity acts
along -y of the plane (G = 0 for a horizontal arm).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from .._jit import njit
from numpy.typing import ArrayLike

from .._ahead import ahead
from ..exceptions import InputError, PathError
from .base import Friction, JointLimits, Robot, as_samples

G0 = 9.81


@dataclass(frozen=True)
class Link:
    """A planar link: length, mass, centre of mass and inertia.

    Parameters
    ----------
    l : float
        Length (proximal joint to distal joint or tool point), m.
    m : float
        Mass, kg.
    lc : float
        Distance of the centre of mass from the proximal joint along the link, m.
    I : float
        Moment of inertia about the centre of mass (axis normal to the plane), kg·m².
    """

    l: float
    m: float
    lc: float
    I: float

    @classmethod
    def uniform_bar(cls, length: float, mass: float, lc: float | None = None) -> Link:
        """A uniform slender bar: inertia ``m l²/12`` about its centre.

        Parameters
        ----------
        length : float
            Length, m.
        mass : float
            Mass, kg.
        lc : float, optional
            Distance of the centre of mass from the proximal joint, m (default
            ``length / 2``).
        """
        return cls(length, mass, length / 2 if lc is None else lc, mass * length**2 / 12)


@dataclass(frozen=True)
class ParallelogramLinks:
    """Link data of a parallelogram (five-bar) arm with both motors at the base.

    Four links: the upper arm (motor 1, angle ``q1``), the forearm (pivoted at the
    elbow, angle ``q2``, carrying the tool point at ``l2`` and extending ``l3`` behind
    the elbow), the crank (motor 2, angle ``q2 + pi``, length ``l3``) and the coupler
    (parallel to the upper arm, length ``l1``, from the crank tip to the forearm's rear
    end). ``forearm.l`` is the elbow-to-tool distance ``l2``. Lengths in m, masses in
    kg, inertias about the centre of mass in kg·m²; each
    ``lc`` is measured from the link's proximal joint along the link (the forearm's from
    the elbow toward the tool, the coupler's from the crank tip). ``payload`` is a point
    mass (kg) at the tool point; ``rotor`` the motor rotor inertias (kg·m²).

    Parameters
    ----------
    upper : Link
        Upper arm, driven by motor 1 (angle ``q1``), length ``l1``.
    forearm : Link
        Forearm, pivoted at the elbow (angle ``q2``); ``forearm.l`` is the
        elbow-to-tool distance ``l2``.
    crank : Link
        Crank, driven by motor 2 (angle ``q2 + pi``), length ``l3``.
    coupler : Link
        Coupler, parallel to the upper arm, length ``l1``.
    payload : float, optional
        Point mass at the tool point, kg (default 0).
    rotor : tuple of float, shape (2,), optional
        Rotor inertias of motors 1 and 2, kg·m² (default 0).
    """

    upper: Link
    forearm: Link
    crank: Link
    coupler: Link
    payload: float = 0.0
    rotor: tuple[float, float] = (0.0, 0.0)

    def lumped(self) -> tuple[float, float, float]:
        """``(J1, J2, R)`` of the absolute-coordinate model, kg·m².

        Kinetic energy ``T = ½ J1 qd1² + ½ J2 qd2² + R cos(q2 - q1) qd1 qd2`` with::

            J1 = I_u + m_u lc_u² + (m_f + m_p) l1² + I_c + m_c lc_c² + rotor1
            J2 = I_f + m_f lc_f² + m_p l2² + I_k + m_k lc_k² + m_c l3² + rotor2
            R  = (m_f lc_f + m_p l2) l1 - m_c lc_c l3

        (u upper arm, f forearm, k crank, c coupler, p payload, l3 = crank length).
        """
        u, f, k, c = self.upper, self.forearm, self.crank, self.coupler
        l1, l2, l3, mp = u.l, f.l, k.l, self.payload
        J1 = u.I + u.m * u.lc**2 + (f.m + mp) * l1**2 + c.I + c.m * c.lc**2 + self.rotor[0]
        J2 = (f.I + f.m * f.lc**2 + mp * l2**2 + k.I + k.m * k.lc**2 + c.m * l3**2
              + self.rotor[1])
        R = (f.m * f.lc + mp * l2) * l1 - c.m * c.lc * l3
        return J1, J2, R


class PlanarArm(Robot):
    """A planar two-joint arm (serial or parallelogram), see the module docstring.

    Parameters
    ----------
    l1, l2 : float
        Kinematic lengths to the tool point, m.
    J1, J2, R : float
        Lumped inertias and coupling, kg·m² (rotor inertias included).
    G1, G2 : float
        Gravity moments, N·m (0 for an arm in the horizontal plane).
    coords : {"relative", "absolute"}
        Serial 2R arm or parallelogram arm.
    friction : Friction, optional
    limits : JointLimits, optional
    name : str
    """

    task_dim = 2

    def __init__(self, l1: float, l2: float, J1: float, J2: float, R: float, G1: float = 0.0,
                 G2: float = 0.0, *, coords: str = "relative",
                 friction: Friction | None = None, limits: JointLimits | None = None,
                 name: str = "planar-arm") -> None:
        if coords not in ("relative", "absolute"):
            raise InputError(f"coords: expected 'relative' or 'absolute', got {coords!r}")
        for key, v in (("l1", l1), ("l2", l2), ("J1", J1), ("J2", J2)):
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"{key}: must be a positive number, got {v}")
        self.n_joints = 2
        self.l1, self.l2 = float(l1), float(l2)
        self.J1, self.J2, self.R = float(J1), float(J2), float(R)
        self.G1, self.G2 = float(G1), float(G2)
        self.coords = coords
        self.name = name
        self.friction = friction or Friction.none(2)
        self.limits = limits or JointLimits.make(2)
        # positive definiteness of M (for all q): J1*J2 > R^2 (absolute),
        # J1*J2 > R^2 for the serial arm too (det M = J1 J2 - R² cos² q2 + ...).
        if self.J1 * self.J2 <= self.R**2:
            raise InputError(f"R: coupling {R} too large for J1={J1}, J2={J2} (M not positive definite)")

    # ----------------------------------------------------------- construction
    @classmethod
    def serial(cls, link1: Link, link2: Link, *, rotor: Sequence[float] = (0.0, 0.0),
               gravity: bool = False, **kw: Any) -> PlanarArm:
        """Serial 2R arm from link data; ``rotor`` are the rotor inertias (kg·m²).

        Parameters
        ----------
        link1, link2 : Link
            The upper arm (joint 1 to joint 2) and the forearm (joint 2 to the tool point).
        rotor : tuple of float, shape (2,), optional
            Motor rotor inertias of joints 1 and 2, kg·m² (default 0).
        gravity : bool, optional
            Vertical plane with gravity 9.81 m/s² along -y (default: horizontal, none).
        **kw
            ``friction``, ``limits``, ``name``, passed to :class:`PlanarArm`.
        """
        J1 = link1.I + link1.m * link1.lc**2 + link2.m * link1.l**2 + rotor[0]
        J2 = link2.I + link2.m * link2.lc**2 + rotor[1]
        R = link2.m * link1.l * link2.lc
        g = G0 if gravity else 0.0
        G1 = g * (link1.m * link1.lc + link2.m * link1.l)
        G2 = g * link2.m * link2.lc
        # J1 here is the part that is not J2: M11 = J1 + J2 + 2R cos q2
        return cls(link1.l, link2.l, J1, J2, R, G1, G2, coords="relative", **kw)

    @property
    def kernel_params(self) -> np.ndarray:
        """``[coords_flag, J1, J2, R, G1, G2, coulomb1, coulomb2, viscous1, viscous2]``
        (coords_flag 0 = relative, 1 = absolute) for the compiled plant kernels."""
        return np.array([0.0 if self.coords == "relative" else 1.0, self.J1, self.J2, self.R,
                         self.G1, self.G2, *self.friction.coulomb, *self.friction.viscous])

    def with_friction(self, friction: Friction) -> PlanarArm:
        """The same arm with other friction.

        Parameters
        ----------
        friction : Friction
            The new joint friction.
        """
        return PlanarArm(self.l1, self.l2, self.J1, self.J2, self.R, self.G1, self.G2,
                         coords=self.coords, friction=friction, limits=self.limits, name=self.name)

    def with_limits(self, limits: JointLimits) -> PlanarArm:
        """The same arm with other limits.

        Parameters
        ----------
        limits : JointLimits
            The new joint limits.
        """
        return PlanarArm(self.l1, self.l2, self.J1, self.J2, self.R, self.G1, self.G2,
                         coords=self.coords, friction=self.friction, limits=limits, name=self.name)

    # -------------------------------------------------------------- dynamics
    def _rel(self, q):
        """Angle that enters the coupling terms."""
        return q[:, 1] if self.coords == "relative" else q[:, 1] - q[:, 0]

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        q = as_samples("q", q, 2)
        c = np.cos(self._rel(q))
        M = np.empty((q.shape[0], 2, 2))
        if self.coords == "relative":
            M[:, 0, 0] = self.J1 + self.J2 + 2 * self.R * c
            M[:, 0, 1] = M[:, 1, 0] = self.J2 + self.R * c
        else:
            M[:, 0, 0] = self.J1
            M[:, 0, 1] = M[:, 1, 0] = self.R * c
        M[:, 1, 1] = self.J2
        return M

    def gravity(self, q: ArrayLike) -> np.ndarray:
        q = as_samples("q", q, 2)
        if self.coords == "relative":
            c12 = np.cos(q[:, 0] + q[:, 1])
            return np.stack([self.G1 * np.cos(q[:, 0]) + self.G2 * c12, self.G2 * c12], axis=1)
        return np.stack([self.G1 * np.cos(q[:, 0]), self.G2 * np.cos(q[:, 1])], axis=1)

    def bias(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        q = as_samples("q", q, 2)
        qd = as_samples("qd", qd, 2)
        s = self.R * np.sin(self._rel(q))
        if self.coords == "relative":
            h = np.stack([-s * (2 * qd[:, 0] * qd[:, 1] + qd[:, 1] ** 2), s * qd[:, 0] ** 2], axis=1)
        else:
            h = np.stack([-s * qd[:, 1] ** 2, s * qd[:, 0] ** 2], axis=1)
        return h + self.gravity(q)

    def _own(self, *names) -> bool:
        """True when the named methods are this class's own (not overridden), so the
        compiled kernels below compute the same thing."""
        return all(getattr(type(self), n) is getattr(PlanarArm, n) for n in names)

    def path_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, c)`` of the path dynamics (:meth:`Robot.path_dynamics`), compiled.

        Parameters
        ----------
        q, dq, ddq : array_like, shape (n_samples, 2)
            ``q`` (rad), ``q'``, ``q''`` along the path.

        Returns
        -------
        a, b, c : ndarray, shape (n_samples, 2)
            ``M q'``, ``M q'' + h(q, q')``, ``g(q)``.
        """
        if not self._own("mass_matrix", "gravity", "bias"):
            return super().path_dynamics(q, dq, ddq)
        q = as_samples("q", q, 2)
        dq = as_samples("dq", dq, 2)
        ddq = as_samples("ddq", ddq, 2)
        return _path_dynamics_kernel(np.ascontiguousarray(q), np.ascontiguousarray(dq),
                                     np.ascontiguousarray(ddq), self.coords == "absolute",
                                     self.J1, self.J2, self.R, self.G1, self.G2)

    def has_compiled_kinematics(self) -> bool:
        """True when :meth:`path_kinematics` may be used (kinematics not overridden)."""
        return self._own("inverse_kinematics", "jacobian", "jacobian_dot_qd")

    def path_kinematics(self, p: np.ndarray, dp: np.ndarray, ddp: np.ndarray, s: np.ndarray,
                        s_ref: np.ndarray, q_ref: np.ndarray, elbow: int
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Joint path of tool-point derivatives, compiled (used by
        :class:`~preshape.paths.planar.CartesianPath`).

        Analytic inverse kinematics on branch ``elbow``, unwrapped and moved by multiples
        of 2π to the reference ``q_ref(s_ref)`` interpolated at ``s``, then
        ``q' = J^-1 p'``, ``q'' = J^-1 (p'' - J' q')``. No input validation.

        Parameters
        ----------
        p, dp, ddp : ndarray, shape (n_samples, 2)
            Tool point ``p(s)`` (m) and its derivatives ``p'``, ``p''``.
        s : ndarray, shape (n_samples,)
            Path parameters, m.
        s_ref : ndarray, shape (n_ref,)
            Path parameters of the reference solution, m.
        q_ref : ndarray, shape (n_ref, 2)
            Reference joint positions (continuous), rad.
        elbow : {1, -1}
            Elbow branch.

        Returns
        -------
        q, dq, ddq : ndarray, shape (n_samples, 2)
            ``q`` (rad), ``q'`` (rad/m), ``q''`` (rad/m²).
        ok : bool
            False when a point is out of reach (the caller then takes the validating route).
        """
        # the reference by numpy, outside the kernel: numba compiles np.interp in 1.5 s
        ref = np.stack([np.interp(s, s_ref, q_ref[:, j]) for j in range(2)], axis=1)
        return _path_kinematics_kernel(p, dp, ddp, ref, float(elbow), self.coords == "absolute",
                                       self.l1, self.l2)

    # ------------------------------------------------------------ kinematics
    def _abs(self, q):
        """Absolute link angles, shape (n, 2)."""
        if self.coords == "relative":
            return np.stack([q[:, 0], q[:, 0] + q[:, 1]], axis=1)
        return q

    def forward_kinematics(self, q: ArrayLike) -> np.ndarray:
        q = as_samples("q", q, 2)
        a = self._abs(q)
        return np.stack([self.l1 * np.cos(a[:, 0]) + self.l2 * np.cos(a[:, 1]),
                         self.l1 * np.sin(a[:, 0]) + self.l2 * np.sin(a[:, 1])], axis=1)

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        q = as_samples("q", q, 2)
        a = self._abs(q)
        J = np.empty((q.shape[0], 2, 2))
        s1, c1 = self.l1 * np.sin(a[:, 0]), self.l1 * np.cos(a[:, 0])
        s2, c2 = self.l2 * np.sin(a[:, 1]), self.l2 * np.cos(a[:, 1])
        if self.coords == "relative":
            J[:, 0, 0], J[:, 0, 1] = -s1 - s2, -s2
            J[:, 1, 0], J[:, 1, 1] = c1 + c2, c2
        else:
            J[:, 0, 0], J[:, 0, 1] = -s1, -s2
            J[:, 1, 0], J[:, 1, 1] = c1, c2
        return J

    def jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        q = as_samples("q", q, 2)
        qd = as_samples("qd", qd, 2)
        a = self._abs(q)
        w = self._abs(qd)  # absolute angular rates (the map is linear)
        return np.stack([
            -self.l1 * np.cos(a[:, 0]) * w[:, 0] ** 2 - self.l2 * np.cos(a[:, 1]) * w[:, 1] ** 2,
            -self.l1 * np.sin(a[:, 0]) * w[:, 0] ** 2 - self.l2 * np.sin(a[:, 1]) * w[:, 1] ** 2,
        ], axis=1)

    def inverse_kinematics(self, p: ArrayLike, q_ref: ArrayLike | None = None, elbow: int = 1
                           ) -> np.ndarray:
        """Analytic inverse kinematics for tool points ``p``, shape ``(n_samples, 2)``, m.

        Parameters
        ----------
        p : array_like, shape (n_samples, 2)
        q_ref : array_like, shape (2,), optional
            A configuration whose elbow branch is kept (overrides ``elbow``).
        elbow : {1, -1}
            Sign of the elbow angle ``sin(a2 - a1)`` of the branch.

        Raises
        ------
        PathError
            A point is out of reach (names the point and its index).
        """
        p = as_samples("p", p, 2)
        if q_ref is not None:
            qr = as_samples("q_ref", q_ref, 2)
            ar = self._abs(qr)[0]
            elbow = 1 if np.sin(ar[1] - ar[0]) >= 0 else -1
        r2 = np.sum(p**2, axis=1)
        c = (r2 - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        bad = np.abs(c) > 1.0
        if bad.any():
            i = int(np.argmax(bad))
            raise PathError(
                f"point ({p[i, 0]:.4g}, {p[i, 1]:.4g}) m (sample {i}) is out of reach: distance "
                f"{np.sqrt(r2[i]):.4g} m from the base, reachable range "
                f"[{abs(self.l1 - self.l2):.4g}, {self.l1 + self.l2:.4g}] m")
        rel = elbow * np.arccos(np.clip(c, -1.0, 1.0))
        a1 = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(self.l2 * np.sin(rel), self.l1 + self.l2 * np.cos(rel))
        a1 = np.unwrap(a1)
        if self.coords == "relative":
            return np.stack([a1, rel], axis=1)
        return np.stack([a1, a1 + rel], axis=1)


@ahead
@njit(cache=True)
def _path_dynamics_kernel(q, dq, ddq, absolute, J1, J2, R, G1, G2):
    """``(a, b, c)`` of :meth:`PlanarArm.path_dynamics`."""
    n = q.shape[0]
    a = np.empty((n, 2))
    b = np.empty((n, 2))
    c = np.empty((n, 2))
    for i in range(n):
        d0 = dq[i, 0]
        d1 = dq[i, 1]
        if absolute:
            rel = q[i, 1] - q[i, 0]
            cr = np.cos(rel)
            m00 = J1
            m01 = R * cr
            sr = R * np.sin(rel)
            h0 = -sr * d1 ** 2
            h1 = sr * d0 ** 2
            g0 = G1 * np.cos(q[i, 0])
            g1 = G2 * np.cos(q[i, 1])
        else:
            cr = np.cos(q[i, 1])
            m00 = J1 + J2 + 2 * R * cr
            m01 = J2 + R * cr
            sr = R * np.sin(q[i, 1])
            h0 = -sr * (2 * d0 * d1 + d1 ** 2)
            h1 = sr * d0 ** 2
            c12 = np.cos(q[i, 0] + q[i, 1])
            g0 = G1 * np.cos(q[i, 0]) + G2 * c12
            g1 = G2 * c12
        a[i, 0] = m00 * d0 + m01 * d1
        a[i, 1] = m01 * d0 + J2 * d1
        b[i, 0] = m00 * ddq[i, 0] + m01 * ddq[i, 1] + h0
        b[i, 1] = m01 * ddq[i, 0] + J2 * ddq[i, 1] + h1
        c[i, 0] = g0
        c[i, 1] = g1
    return a, b, c


@ahead
@njit(cache=True)
def _path_kinematics_kernel(p, dp, ddp, ref, elbow, absolute, l1, l2):
    """``(q, dq, ddq, ok)`` of :meth:`PlanarArm.path_kinematics`; ``ref`` (n, 2): the
    reference joint positions at the points."""
    n = p.shape[0]
    q = np.empty((n, 2))
    dq = np.empty((n, 2))
    ddq = np.empty((n, 2))
    a1 = np.empty(n)
    rel = np.empty(n)
    # cosines and sines of the absolute link angles, from the same triangle (no trig)
    ca = np.empty((n, 4))
    two_pi = 2.0 * np.pi
    for i in range(n):
        px = p[i, 0]
        py = p[i, 1]
        r2 = px ** 2 + py ** 2
        cc = (r2 - l1 ** 2 - l2 ** 2) / (2 * l1 * l2)
        if abs(cc) > 1.0:
            return q, dq, ddq, False
        cc = min(max(cc, -1.0), 1.0)
        rl = elbow * np.arccos(cc)
        sr = elbow * np.sqrt(1.0 - cc * cc)
        rel[i] = rl
        wx = l1 + l2 * cc
        wy = l2 * sr
        a1[i] = np.arctan2(py, px) - np.arctan2(wy, wx)
        ww = wx * wx + wy * wy
        c0 = (px * wx + py * wy) / ww
        s0 = (py * wx - px * wy) / ww
        ca[i, 0] = c0
        ca[i, 1] = s0
        ca[i, 2] = c0 * cc - s0 * sr
        ca[i, 3] = s0 * cc + c0 * sr
    # np.unwrap of a1
    corr = 0.0
    prev = a1[0] if n > 0 else 0.0
    for i in range(1, n):
        d = a1[i] - prev
        prev = a1[i]
        if abs(d) >= np.pi:
            dm = (d + np.pi) % two_pi - np.pi
            if dm == -np.pi and d > 0:
                dm = np.pi
            corr += dm - d
        a1[i] += corr
    for i in range(n):
        q0 = a1[i]
        q1 = rel[i] if not absolute else a1[i] + rel[i]
        # np.rint: np.round's rounding, without compiling its ndigits branch (0.4 s)
        q0 = q0 + two_pi * np.rint((ref[i, 0] - q0) / two_pi)
        q1 = q1 + two_pi * np.rint((ref[i, 1] - q1) / two_pi)
        q[i, 0] = q0
        q[i, 1] = q1
        c1 = l1 * ca[i, 0]
        s1 = l1 * ca[i, 1]
        c2 = l2 * ca[i, 2]
        s2 = l2 * ca[i, 3]
        if absolute:
            j00, j01, j10, j11 = -s1, -s2, c1, c2
        else:
            j00, j01, j10, j11 = -s1 - s2, -s2, c1 + c2, c2
        det = j00 * j11 - j01 * j10
        e0 = dp[i, 0]
        e1 = dp[i, 1]
        x0 = (j11 * e0 - j01 * e1) / det
        x1 = (j00 * e1 - j10 * e0) / det
        dq[i, 0] = x0
        dq[i, 1] = x1
        w0 = x0
        w1 = x0 + x1 if not absolute else x1
        e0 = ddp[i, 0] - (-c1 * w0 ** 2 - c2 * w1 ** 2)
        e1 = ddp[i, 1] - (-s1 * w0 ** 2 - s2 * w1 ** 2)
        ddq[i, 0] = (j11 * e0 - j01 * e1) / det
        ddq[i, 1] = (j00 * e1 - j10 * e0) / det
    return q, dq, ddq, True
