"""Compiled kernels of :mod:`preshape.robots.rigid_body` (numba, plain-array arguments).

Featherstone's recursive Newton-Euler algorithm and composite rigid body algorithm
(*Rigid Body Dynamics Algorithms*, 2008, tables 5.1 and 6.2) with 3-vectors in each
joint's own frame, batched over samples; conventions in :mod:`preshape.robots.rigid_body`.
"""

from __future__ import annotations

import numpy as np
from .._ahead import ahead
from .._jit import njit

from ..rotations import rotvec_of_quaternion, shepperd_quaternion

REVOLUTE = 0
PRISMATIC = 1


@njit(cache=True)
def _ancestors(parent, joint):
    """The joints from the root to ``joint`` (its chain of ancestors, root first): an
    int64 array whose first ``nc`` entries are they, and ``nc``."""
    chain = np.empty(parent.shape[0], dtype=np.int64)
    nc = 0
    k = joint
    while k >= 0:
        chain[nc] = k
        nc += 1
        k = parent[k]
    chain[:nc] = chain[:nc][::-1].copy()
    return chain, nc


@njit(cache=True, inline="always")
def _axis_rotation(x, y, z, angle):
    """Rodrigues' rotation by ``angle`` (rad) about the unit axis ``(x, y, z)``: its nine
    entries, row by row."""
    c = np.cos(angle)
    s = np.sin(angle)
    t = 1.0 - c
    return (c + t * x * x, t * x * y - s * z, t * x * z + s * y,
            t * x * y + s * z, c + t * y * y, t * y * z - s * x,
            t * x * z - s * y, t * y * z + s * x, c + t * z * z)


@njit(cache=True)
def _joint_poses(kind, axis, rot0, trans0, q, R, p):
    """``R[i], p[i]``: pose of joint ``i``'s frame in its parent's frame at ``q`` (one sample)."""
    for i in range(kind.shape[0]):
        x = axis[i, 0]
        y = axis[i, 1]
        z = axis[i, 2]
        if kind[i] == REVOLUTE:
            e00, e01, e02, e10, e11, e12, e20, e21, e22 = _axis_rotation(x, y, z, q[i])
            for r in range(3):
                a0 = rot0[i, r, 0]
                a1 = rot0[i, r, 1]
                a2 = rot0[i, r, 2]
                R[i, r, 0] = a0 * e00 + a1 * e10 + a2 * e20
                R[i, r, 1] = a0 * e01 + a1 * e11 + a2 * e21
                R[i, r, 2] = a0 * e02 + a1 * e12 + a2 * e22
                p[i, r] = trans0[i, r]
        else:
            for r in range(3):
                R[i, r, 0] = rot0[i, r, 0]
                R[i, r, 1] = rot0[i, r, 1]
                R[i, r, 2] = rot0[i, r, 2]
                p[i, r] = trans0[i, r] + q[i] * (rot0[i, r, 0] * x + rot0[i, r, 1] * y
                                                 + rot0[i, r, 2] * z)


@njit(cache=True, inline="always")
def _motion_in_child(R, p, i, lx, ly, lz, ax, ay, az):
    """Spatial motion (l, a) at the parent's origin, parent axes -> joint ``i``'s frame."""
    px = p[i, 0]
    py = p[i, 1]
    pz = p[i, 2]
    ux = lx + ay * pz - az * py
    uy = ly + az * px - ax * pz
    uz = lz + ax * py - ay * px
    return (R[i, 0, 0] * ux + R[i, 1, 0] * uy + R[i, 2, 0] * uz,
            R[i, 0, 1] * ux + R[i, 1, 1] * uy + R[i, 2, 1] * uz,
            R[i, 0, 2] * ux + R[i, 1, 2] * uy + R[i, 2, 2] * uz,
            R[i, 0, 0] * ax + R[i, 1, 0] * ay + R[i, 2, 0] * az,
            R[i, 0, 1] * ax + R[i, 1, 1] * ay + R[i, 2, 1] * az,
            R[i, 0, 2] * ax + R[i, 1, 2] * ay + R[i, 2, 2] * az)


@njit(cache=True, inline="always")
def _force_to_parent(R, p, i, F, j):
    """Add the spatial force ``F[i]`` (joint ``i``'s frame) to ``F[j]``, in the frame of
    ``j = parent[i]``: ``f' = R f``, ``n' = R n + p x f'``."""
    fx = F[i, 0]
    fy = F[i, 1]
    fz = F[i, 2]
    nx = F[i, 3]
    ny = F[i, 4]
    nz = F[i, 5]
    gx = R[i, 0, 0] * fx + R[i, 0, 1] * fy + R[i, 0, 2] * fz
    gy = R[i, 1, 0] * fx + R[i, 1, 1] * fy + R[i, 1, 2] * fz
    gz = R[i, 2, 0] * fx + R[i, 2, 1] * fy + R[i, 2, 2] * fz
    px = p[i, 0]
    py = p[i, 1]
    pz = p[i, 2]
    F[j, 0] += gx
    F[j, 1] += gy
    F[j, 2] += gz
    F[j, 3] += R[i, 0, 0] * nx + R[i, 0, 1] * ny + R[i, 0, 2] * nz + py * gz - pz * gy
    F[j, 4] += R[i, 1, 0] * nx + R[i, 1, 1] * ny + R[i, 1, 2] * nz + pz * gx - px * gz
    F[j, 5] += R[i, 2, 0] * nx + R[i, 2, 1] * ny + R[i, 2, 2] * nz + px * gy - py * gx


@njit(cache=True, inline="always")
def _inertia_times(m, h, Io, i, lx, ly, lz, ax, ay, az):
    """Spatial inertia of link ``i`` times the motion (l, a): ``(m l - h x a, h x l + Io a)``."""
    hx = h[i, 0]
    hy = h[i, 1]
    hz = h[i, 2]
    mi = m[i]
    return (mi * lx - (hy * az - hz * ay),
            mi * ly - (hz * ax - hx * az),
            mi * lz - (hx * ay - hy * ax),
            hy * lz - hz * ly + Io[i, 0, 0] * ax + Io[i, 0, 1] * ay + Io[i, 0, 2] * az,
            hz * lx - hx * lz + Io[i, 1, 0] * ax + Io[i, 1, 1] * ay + Io[i, 1, 2] * az,
            hx * ly - hy * lx + Io[i, 2, 0] * ax + Io[i, 2, 1] * ay + Io[i, 2, 2] * az)


@njit(cache=True, inline="always")
def _joint_force(kind, axis, F, i):
    """``S_i^T F[i]``: the joint's generalized force (torque or force) of a spatial force."""
    if kind[i] == REVOLUTE:
        return axis[i, 0] * F[i, 3] + axis[i, 1] * F[i, 4] + axis[i, 2] * F[i, 5]
    return axis[i, 0] * F[i, 0] + axis[i, 1] * F[i, 1] + axis[i, 2] * F[i, 2]


