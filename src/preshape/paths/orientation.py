"""Tool orientation along a path: fixed, or geodesic slerp between key orientations.

An :class:`Orientation` gives the tool's rotation ``R(s)`` (tool frame to world) at path
parameters ``s`` (m, the tool point's arc length for a
:class:`~preshape.paths.tool.ToolPath`), with its exact derivatives: the angular velocity
``omega(s)`` (world frame, rad/m; ``dR/ds = [omega]x R``) and the angular acceleration
``alpha(s) = d omega / ds`` (rad/m²).

:class:`SlerpOrientation` scheme
--------------------------------
Between neighbouring keys ``R_k`` at ``s_k`` and ``R_{k+1}`` at ``s_{k+1}`` the rotation
follows the geodesic (slerp) ``R(s) = R_k exp(sigma(tau) phi_k)``,
``phi_k = log(R_k^T R_{k+1})``, ``tau = (s - s_k) / (s_{k+1} - s_k)``, reparameterized by
the quintic ``sigma(tau) = 10 tau³ - 15 tau⁴ + 6 tau⁵`` (``sigma' = sigma'' = 0`` at both
ends). So, with ``Δ = s_{k+1} - s_k`` and the world-frame axis ``w_k = R_k phi_k``::

    omega(s) = w_k sigma'(tau) / Δ,     alpha(s) = w_k sigma''(tau) / Δ²

exact (no finite differences). The profile is C2 at the keys: the tool comes to rest in
rotation at each key (``omega = alpha = 0`` there) and the third derivative jumps, so the
path's ``q''`` stays continuous and no ``breaks`` entry is needed. The price: within a
segment the rotation rate peaks at ``15/8`` of its mean ``|phi_k| / Δ`` (mid-segment).
Before the first key and after the last the orientation is held.

With ``timing="linear"`` (two keys only) ``sigma(tau) = tau``: the rotation turns at the
constant rate ``|phi| / Δ`` about a fixed axis (an industrial controller's "linear"
orientation interpolation); ``omega`` then jumps at the two keys (:attr:`Orientation.kinks`),
which must be the ends of a :class:`~preshape.paths.tool.ToolPath`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InputError
from ..rotations import as_rotation, as_rotations, matrix_from_rotvec, rotvec_from_matrix

__all__ = ["FixedOrientation", "Orientation", "SlerpOrientation"]

#: Largest geodesic angle between neighbouring keys, rad (at ``pi`` the geodesic is not unique).
MAX_KEY_ANGLE = np.pi - 1e-6


def _as_s(s) -> np.ndarray:
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if s.ndim != 1:
        raise InputError(f"s: expected shape (n_samples,), got {s.shape}")
    if not np.isfinite(s).all():
        raise InputError(f"s: value {s[~np.isfinite(s)][0]} is not finite")
    return s


class Orientation(ABC):
    """A tool orientation profile ``R(s)`` with exact derivatives."""

    @property
    def breaks(self) -> np.ndarray:
        """Path parameters where ``alpha`` jumps, shape (n_breaks,), m. Default: none."""
        return np.empty(0)

    @property
    def kinks(self) -> np.ndarray:
        """Path parameters where ``omega`` jumps, shape (n_kinks,), m. Default: none."""
        return np.empty(0)

    @abstractmethod
    def derivatives(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, omega, alpha)`` at path parameters ``s``.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters, m.

        Returns
        -------
        R : ndarray, shape (n_samples, 3, 3)
            Tool-to-world rotations.
        omega : ndarray, shape (n_samples, 3)
            World-frame angular velocity per unit path length ``dR/ds = [omega]x R``, rad/m.
        alpha : ndarray, shape (n_samples, 3)
            ``d omega / ds``, rad/m².
        """

    def _derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`derivatives` at path parameters already checked (1-D, finite): the
        route of :class:`~preshape.paths.tool.ToolPath`, which checks them once."""
        return self.derivatives(s)

    def rotations(self, s: ArrayLike) -> np.ndarray:
        """Rotations ``R(s)``, shape ``(n_samples, 3, 3)``.

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters, m.
        """
        return self.derivatives(s)[0]


class FixedOrientation(Orientation):
    """A constant tool orientation.

    Parameters
    ----------
    rotation : array_like, shape (3, 3) or (4,)
        Rotation matrix (tool to world) or unit quaternion ``(w, x, y, z)``.
    """

    def __init__(self, rotation: ArrayLike) -> None:
        self.rotation = as_rotation("FixedOrientation rotation", rotation)

    def derivatives(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, omega, alpha)``: the rotation and zeros (see :meth:`Orientation.derivatives`).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters, m.
        """
        return self._derivatives(_as_s(s))

    def _derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = np.zeros((s.size, 3))
        return np.broadcast_to(self.rotation, (s.size, 3, 3)).copy(), z, z.copy()


