"""Rotation helpers shared by the spatial rod and the spatial PRB chain.

Conventions: quaternions q = (q0, q1, q2, q3) with scalar first; rotation matrices act on column
vectors and their columns are the body axes expressed in the base frame (R = [d1 d2 d3] for the
rod's material frame). The body angular velocity u enters as R′ = R û, i.e. q′ = ½ q ⊗ (0, u).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Material frame of the clamped end, columns d1 = +y, d2 = +z, d3 = +x (docs/guide.md, conventions).
BASE_FRAME = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: Its quaternion: 120° about (1, 1, 1)/√3.
BASE_QUATERNION = np.array([0.5, 0.5, 0.5, 0.5])


def quat_to_matrix(q):
    """Rotation matrix of a quaternion, homogeneous of degree 0 (q need not be normalised).

    Works on CasADi symbols and on NumPy arrays of shape (..., 4) (returns (..., 3, 3)).
    """
    if isinstance(q, (ca.SX, ca.MX, ca.DM)):
        w, x, y, z = q[0], q[1], q[2], q[3]
        n2 = w * w + x * x + y * y + z * z
        rows = [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]
        return ca.vertcat(*[ca.horzcat(*r) for r in rows]) / n2
    q = np.asarray(q, dtype=float)
    w, x, y, z = (q[..., i] for i in range(4))
    n2 = w * w + x * x + y * y + z * z
    R = np.stack([
        np.stack([w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z], -1),
    ], -2)
    return R / n2[..., None, None]


def quat_times_pure(q, u):
    """q ⊗ (0, u) for CasADi symbols (the kinematic equation q′ = ½ q ⊗ (0, u))."""
    w, v = q[0], q[1:4]
    return ca.vertcat(-ca.dot(v, u), w * u + ca.cross(v, u))


def skew(v):
    """The matrix v̂ with v̂ a = v × a (CasADi or NumPy 3-vector)."""
    if isinstance(v, (ca.SX, ca.MX, ca.DM)):
        return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))
    v = np.asarray(v, dtype=float)
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def vee(A):
    """The vector of a skew-symmetric part: vee(v̂) = v (CasADi 3×3 or NumPy (..., 3, 3))."""
    if isinstance(A, (ca.SX, ca.MX, ca.DM)):
        return 0.5 * ca.vertcat(A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1])
    A = np.asarray(A)
    return 0.5 * np.stack([A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0], A[..., 1, 0] - A[..., 0, 1]], -1)


def exp_so3(phi):
    """Rodrigues' formula exp(φ̂) for a CasADi 3-vector φ, smooth at φ = 0.

    sin|φ|/|φ| and (1 − cos|φ|)/|φ|² are evaluated by their Taylor series below |φ|² < 1e-8 so that
    the expression and its automatic derivatives are finite at the unloaded straight configuration.
    """
    t2 = ca.dot(phi, phi)
    t = ca.sqrt(t2 + 1e-300)
    small = t2 < 1e-8
    a = ca.if_else(small, 1 - t2 / 6 + t2 * t2 / 120, ca.sin(t) / t)
    b = ca.if_else(small, 0.5 - t2 / 24 + t2 * t2 / 720, (1 - ca.cos(t)) / (t2 + 1e-300))
    P = skew(phi)
    return ca.DM.eye(3) + a * P + b * ca.mtimes(P, P)


def principal_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors φ, |φ| ≤ π, with exp(φ̂) = R for rotation matrices (..., 3, 3) (NumPy).

    Computed through the quaternion of R (Shepperd's branch choice), which is well conditioned for
    every angle; at the angle π either of the two opposite answers may come back.
    """
    q = matrix_to_quat(np.asarray(R, dtype=float))
    q = np.where(q[..., :1] < 0, -q, q)  # scalar part >= 0: the angle lies in [0, π]
    s = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    factor = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0 / np.maximum(q[..., 0], 1e-300))
    return q[..., 1:] * factor[..., None]


def log_so3(R: np.ndarray, reference=None) -> np.ndarray:
    """Rotation vectors φ with exp(φ̂) = R for rotation matrices (..., 3, 3) (NumPy).

    Without ``reference``: the principal branch |φ| < π; the angle π itself has two opposite answers
    and is refused. With ``reference`` (..., 3): the branch nearest it (:func:`unwrap_rotation_vector`),
    any angle, π included.
    """
    phi = principal_log(R)
    if reference is not None:
        return unwrap_rotation_vector(phi, reference)
    if np.any(np.linalg.norm(phi, axis=-1) > np.pi - 1e-9):
        raise ValueError("a relative rotation reaches 180°: its rotation vector is ambiguous (use more joints)")
    return phi