@ahead
@njit(cache=True)
def rnea_kernel(parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia, armature,
                gravity, q, qd, qdd):
    """Inverse dynamics ``M(q) qdd + h(q, qd) + g(q)`` by the recursive Newton-Euler algorithm.

    Parameters
    ----------
    parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia, armature : ndarray
        The tree, :meth:`RigidBodyTree.kernel_args`.
    gravity : ndarray, shape (3,)
        World gravity, m/s² (zeros for the torque without gravity).
    q, qd, qdd : ndarray, shape (n_samples, n_joints)
        Positions (rad or m), velocities, accelerations.

    Returns
    -------
    ndarray, shape (n_samples, n_joints)
        Joint torques (N·m) or forces (N), armature included.
    """
    n, nj = q.shape
    tau = np.empty((n, nj))
    R = np.empty((nj, 3, 3))
    p = np.empty((nj, 3))
    V = np.empty((nj, 6))
    A = np.empty((nj, 6))
    F = np.empty((nj, 6))
    for s in range(n):
        _joint_poses(kind, axis, rot0, trans0, q[s], R, p)
        for i in range(nj):
            j = parent[i]
            if j < 0:
                vl0, vl1, vl2, va0, va1, va2 = _motion_in_child(R, p, i, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                al0, al1, al2, aa0, aa1, aa2 = _motion_in_child(
                    R, p, i, -gravity[0], -gravity[1], -gravity[2], 0.0, 0.0, 0.0)
            else:
                vl0, vl1, vl2, va0, va1, va2 = _motion_in_child(
                    R, p, i, V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5])
                al0, al1, al2, aa0, aa1, aa2 = _motion_in_child(
                    R, p, i, A[j, 0], A[j, 1], A[j, 2], A[j, 3], A[j, 4], A[j, 5])
            sx = axis[i, 0]
            sy = axis[i, 1]
            sz = axis[i, 2]
            w = qd[s, i]
            u = qdd[s, i]
            if kind[i] == REVOLUTE:
                # a += S qdd + v x (S qd), S = (0, axis)
                al0 += w * (vl1 * sz - vl2 * sy)
                al1 += w * (vl2 * sx - vl0 * sz)
                al2 += w * (vl0 * sy - vl1 * sx)
                aa0 += u * sx + w * (va1 * sz - va2 * sy)
                aa1 += u * sy + w * (va2 * sx - va0 * sz)
                aa2 += u * sz + w * (va0 * sy - va1 * sx)
                va0 += w * sx
                va1 += w * sy
                va2 += w * sz
            else:
                # S = (axis, 0)
                al0 += u * sx + w * (va1 * sz - va2 * sy)
                al1 += u * sy + w * (va2 * sx - va0 * sz)
                al2 += u * sz + w * (va0 * sy - va1 * sx)
                vl0 += w * sx
                vl1 += w * sy
                vl2 += w * sz
            V[i, 0] = vl0
            V[i, 1] = vl1
            V[i, 2] = vl2
            V[i, 3] = va0
            V[i, 4] = va1
            V[i, 5] = va2
            A[i, 0] = al0
            A[i, 1] = al1
            A[i, 2] = al2
            A[i, 3] = aa0
            A[i, 4] = aa1
            A[i, 5] = aa2
            # f = I a + v x* (I v)
            f0, f1, f2, n0, n1, n2 = _inertia_times(mass, first_moment, origin_inertia, i,
                                                    al0, al1, al2, aa0, aa1, aa2)
            g0, g1, g2, k0, k1, k2 = _inertia_times(mass, first_moment, origin_inertia, i,
                                                    vl0, vl1, vl2, va0, va1, va2)
            F[i, 0] = f0 + va1 * g2 - va2 * g1
            F[i, 1] = f1 + va2 * g0 - va0 * g2
            F[i, 2] = f2 + va0 * g1 - va1 * g0
            F[i, 3] = n0 + va1 * k2 - va2 * k1 + vl1 * g2 - vl2 * g1
            F[i, 4] = n1 + va2 * k0 - va0 * k2 + vl2 * g0 - vl0 * g2
            F[i, 5] = n2 + va0 * k1 - va1 * k0 + vl0 * g1 - vl1 * g0
        for i in range(nj - 1, -1, -1):
            tau[s, i] = _joint_force(kind, axis, F, i) + armature[i] * qdd[s, i]
            j = parent[i]
            if j >= 0:
                _force_to_parent(R, p, i, F, j)
    return tau


@njit(cache=True)
def gravity_kernel(parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia, armature,
                   gravity, q):
    """Gravity torques ``g(q)`` (the RNEA at ``qd = qdd = 0``, reduced to what is nonzero).

    Parameters
    ----------
    parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia, armature : ndarray
        The tree, :meth:`RigidBodyTree.kernel_args`.
    gravity : ndarray, shape (3,)
        World gravity, m/s².
    q : ndarray, shape (n_samples, n_joints)
        Positions (rad or m).

    Returns
    -------
    ndarray, shape (n_samples, n_joints)
        N·m or N.
    """
    n, nj = q.shape
    out = np.empty((n, nj))
    R = np.empty((nj, 3, 3))
    p = np.empty((nj, 3))
    A = np.empty((nj, 3))
    F = np.empty((nj, 6))
    for s in range(n):
        _joint_poses(kind, axis, rot0, trans0, q[s], R, p)
        for i in range(nj):
            j = parent[i]
            # the world's acceleration -gravity, a pure linear acceleration in every frame
            if j < 0:
                x = -gravity[0]
                y = -gravity[1]
                z = -gravity[2]
            else:
                x = A[j, 0]
                y = A[j, 1]
                z = A[j, 2]
            a0 = R[i, 0, 0] * x + R[i, 1, 0] * y + R[i, 2, 0] * z
            a1 = R[i, 0, 1] * x + R[i, 1, 1] * y + R[i, 2, 1] * z
            a2 = R[i, 0, 2] * x + R[i, 1, 2] * y + R[i, 2, 2] * z
            A[i, 0] = a0
            A[i, 1] = a1
            A[i, 2] = a2
            m = mass[i]
            hx = first_moment[i, 0]
            hy = first_moment[i, 1]
            hz = first_moment[i, 2]
            F[i, 0] = m * a0
            F[i, 1] = m * a1
            F[i, 2] = m * a2
            F[i, 3] = hy * a2 - hz * a1
            F[i, 4] = hz * a0 - hx * a2
            F[i, 5] = hx * a1 - hy * a0
        for i in range(nj - 1, -1, -1):
            out[s, i] = _joint_force(kind, axis, F, i)
            j = parent[i]
            if j >= 0:
                _force_to_parent(R, p, i, F, j)
    return out