class SlerpOrientation(Orientation):
    """Key orientations at path parameters, joined by geodesics (module docstring).

    Parameters
    ----------
    s_keys : array_like, shape (n_keys,)
        Path parameters of the keys, m, strictly increasing (n_keys >= 1).
    rotations : array_like, shape (n_keys, 3, 3) or (n_keys, 4)
        Key rotation matrices (tool to world) or unit quaternions ``(w, x, y, z)``.
    timing : {"quintic", "linear"}, optional
        ``sigma(tau)`` of each segment (module docstring); ``"linear"`` needs exactly two
        keys. Default ``"quintic"``.

    Raises
    ------
    InputError
        Bad shapes, ``s_keys`` not increasing, or two neighbouring keys half a turn apart
        (more than :data:`MAX_KEY_ANGLE`: the geodesic is not unique; add a key between).
    """

    def __init__(self, s_keys: ArrayLike, rotations: ArrayLike, timing: str = "quintic") -> None:
        if timing not in ("quintic", "linear"):
            raise InputError(f"SlerpOrientation timing: expected 'quintic' or 'linear', got {timing!r}")
        self.timing = timing
        s_keys = np.atleast_1d(np.asarray(s_keys, dtype=float))
        R = as_rotations("SlerpOrientation rotations", rotations)
        if s_keys.ndim != 1 or s_keys.size != R.shape[0] or s_keys.size < 1:
            raise InputError(f"SlerpOrientation s_keys: expected one path parameter per key "
                             f"({R.shape[0]}), got shape {s_keys.shape}")
        if not np.isfinite(s_keys).all() or np.any(np.diff(s_keys) <= 0):
            raise InputError(f"SlerpOrientation s_keys: must be finite and strictly increasing, "
                             f"got {s_keys.tolist()}")
        if timing == "linear" and s_keys.size != 2:
            raise InputError(f"SlerpOrientation timing: 'linear' needs exactly two keys (the "
                             f"angular velocity would jump at the others), got {s_keys.size}")
        self.s_keys, self.key_rotations = s_keys, R
        phi = rotvec_from_matrix(np.swapaxes(R[:-1], 1, 2) @ R[1:])      # (n_keys - 1, 3)
        ang = np.linalg.norm(phi, axis=1)
        if np.any(ang > MAX_KEY_ANGLE):
            k = int(np.argmax(ang > MAX_KEY_ANGLE))
            raise InputError(f"SlerpOrientation rotations: keys {k + 1} and {k + 2} are "
                             f"{np.degrees(ang[k]):.6g} degrees apart, the geodesic is not unique "
                             "near half a turn: add a key between them")
        self._phi = phi
        #: world-frame rotation vector of each segment, ``R_k phi_k``, rad
        self._w = np.einsum("kij,kj->ki", R[:-1], phi)
        #: geodesic angle of each segment, rad
        self.key_angles = ang

    @property
    def kinks(self) -> np.ndarray:
        """The keys for ``timing="linear"`` (``omega`` jumps there), else none; m."""
        return self.s_keys.copy() if self.timing == "linear" else np.empty(0)

    def derivatives(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, omega, alpha)`` at ``s`` (see :meth:`Orientation.derivatives`).

        Parameters
        ----------
        s : array_like, shape (n_samples,)
            Path parameters, m.
        """
        s = _as_s(s)
        sk, R = self.s_keys, self.key_rotations
        if sk.size == 1:
            z = np.zeros((s.size, 3))
            return np.broadcast_to(R[0], (s.size, 3, 3)).copy(), z, z.copy()
        k = np.clip(np.searchsorted(sk, s, side="right") - 1, 0, sk.size - 2)
        d = sk[k + 1] - sk[k]
        t = np.clip((s - sk[k]) / d, 0.0, 1.0)
        if self.timing == "linear":
            sig = t
            dsig = ((s >= sk[0]) & (s <= sk[-1])).astype(float)
            ddsig = np.zeros_like(t)
        else:
            t2 = t * t
            sig = t2 * t * (10.0 + t * (-15.0 + 6.0 * t))
            dsig = 30.0 * t2 * (1.0 - t) ** 2
            ddsig = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
        Rs = R[k] @ matrix_from_rotvec(sig[:, None] * self._phi[k])
        w = self._w[k]
        return Rs, w * (dsig / d)[:, None], w * (ddsig / (d * d))[:, None]