def unwrap_rotation_vector(phi, reference) -> np.ndarray:
    """The rotation vector of the rotation exp(φ̂) nearest ``reference`` (both (..., 3)).

    The rotation vectors of one rotation θa (θ = |φ|, a its unit axis) are (θ + 2πk)a, k integer; the
    nearest to a reference r has θ + 2πk nearest a·r, k = round((a·r − θ)/2π). Continuing an angle
    past π along a path (a load path, or along the member) is this with r the previous value: the
    rotation vector then stays continuous, as the planar joint angle does. For θ = 0 the axis is
    taken along r.
    """
    phi, ref = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(reference, dtype=float))
    theta = np.linalg.norm(phi, axis=-1, keepdims=True)
    rnorm = np.linalg.norm(ref, axis=-1, keepdims=True)
    axis = np.where(theta > 0, phi / np.where(theta > 0, theta, 1.0),
                    ref / np.where(rnorm > 0, rnorm, 1.0))
    k = np.round((np.sum(axis * ref, axis=-1, keepdims=True) - theta) / (2 * np.pi))
    return (theta + 2 * np.pi * k) * axis


def continued_log(G: np.ndarray) -> np.ndarray:
    """The rotation vector continued along a path of rotations G (..., m, 3, 3), G_0 within π of I.

    ψ_0 = log(G_0) (principal) and ψ_j the rotation vector of G_j nearest ψ_{j−1}
    (:func:`unwrap_rotation_vector`); returns ψ_{m−1} (..., 3). Right while consecutive rotations
    differ little (the caller checks the path's steps, :func:`rotation_angle`).
    """
    G = np.asarray(G, dtype=float)
    psi = principal_log(G[..., 0, :, :])
    for j in range(1, G.shape[-3]):
        psi = unwrap_rotation_vector(principal_log(G[..., j, :, :]), psi)
    return psi


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """The angle in [0, π] of rotation matrices (..., 3, 3)."""
    return np.linalg.norm(principal_log(R), axis=-1)


def exp_np(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula exp(φ̂) for NumPy rotation vectors (..., 3) → (..., 3, 3)."""
    phi = np.asarray(phi, dtype=float)
    t2 = np.sum(phi * phi, axis=-1)[..., None, None]
    t = np.sqrt(t2)
    small = t2 < 1e-8
    a = np.where(small, 1 - t2 / 6, np.sin(t) / np.where(small, 1.0, t))
    b = np.where(small, 0.5 - t2 / 24, (1 - np.cos(t)) / np.where(small, 1.0, t2))
    P = np.zeros(phi.shape[:-1] + (3, 3))
    P[..., 0, 1], P[..., 0, 2], P[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    P[..., 1, 0], P[..., 2, 0], P[..., 2, 1] = phi[..., 2], -phi[..., 1], phi[..., 0]
    return np.eye(3) + a * P + b * P @ P


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation matrices (..., 3, 3), by the largest-pivot branch."""
    R = np.asarray(R, dtype=float)
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    cand = np.stack([
        np.stack([1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
        np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + 2 * R[..., 0, 0] - tr, R[..., 0, 1] + R[..., 1, 0],
                  R[..., 0, 2] + R[..., 2, 0]], -1),
        np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 + 2 * R[..., 1, 1] - tr,
                  R[..., 1, 2] + R[..., 2, 1]], -1),
        np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1],
                  1 + 2 * R[..., 2, 2] - tr], -1),
    ], -2)  # (..., 4 branches, 4)
    pivots = np.stack([1 + tr, 1 + 2 * R[..., 0, 0] - tr, 1 + 2 * R[..., 1, 1] - tr, 1 + 2 * R[..., 2, 2] - tr], -1)
    best = np.argmax(pivots, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vectors a to b (..., 3) → (..., 3, 3), for a·b > −1."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    if np.any(c <= -1 + 1e-12):
        raise ValueError("a segment chord points against the rod's tangent; refine the joints")
    V = np.zeros(v.shape[:-1] + (3, 3))
    V[..., 0, 1], V[..., 0, 2], V[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    V[..., 1, 0], V[..., 2, 0], V[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return np.eye(3) + V + V @ V / (1 + c)[..., None, None]