@njit(cache=True)
def mass_matrix_kernel(parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia,
                       armature, q):
    """Joint-space mass matrix by the composite rigid body algorithm.

    Parameters
    ----------
    parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia, armature : ndarray
        The tree, :meth:`RigidBodyTree.kernel_args`.
    q : ndarray, shape (n_samples, n_joints)
        Positions (rad or m).

    Returns
    -------
    ndarray, shape (n_samples, n_joints, n_joints)
        Symmetric, armature on the diagonal; kg·m² (revolute rows and columns), kg·m, kg.
    """
    n, nj = q.shape
    out = np.zeros((n, nj, nj))
    R = np.empty((nj, 3, 3))
    p = np.empty((nj, 3))
    Mc = np.empty(nj)
    Hc = np.empty((nj, 3))
    Ic = np.empty((nj, 3, 3))
    F = np.empty((nj, 6))
    for s in range(n):
        _joint_poses(kind, axis, rot0, trans0, q[s], R, p)
        for i in range(nj):
            Mc[i] = mass[i]
            for r in range(3):
                Hc[i, r] = first_moment[i, r]
                for c in range(3):
                    Ic[i, r, c] = origin_inertia[i, r, c]
        # composite inertias, leaves first: (m, h, Io) of the subtree, moved to the parent
        for i in range(nj - 1, -1, -1):
            j = parent[i]
            if j < 0:
                continue
            m = Mc[i]
            px = p[i, 0]
            py = p[i, 1]
            pz = p[i, 2]
            h0 = R[i, 0, 0] * Hc[i, 0] + R[i, 0, 1] * Hc[i, 1] + R[i, 0, 2] * Hc[i, 2]
            h1 = R[i, 1, 0] * Hc[i, 0] + R[i, 1, 1] * Hc[i, 1] + R[i, 1, 2] * Hc[i, 2]
            h2 = R[i, 2, 0] * Hc[i, 0] + R[i, 2, 1] * Hc[i, 1] + R[i, 2, 2] * Hc[i, 2]
            Mc[j] += m
            Hc[j, 0] += h0 + m * px
            Hc[j, 1] += h1 + m * py
            Hc[j, 2] += h2 + m * pz
            # R Io R^T + m (|p|² 1 - p p^T) + 2 (p.h') 1 - p h'^T - h' p^T
            pp = px * px + py * py + pz * pz
            ph = px * h0 + py * h1 + pz * h2
            pv = (px, py, pz)
            hv = (h0, h1, h2)
            for r in range(3):
                t0 = R[i, r, 0] * Ic[i, 0, 0] + R[i, r, 1] * Ic[i, 1, 0] + R[i, r, 2] * Ic[i, 2, 0]
                t1 = R[i, r, 0] * Ic[i, 0, 1] + R[i, r, 1] * Ic[i, 1, 1] + R[i, r, 2] * Ic[i, 2, 1]
                t2 = R[i, r, 0] * Ic[i, 0, 2] + R[i, r, 1] * Ic[i, 1, 2] + R[i, r, 2] * Ic[i, 2, 2]
                for c in range(3):
                    v = t0 * R[i, c, 0] + t1 * R[i, c, 1] + t2 * R[i, c, 2]
                    v -= m * pv[r] * pv[c] + pv[r] * hv[c] + hv[r] * pv[c]
                    if r == c:
                        v += m * pp + 2.0 * ph
                    Ic[j, r, c] += v
        # columns: F = Ic_i S_i, moved up the chain of ancestors
        for i in range(nj):
            sx = axis[i, 0]
            sy = axis[i, 1]
            sz = axis[i, 2]
            if kind[i] == REVOLUTE:
                f0, f1, f2, n0, n1, n2 = _inertia_times(Mc, Hc, Ic, i, 0.0, 0.0, 0.0, sx, sy, sz)
            else:
                f0, f1, f2, n0, n1, n2 = _inertia_times(Mc, Hc, Ic, i, sx, sy, sz, 0.0, 0.0, 0.0)
            F[i, 0] = f0
            F[i, 1] = f1
            F[i, 2] = f2
            F[i, 3] = n0
            F[i, 4] = n1
            F[i, 5] = n2
            out[s, i, i] = _joint_force(kind, axis, F, i) + armature[i]
            k = i
            j = parent[k]
            while j >= 0:
                # F[j] is scratch here: overwrite it with F[k] moved to frame j
                for r in range(6):
                    F[j, r] = 0.0
                _force_to_parent(R, p, k, F, j)
                v = _joint_force(kind, axis, F, j)
                out[s, j, i] = v
                out[s, i, j] = v
                k = j
                j = parent[k]
    return out


@ahead
@njit(cache=True)
def path_coefficients_kernel(parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia,
                             armature, gravity, q, dq, ddq):
    """The coefficients of ``tau = a s'' + b s'^2 + c`` along a path ``q(s)``, in one pass.

    ``a = M(q) q'``, ``b = M(q) q'' + C(q, q') q'``, ``c = g(q)``: three Newton-Euler
    recursions (``a`` = RNEA(q, 0, q') and ``b`` = RNEA(q, q', q'') without gravity,
    ``c`` = RNEA(q, 0, 0)) sharing the joint poses and the velocity.

    Parameters
    ----------
    parent, kind, axis, rot0, trans0, mass, first_moment, origin_inertia, armature : ndarray
        The tree, :meth:`RigidBodyTree.kernel_args`.
    gravity : ndarray, shape (3,)
        World gravity, m/s².
    q, dq, ddq : ndarray, shape (n_samples, n_joints)
        ``q(s)`` (rad or m), ``q'(s)`` and ``q''(s)`` (per unit and per unit² of ``s``).

    Returns
    -------
    a, b, c : ndarray, shape (n_samples, n_joints)
        N·m per unit of ``s''``, N·m per unit of ``s'^2``, N·m (N for prismatic joints).
    """
    n, nj = q.shape
    a_out = np.empty((n, nj))
    b_out = np.empty((n, nj))
    c_out = np.empty((n, nj))
    R = np.empty((nj, 3, 3))
    p = np.empty((nj, 3))
    V = np.empty((nj, 6))
    Aa = np.empty((nj, 6))
    Ab = np.empty((nj, 6))
    Ac = np.empty((nj, 3))
    Fa = np.empty((nj, 6))
    Fb = np.empty((nj, 6))
    Fc = np.empty((nj, 6))
    for s in range(n):
        _joint_poses(kind, axis, rot0, trans0, q[s], R, p)
        for i in range(nj):
            j = parent[i]
            if j < 0:
                vl0 = vl1 = vl2 = va0 = va1 = va2 = 0.0
                xl0 = xl1 = xl2 = xa0 = xa1 = xa2 = 0.0
                al0 = al1 = al2 = aa0 = aa1 = aa2 = 0.0
                x = -gravity[0]
                y = -gravity[1]
                z = -gravity[2]
            else:
                vl0, vl1, vl2, va0, va1, va2 = _motion_in_child(
                    R, p, i, V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5])
                xl0, xl1, xl2, xa0, xa1, xa2 = _motion_in_child(
                    R, p, i, Aa[j, 0], Aa[j, 1], Aa[j, 2], Aa[j, 3], Aa[j, 4], Aa[j, 5])
                al0, al1, al2, aa0, aa1, aa2 = _motion_in_child(
                    R, p, i, Ab[j, 0], Ab[j, 1], Ab[j, 2], Ab[j, 3], Ab[j, 4], Ab[j, 5])
                x = Ac[j, 0]
                y = Ac[j, 1]
                z = Ac[j, 2]
            g0 = R[i, 0, 0] * x + R[i, 1, 0] * y + R[i, 2, 0] * z
            g1 = R[i, 0, 1] * x + R[i, 1, 1] * y + R[i, 2, 1] * z
            g2 = R[i, 0, 2] * x + R[i, 1, 2] * y + R[i, 2, 2] * z
            Ac[i, 0] = g0
            Ac[i, 1] = g1
            Ac[i, 2] = g2
            sx = axis[i, 0]
            sy = axis[i, 1]
            sz = axis[i, 2]
            w = dq[s, i]
            u = ddq[s, i]
            if kind[i] == REVOLUTE:
                xa0 += w * sx
                xa1 += w * sy
                xa2 += w * sz
                al0 += w * (vl1 * sz - vl2 * sy)
                al1 += w * (vl2 * sx - vl0 * sz)
                al2 += w * (vl0 * sy - vl1 * sx)
                aa0 += u * sx + w * (va1 * sz - va2 * sy)
                aa1 += u * sy + w * (va2 * sx - va0 * sz)
                aa2 += u * sz + w * (va0 * sy - va1 * sx)
                va0 += w * sx
                va1 += w * sy
                va2 += w * sz
            else:
                xl0 += w * sx
                xl1 += w * sy
                xl2 += w * sz
                al0 += u * sx + w * (va1 * sz - va2 * sy)
                al1 += u * sy + w * (va2 * sx - va0 * sz)
                al2 += u * sz + w * (va0 * sy - va1 * sx)
                vl0 += w * sx
                vl1 += w * sy
                vl2 += w * sz
            V[i, 0] = vl0
            V[i, 1] = vl1
            V[i, 2] = vl2
            V[i, 3] = va0
            V[i, 4] = va1
            V[i, 5] = va2
            Aa[i, 0] = xl0
            Aa[i, 1] = xl1
            Aa[i, 2] = xl2
            Aa[i, 3] = xa0
            Aa[i, 4] = xa1
            Aa[i, 5] = xa2
            Ab[i, 0] = al0
            Ab[i, 1] = al1
            Ab[i, 2] = al2
            Ab[i, 3] = aa0
            Ab[i, 4] = aa1
            Ab[i, 5] = aa2
            f0, f1, f2, n0, n1, n2 = _inertia_times(mass, first_moment, origin_inertia, i,
                                                    xl0, xl1, xl2, xa0, xa1, xa2)
            Fa[i, 0] = f0
            Fa[i, 1] = f1
            Fa[i, 2] = f2
            Fa[i, 3] = n0
            Fa[i, 4] = n1
            Fa[i, 5] = n2
            f0, f1, f2, n0, n1, n2 = _inertia_times(mass, first_moment, origin_inertia, i,
                                                    al0, al1, al2, aa0, aa1, aa2)
            e0, e1, e2, k0, k1, k2 = _inertia_times(mass, first_moment, origin_inertia, i,
                                                    vl0, vl1, vl2, va0, va1, va2)
            Fb[i, 0] = f0 + va1 * e2 - va2 * e1
            Fb[i, 1] = f1 + va2 * e0 - va0 * e2
            Fb[i, 2] = f2 + va0 * e1 - va1 * e0
            Fb[i, 3] = n0 + va1 * k2 - va2 * k1 + vl1 * e2 - vl2 * e1
            Fb[i, 4] = n1 + va2 * k0 - va0 * k2 + vl2 * e0 - vl0 * e2
            Fb[i, 5] = n2 + va0 * k1 - va1 * k0 + vl0 * e1 - vl1 * e0
            m = mass[i]
            hx = first_moment[i, 0]
            hy = first_moment[i, 1]
            hz = first_moment[i, 2]
            Fc[i, 0] = m * g0
            Fc[i, 1] = m * g1
            Fc[i, 2] = m * g2
            Fc[i, 3] = hy * g2 - hz * g1
            Fc[i, 4] = hz * g0 - hx * g2
            Fc[i, 5] = hx * g1 - hy * g0
        for i in range(nj - 1, -1, -1):
            a_out[s, i] = _joint_force(kind, axis, Fa, i) + armature[i] * dq[s, i]
            b_out[s, i] = _joint_force(kind, axis, Fb, i) + armature[i] * ddq[s, i]
            c_out[s, i] = _joint_force(kind, axis, Fc, i)
            j = parent[i]
            if j >= 0:
                _force_to_parent(R, p, i, Fa, j)
                _force_to_parent(R, p, i, Fb, j)
                _force_to_parent(R, p, i, Fc, j)
    return a_out, b_out, c_out


@ahead
@njit(cache=True)
def frame_kinematics_kernel(parent, kind, axis, rot0, trans0, joint, frame_rot, frame_trans,
                            q, qd, want_jacobian, want_acceleration):
    """World pose, Jacobian and ``J'(q, qd) qd`` of one frame fixed to a joint.

    Parameters
    ----------
    parent, kind, axis, rot0, trans0 : ndarray
        The first five arrays of :meth:`RigidBodyTree.kernel_args`.
    joint : int
        The joint the frame is fixed to (0-based; ``-1``: the world).
    frame_rot : ndarray, shape (3, 3)
        The frame's rotation relative to the joint's frame.
    frame_trans : ndarray, shape (3,)
        Its origin in the joint's frame, m.
    q, qd : ndarray, shape (n_samples, n_joints)
        Positions (rad or m) and velocities (rad/s or m/s; unused unless
        ``want_acceleration``).
    want_jacobian, want_acceleration : bool
        Compute the Jacobian; compute ``J' qd`` (else these outputs stay zero).

    Returns
    -------
    pose : ndarray, shape (n_samples, 4, 4)
        Homogeneous transform of the frame in the world (m).
    jacobian : ndarray, shape (n_samples, 6, n_joints)
        Rows: linear velocity of the frame's origin (m/s), then angular velocity (rad/s),
        world axes (Pinocchio's ``LOCAL_WORLD_ALIGNED``), per unit joint velocity.
    jdot_qd : ndarray, shape (n_samples, 6)
        Classical linear acceleration of the origin (m/s²) and angular acceleration
        (rad/s²) at ``qdd = 0``, world axes.
    """
    n, nj = q.shape
    pose = np.zeros((n, 4, 4))
    jac = np.zeros((n, 6, nj if want_jacobian else 0))
    acc = np.zeros((n, 6))
    R = np.empty((nj, 3, 3))
    p = np.empty((nj, 3))
    Rw = np.empty((nj, 3, 3))
    pw = np.empty((nj, 3))
    V = np.empty((nj, 6))
    A = np.empty((nj, 6))
    # the chain of ancestors of the frame's joint, root first
    chain, nc = _ancestors(parent, joint)
    for s in range(n):
        _joint_poses(kind, axis, rot0, trans0, q[s], R, p)
        for t in range(nc):
            i = chain[t]
            j = parent[i]
            if j < 0:
                for r in range(3):
                    pw[i, r] = p[i, r]
                    for c in range(3):
                        Rw[i, r, c] = R[i, r, c]
            else:
                for r in range(3):
                    pw[i, r] = pw[j, r] + Rw[j, r, 0] * p[i, 0] + Rw[j, r, 1] * p[i, 1] + \
                        Rw[j, r, 2] * p[i, 2]
                    for c in range(3):
                        Rw[i, r, c] = Rw[j, r, 0] * R[i, 0, c] + Rw[j, r, 1] * R[i, 1, c] + \
                            Rw[j, r, 2] * R[i, 2, c]
            if want_acceleration:
                if j < 0:
                    vl0 = vl1 = vl2 = va0 = va1 = va2 = 0.0
                    al0 = al1 = al2 = aa0 = aa1 = aa2 = 0.0
                else:
                    vl0, vl1, vl2, va0, va1, va2 = _motion_in_child(
                        R, p, i, V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5])
                    al0, al1, al2, aa0, aa1, aa2 = _motion_in_child(
                        R, p, i, A[j, 0], A[j, 1], A[j, 2], A[j, 3], A[j, 4], A[j, 5])
                w = qd[s, i]
                sx = axis[i, 0]
                sy = axis[i, 1]
                sz = axis[i, 2]
                if kind[i] == REVOLUTE:
                    al0 += w * (vl1 * sz - vl2 * sy)
                    al1 += w * (vl2 * sx - vl0 * sz)
                    al2 += w * (vl0 * sy - vl1 * sx)
                    aa0 += w * (va1 * sz - va2 * sy)
                    aa1 += w * (va2 * sx - va0 * sz)
                    aa2 += w * (va0 * sy - va1 * sx)
                    va0 += w * sx
                    va1 += w * sy
                    va2 += w * sz
                else:
                    al0 += w * (va1 * sz - va2 * sy)
                    al1 += w * (va2 * sx - va0 * sz)
                    al2 += w * (va0 * sy - va1 * sx)
                    vl0 += w * sx
                    vl1 += w * sy
                    vl2 += w * sz
                V[i, 0] = vl0
                V[i, 1] = vl1
                V[i, 2] = vl2
                V[i, 3] = va0
                V[i, 4] = va1
                V[i, 5] = va2
                A[i, 0] = al0
                A[i, 1] = al1
                A[i, 2] = al2
                A[i, 3] = aa0
                A[i, 4] = aa1
                A[i, 5] = aa2
        # the frame's pose
        fx = frame_trans[0]
        fy = frame_trans[1]
        fz = frame_trans[2]
        if joint < 0:
            for r in range(3):
                pose[s, r, 3] = fx if r == 0 else (fy if r == 1 else fz)
                for c in range(3):
                    pose[s, r, c] = frame_rot[r, c]
        else:
            for r in range(3):
                pose[s, r, 3] = pw[joint, r] + Rw[joint, r, 0] * fx + Rw[joint, r, 1] * fy + \
                    Rw[joint, r, 2] * fz
                for c in range(3):
                    pose[s, r, c] = Rw[joint, r, 0] * frame_rot[0, c] + \
                        Rw[joint, r, 1] * frame_rot[1, c] + Rw[joint, r, 2] * frame_rot[2, c]
        pose[s, 3, 3] = 1.0
        if want_jacobian:
            ox = pose[s, 0, 3]
            oy = pose[s, 1, 3]
            oz = pose[s, 2, 3]
            for t in range(nc):
                i = chain[t]
                ux = Rw[i, 0, 0] * axis[i, 0] + Rw[i, 0, 1] * axis[i, 1] + Rw[i, 0, 2] * axis[i, 2]
                uy = Rw[i, 1, 0] * axis[i, 0] + Rw[i, 1, 1] * axis[i, 1] + Rw[i, 1, 2] * axis[i, 2]
                uz = Rw[i, 2, 0] * axis[i, 0] + Rw[i, 2, 1] * axis[i, 1] + Rw[i, 2, 2] * axis[i, 2]
                if kind[i] == REVOLUTE:
                    dx = ox - pw[i, 0]
                    dy = oy - pw[i, 1]
                    dz = oz - pw[i, 2]
                    jac[s, 0, i] = uy * dz - uz * dy
                    jac[s, 1, i] = uz * dx - ux * dz
                    jac[s, 2, i] = ux * dy - uy * dx
                    jac[s, 3, i] = ux
                    jac[s, 4, i] = uy
                    jac[s, 5, i] = uz
                else:
                    jac[s, 0, i] = ux
                    jac[s, 1, i] = uy
                    jac[s, 2, i] = uz
        if want_acceleration and joint >= 0:
            i = joint
            va0 = V[i, 3]
            va1 = V[i, 4]
            va2 = V[i, 5]
            aa0 = A[i, 3]
            aa1 = A[i, 4]
            aa2 = A[i, 5]
            # motion of the frame's origin (joint axes): v + w x f, a + alpha x f
            vl0 = V[i, 0] + va1 * fz - va2 * fy
            vl1 = V[i, 1] + va2 * fx - va0 * fz
            vl2 = V[i, 2] + va0 * fy - va1 * fx
            al0 = A[i, 0] + aa1 * fz - aa2 * fy
            al1 = A[i, 1] + aa2 * fx - aa0 * fz
            al2 = A[i, 2] + aa0 * fy - aa1 * fx
            # classical acceleration: spatial + w x v
            cl0 = al0 + va1 * vl2 - va2 * vl1
            cl1 = al1 + va2 * vl0 - va0 * vl2
            cl2 = al2 + va0 * vl1 - va1 * vl0
            for r in range(3):
                acc[s, r] = Rw[i, r, 0] * cl0 + Rw[i, r, 1] * cl1 + Rw[i, r, 2] * cl2
                acc[s, 3 + r] = Rw[i, r, 0] * aa0 + Rw[i, r, 1] * aa1 + Rw[i, r, 2] * aa2
    return pose, jac, acc


@njit(cache=True, inline="always")
def _lu6(J, M, F, piv):
    """Gaussian elimination with partial pivoting of one 6 x 6 ``J`` (as LAPACK's
    ``gesv``): ``M`` gets ``U`` (upper triangle), ``piv[c]`` the row swapped into row
    ``c`` and ``F[c, r]`` the multiplier of row ``c`` taken from row ``r > c``; False when
    ``J`` is exactly singular. (The size is fixed, so the compiler unrolls the loops: a
    quarter of the inverse kinematics' time per sample less than with ``J.shape[0]``.
    Inlined, as :func:`_lu6_solve`, :func:`_chain_pass`, :func:`_rotation_log` and
    :func:`_chain_bias`, into :func:`frame_ik_kernel`, their one caller: a fifth of its time
    per sample less than with the calls, the same numbers.)"""
    for r in range(6):
        for c in range(6):
            M[r, c] = J[r, c]
    for c in range(6):
        pv = c
        big = abs(M[c, c])
        for r in range(c + 1, 6):
            a = abs(M[r, c])
            if a > big:
                big = a
                pv = r
        if big == 0.0:
            return False
        piv[c] = pv
        if pv != c:
            for cc in range(6):
                tmp = M[c, cc]
                M[c, cc] = M[pv, cc]
                M[pv, cc] = tmp
        p = M[c, c]
        for r in range(c + 1, 6):
            f = M[r, c] / p
            F[c, r] = f
            if f != 0.0:
                for cc in range(c + 1, 6):
                    M[r, cc] -= f * M[c, cc]
    return True


@njit(cache=True, inline="always")
def _lu6_solve(M, F, piv, b, x):
    """``x = J^-1 b`` from :func:`_lu6` of ``J`` (the same operations on ``b`` as the
    elimination of ``[J | b]``)."""
    for r in range(6):
        x[r] = b[r]
    for c in range(6):
        pv = piv[c]
        if pv != c:
            tmp = x[c]
            x[c] = x[pv]
            x[pv] = tmp
        for r in range(c + 1, 6):
            f = F[c, r]
            if f != 0.0:
                x[r] -= f * x[c]
    for r in range(5, -1, -1):
        acc = x[r]
        for cc in range(r + 1, 6):
            acc -= M[r, cc] * x[cc]
        x[r] = acc / M[r, r]


@njit(cache=True, inline="always")
def _rotation_log(R, P, e):
    """``e[3:6] = log(R P^T)`` (rotation vector, rad) of rotations ``R``, ``P`` (3, 3):
    Shepperd's quaternion ``(w, u)`` of ``R P^T``, then ``2 atan2(|u|, w) u / |u|`` (as
    :func:`preshape.rotations.rotvec_from_matrix`)."""
    m00 = R[0, 0] * P[0, 0] + R[0, 1] * P[0, 1] + R[0, 2] * P[0, 2]
    m01 = R[0, 0] * P[1, 0] + R[0, 1] * P[1, 1] + R[0, 2] * P[1, 2]
    m02 = R[0, 0] * P[2, 0] + R[0, 1] * P[2, 1] + R[0, 2] * P[2, 2]
    m10 = R[1, 0] * P[0, 0] + R[1, 1] * P[0, 1] + R[1, 2] * P[0, 2]
    m11 = R[1, 0] * P[1, 0] + R[1, 1] * P[1, 1] + R[1, 2] * P[1, 2]
    m12 = R[1, 0] * P[2, 0] + R[1, 1] * P[2, 1] + R[1, 2] * P[2, 2]
    m20 = R[2, 0] * P[0, 0] + R[2, 1] * P[0, 1] + R[2, 2] * P[0, 2]
    m21 = R[2, 0] * P[1, 0] + R[2, 1] * P[1, 1] + R[2, 2] * P[1, 2]
    m22 = R[2, 0] * P[2, 0] + R[2, 1] * P[2, 1] + R[2, 2] * P[2, 2]
    w, x, y, z = shepperd_quaternion(m00, m01, m02, m10, m11, m12, m20, m21, m22)
    gx, gy, gz = rotvec_of_quaternion(w, x, y, z)
    e[3] = gx
    e[4] = gy
    e[5] = gz


@njit(cache=True, inline="always")
def _column(w00, w01, w02, w10, w11, w12, w20, w21, w22, k):
    """Column ``k`` of the 3 x 3 matrix ``w``."""
    if k == 0:
        return w00, w10, w20
    if k == 1:
        return w01, w11, w21
    return w02, w12, w22


@njit(cache=True)
def _zperm_joints(kind, axis, rot0):
    """Per joint, ``(k0, k1, k2, s0, s1, s2)`` with ``rot0[:, c] = s_c e_{k_c}`` when the
    joint is revolute about its frame's z axis and ``rot0`` is a signed permutation
    (entries exactly 0 and +-1), else all -1 (:func:`_chain_pass`)."""
    nj = kind.shape[0]
    out = np.full((nj, 6), -1, dtype=np.int64)
    for i in range(nj):
        if not (kind[i] == REVOLUTE and axis[i, 0] == 0.0 and axis[i, 1] == 0.0
                and axis[i, 2] == 1.0):
            continue
        ok = True
        for c in range(3):
            k = -1
            for r in range(3):
                v = rot0[i, r, c]
                if v == 1.0 or v == -1.0:
                    if k >= 0:
                        ok = False
                    k = r
                elif v != 0.0:
                    ok = False
            if k < 0:
                ok = False
            else:
                out[i, c] = k
                out[i, 3 + c] = 1 if rot0[i, k, c] > 0.0 else -1
        if not ok:
            out[i, :] = -1
    return out


@njit(cache=True, inline="always")
def _chain_pass(kind, axis, rot0, trans0, chain, nc, joint, frame_rot, frame_trans, qs, Z, O,
                pose, jac, zperm):
    """Pose (``pose[:3]``, 4x4) and Jacobian (the chain's columns of ``jac``, 6 x n) of a
    frame at ``qs``, and the chain's world joint axes ``Z`` and origins ``O`` (nc, 3), by
    one pass down the chain ``chain[:nc]`` (root first) with the running world rotation
    and origin in scalars.

    ``zperm``: :func:`_zperm_joints` of the tree. A joint it marks (revolute about its
    frame's z axis, ``rot0`` a signed permutation, as URDF arms' joints mostly are) takes
    the world rotation ``W rot0 E`` in 15 products instead of 54: ``W rot0`` is a signed
    copy of ``W``'s columns and ``E`` a rotation in x-y, and every product left out is one
    of the general formula's by an exact zero, so the numbers are the same (up to the sign
    of a zero)."""
    w00 = 1.0
    w01 = 0.0
    w02 = 0.0
    w10 = 0.0
    w11 = 1.0
    w12 = 0.0
    w20 = 0.0
    w21 = 0.0
    w22 = 1.0
    ox = 0.0
    oy = 0.0
    oz = 0.0
    for t in range(nc):
        i = chain[t]
        # the joint's origin: the parent's point trans0 (and q along the axis, prismatic)
        tx = trans0[i, 0]
        ty = trans0[i, 1]
        tz = trans0[i, 2]
        if zperm[i, 0] >= 0:
            ox = ox + w00 * tx + w01 * ty + w02 * tz
            oy = oy + w10 * tx + w11 * ty + w12 * tz
            oz = oz + w20 * tx + w21 * ty + w22 * tz
            # a = W rot0: column k is zperm[i, 3 + k] times W's column zperm[i, k]
            a00, a10, a20 = _column(w00, w01, w02, w10, w11, w12, w20, w21, w22, zperm[i, 0])
            a01, a11, a21 = _column(w00, w01, w02, w10, w11, w12, w20, w21, w22, zperm[i, 1])
            a02, a12, a22 = _column(w00, w01, w02, w10, w11, w12, w20, w21, w22, zperm[i, 2])
            if zperm[i, 3] < 0:
                a00 = -a00
                a10 = -a10
                a20 = -a20
            if zperm[i, 4] < 0:
                a01 = -a01
                a11 = -a11
                a21 = -a21
            if zperm[i, 5] < 0:
                a02 = -a02
                a12 = -a12
                a22 = -a22
            Z[t, 0] = a02
            Z[t, 1] = a12
            Z[t, 2] = a22
            O[t, 0] = ox
            O[t, 1] = oy
            O[t, 2] = oz
            cq = np.cos(qs[i])
            sq = np.sin(qs[i])
            e22 = cq + (1.0 - cq)     # Rodrigues' entry, as _axis_rotation rounds it
            w00 = a00 * cq + a01 * sq
            w01 = a00 * -sq + a01 * cq
            w02 = a02 * e22
            w10 = a10 * cq + a11 * sq
            w11 = a10 * -sq + a11 * cq
            w12 = a12 * e22
            w20 = a20 * cq + a21 * sq
            w21 = a20 * -sq + a21 * cq
            w22 = a22 * e22
            continue
        x = axis[i, 0]
        y = axis[i, 1]
        z = axis[i, 2]
        if kind[i] == REVOLUTE:
            e00, e01, e02, e10, e11, e12, e20, e21, e22 = _axis_rotation(x, y, z, qs[i])
        else:
            e00 = 1.0
            e01 = 0.0
            e02 = 0.0
            e10 = 0.0
            e11 = 1.0
            e12 = 0.0
            e20 = 0.0
            e21 = 0.0
            e22 = 1.0
            d = qs[i]
            tx += d * (rot0[i, 0, 0] * x + rot0[i, 0, 1] * y + rot0[i, 0, 2] * z)
            ty += d * (rot0[i, 1, 0] * x + rot0[i, 1, 1] * y + rot0[i, 1, 2] * z)
            tz += d * (rot0[i, 2, 0] * x + rot0[i, 2, 1] * y + rot0[i, 2, 2] * z)
        nx = ox + w00 * tx + w01 * ty + w02 * tz
        ny = oy + w10 * tx + w11 * ty + w12 * tz
        nz = oz + w20 * tx + w21 * ty + w22 * tz
        ox = nx
        oy = ny
        oz = nz
        # world rotation of the joint's frame: W rot0 E
        a00 = w00 * rot0[i, 0, 0] + w01 * rot0[i, 1, 0] + w02 * rot0[i, 2, 0]
        a01 = w00 * rot0[i, 0, 1] + w01 * rot0[i, 1, 1] + w02 * rot0[i, 2, 1]
        a02 = w00 * rot0[i, 0, 2] + w01 * rot0[i, 1, 2] + w02 * rot0[i, 2, 2]
        a10 = w10 * rot0[i, 0, 0] + w11 * rot0[i, 1, 0] + w12 * rot0[i, 2, 0]
        a11 = w10 * rot0[i, 0, 1] + w11 * rot0[i, 1, 1] + w12 * rot0[i, 2, 1]
        a12 = w10 * rot0[i, 0, 2] + w11 * rot0[i, 1, 2] + w12 * rot0[i, 2, 2]
        a20 = w20 * rot0[i, 0, 0] + w21 * rot0[i, 1, 0] + w22 * rot0[i, 2, 0]
        a21 = w20 * rot0[i, 0, 1] + w21 * rot0[i, 1, 1] + w22 * rot0[i, 2, 1]
        a22 = w20 * rot0[i, 0, 2] + w21 * rot0[i, 1, 2] + w22 * rot0[i, 2, 2]
        # the axis in the world (E leaves its own axis unchanged)
        Z[t, 0] = a00 * x + a01 * y + a02 * z
        Z[t, 1] = a10 * x + a11 * y + a12 * z
        Z[t, 2] = a20 * x + a21 * y + a22 * z
        O[t, 0] = ox
        O[t, 1] = oy
        O[t, 2] = oz
        w00 = a00 * e00 + a01 * e10 + a02 * e20
        w01 = a00 * e01 + a01 * e11 + a02 * e21
        w02 = a00 * e02 + a01 * e12 + a02 * e22
        w10 = a10 * e00 + a11 * e10 + a12 * e20
        w11 = a10 * e01 + a11 * e11 + a12 * e21
        w12 = a10 * e02 + a11 * e12 + a12 * e22
        w20 = a20 * e00 + a21 * e10 + a22 * e20
        w21 = a20 * e01 + a21 * e11 + a22 * e21
        w22 = a20 * e02 + a21 * e12 + a22 * e22
    fx = frame_trans[0]
    fy = frame_trans[1]
    fz = frame_trans[2]
    if joint < 0:
        w00 = w11 = w22 = 1.0
        w01 = w02 = w10 = w12 = w20 = w21 = 0.0
        ox = oy = oz = 0.0
    px = ox + w00 * fx + w01 * fy + w02 * fz
    py = oy + w10 * fx + w11 * fy + w12 * fz
    pz = oz + w20 * fx + w21 * fy + w22 * fz
    pose[0, 3] = px
    pose[1, 3] = py
    pose[2, 3] = pz
    for c in range(3):
        pose[0, c] = w00 * frame_rot[0, c] + w01 * frame_rot[1, c] + w02 * frame_rot[2, c]
        pose[1, c] = w10 * frame_rot[0, c] + w11 * frame_rot[1, c] + w12 * frame_rot[2, c]
        pose[2, c] = w20 * frame_rot[0, c] + w21 * frame_rot[1, c] + w22 * frame_rot[2, c]
    for t in range(nc):
        i = chain[t]
        ux = Z[t, 0]
        uy = Z[t, 1]
        uz = Z[t, 2]
        if kind[i] == REVOLUTE:
            dx = px - O[t, 0]
            dy = py - O[t, 1]
            dz = pz - O[t, 2]
            jac[0, i] = uy * dz - uz * dy
            jac[1, i] = uz * dx - ux * dz
            jac[2, i] = ux * dy - uy * dx
            jac[3, i] = ux
            jac[4, i] = uy
            jac[5, i] = uz
        else:
            jac[0, i] = ux
            jac[1, i] = uy
            jac[2, i] = uz
            jac[3, i] = 0.0
            jac[4, i] = 0.0
            jac[5, i] = 0.0


@njit(cache=True, inline="always")
def _chain_bias(kind, chain, nc, Z, O, pose, jac, qd, acc):
    """``acc = J'(q, qd) qd`` (classical acceleration of the frame's origin, then angular
    acceleration, world axes) from the world axes ``Z``, origins ``O``, pose and Jacobian
    of :func:`_chain_pass`: ``sum_k (dJ_k/dt) qd_k``, where the axis of joint ``k`` turns
    with the body it sits on, ``dz_k/dt = omega_k x z_k``, and its origin moves with
    ``v(o_k)``, both from the joints before it."""
    n = qd.shape[0]
    vx = 0.0
    vy = 0.0
    vz = 0.0
    for k in range(n):
        vx += jac[0, k] * qd[k]
        vy += jac[1, k] * qd[k]
        vz += jac[2, k] * qd[k]
    px = pose[0, 3]
    py = pose[1, 3]
    pz = pose[2, 3]
    gx = gy = gz = 0.0      # angular velocity of the body before joint k
    cx = cy = cz = 0.0      # sum over revolute joints m < k of qd_m z_m x o_m
    sx = sy = sz = 0.0      # sum over prismatic joints m < k of qd_m z_m
    for r in range(6):
        acc[r] = 0.0
    for t in range(nc):
        i = chain[t]
        w = qd[i]
        zx = Z[t, 0]
        zy = Z[t, 1]
        zz = Z[t, 2]
        ex = O[t, 0]
        ey = O[t, 1]
        ez = O[t, 2]
        # dz/dt = omega x z
        dzx = gy * zz - gz * zy
        dzy = gz * zx - gx * zz
        dzz = gx * zy - gy * zx
        if kind[i] == REVOLUTE:
            # velocity of the joint's origin: omega x o - C + S
            ux = gy * ez - gz * ey - cx + sx
            uy = gz * ex - gx * ez - cy + sy
            uz = gx * ey - gy * ex - cz + sz
            dx = px - ex
            dy = py - ey
            dz = pz - ez
            rx = vx - ux
            ry = vy - uy
            rz = vz - uz
            acc[0] += w * (dzy * dz - dzz * dy + zy * rz - zz * ry)
            acc[1] += w * (dzz * dx - dzx * dz + zz * rx - zx * rz)
            acc[2] += w * (dzx * dy - dzy * dx + zx * ry - zy * rx)
            acc[3] += w * dzx
            acc[4] += w * dzy
            acc[5] += w * dzz
            gx += w * zx
            gy += w * zy
            gz += w * zz
            cx += w * (zy * ez - zz * ey)
            cy += w * (zz * ex - zx * ez)
            cz += w * (zx * ey - zy * ex)
        else:
            acc[0] += w * dzx
            acc[1] += w * dzy
            acc[2] += w * dzz
            sx += w * zx
            sy += w * zy
            sz += w * zz


@ahead
@njit(cache=True)
def frame_ik_kernel(parent, kind, axis, rot0, trans0, joint, frame_rot, frame_trans, q_start,
                    p_target, R_target, v, dv, min_steps, max_iter, tol, max_step):
    """Newton on a frame's pose error and the exact path rates, per sample (six joints).

    For each sample: from ``q_start``, Newton steps ``J^-1 e`` (each scaled down to at
    most ``max_step`` in max-norm) on the pose error ``e = [p - p(q); log(R R(q)^T)]``
    (world axes), at least ``min_steps`` of them, then until ``max|e| <= tol`` or
    ``max_iter`` steps; then ``q' = J^-1 v`` and ``q'' = J^-1 (v' - J'(q, q') q')``.

    Parameters
    ----------
    parent ... frame_trans :
        As :func:`frame_kinematics_kernel`.
    q_start : ndarray, shape (n_samples, 6)
        Newton starts, rad.
    p_target, R_target : ndarray, shapes (n_samples, 3), (n_samples, 3, 3)
        Target poses (m, rotation matrices).
    v, dv : ndarray, shape (n_samples, 6)
        The target twist per unit path length and its derivative.
    min_steps, max_iter : int
    tol, max_step : float

    Returns
    -------
    q, dq, ddq : ndarray, shape (n_samples, 6)
    res : ndarray, shape (n_samples,)
        The pose error (max-norm) at ``q``.
    singular : int
        The first sample whose Jacobian was exactly singular (nothing after it is
        computed), else -1.
    """
    n, nj = q_start.shape
    q = q_start.copy()
    dq = np.zeros((n, nj))
    ddq = np.zeros((n, nj))
    res = np.full(n, np.inf)
    Z = np.empty((nj, 3))
    O = np.empty((nj, 3))
    pose = np.zeros((4, 4))
    jac = np.zeros((6, nj))
    acc = np.zeros(6)
    e = np.empty(6)
    x = np.empty(6)
    M = np.empty((6, 6))
    F = np.zeros((6, 6))
    piv = np.zeros(6, dtype=np.int64)
    chain, nc = _ancestors(parent, joint)
    zperm = _zperm_joints(kind, axis, rot0)
    for s in range(n):
        qs = q[s]
        for it in range(max_iter + 1):
            _chain_pass(kind, axis, rot0, trans0, chain, nc, joint, frame_rot, frame_trans, qs,
                        Z, O, pose, jac, zperm)
            for r in range(3):
                e[r] = p_target[s, r] - pose[r, 3]
            _rotation_log(R_target[s], pose, e)
            big = 0.0
            for r in range(6):
                big = max(big, abs(e[r]))
            res[s] = big
            if (big <= tol and it >= min_steps) or it == max_iter:
                break
            if not _lu6(jac, M, F, piv):
                return q, dq, ddq, res, s
            _lu6_solve(M, F, piv, e, x)
            big = 0.0
            for r in range(nj):
                big = max(big, abs(x[r]))
            f = min(1.0, max_step / max(big, 1e-300))
            for r in range(nj):
                qs[r] += x[r] * f
        if not _lu6(jac, M, F, piv):     # both rates with the Jacobian at q
            return q, dq, ddq, res, s
        _lu6_solve(M, F, piv, v[s], dq[s])
        _chain_bias(kind, chain, nc, Z, O, pose, jac, dq[s], acc)
        for r in range(6):
            e[r] = dv[s, r] - acc[r]
        _lu6_solve(M, F, piv, e, ddq[s])
    return q, dq, ddq, res, -1


# ============================================================ the class
