"""The frame part of the spatial rod's a-posteriori resolution check: rotation per interval and frame gap.

The tip-position gap of :meth:`prbcas.spatial.collocation.RodCollocation.resolution_gap` cannot see a
rotation about the tangent: a pretwisted straight rod (u0 = (0, 0, u3)) keeps d3 = +x, so its tip does
not move whatever the twist, while the collocation's frame may be off by far more than the tolerance
(u3 = 5 1/mm on 16 intervals of degree 5: 0.016 rad). This check looks at the frame, interval by interval:

* the **rotation per interval** θ_k = ∫ |u| ds over interval k, with the solution's own curvature
  u = K⁻¹ Rᵀ m + u0 (m the internal moment), is at most :attr:`prbcas.Mesh.MAX_TURN_PER_DEGREE`·d, the
  bound the mesh's a-priori check (:meth:`prbcas.Mesh.check_member`) applies to the unloaded rotation;
* the **frame gap**: each interval's rotation R_k⁻¹ R_{k+1} is re-integrated from the interval's start
  frame with the same curvature u(s) (from the collocation polynomials) by the fourth-order Magnus
  method on :data:`SUBSTEPS` substeps with exact exponentials (exact for a constant u, so a uniform
  twist is integrated exactly), and compared with the collocation's end frame. The angles are summed
  over the intervals: to first order a bound of the tip frame's error, in rad, compared with the
  same ``resolution_tol`` as the tip-position gap over S.

Magnus step (body rate, R′ = R û): Ω = h/2 (u₁ + u₂) + (√3/12) h² (u₁ × u₂) at the two Gauss points
u₁, u₂ of a substep of length h, R ← R exp(Ω̂) (Iserles & Nørsett, BIT 1999, Eq. (3.5) for Y′ = Y A).
"""

from __future__ import annotations

import math

import numpy as np

from .collocation import lagrange_basis

#: Magnus substeps per mesh interval (a power of 2: their product is formed pairwise).
SUBSTEPS = 8


def cross_last(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b along the last axis (np.cross without its axis handling, which dominates on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _quat_mult(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products p ⊗ q of quaternions (..., 4), scalar first."""
    w0, x0, y0, z0 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    w1, x1, y1, z1 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1, w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                     w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1, w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1], axis=-1)


def _quat_exp(omega: np.ndarray) -> np.ndarray:
    """The unit quaternion of the rotation vector Ω (..., 3)."""
    angle = np.linalg.norm(omega, axis=-1, keepdims=True)
    half = 0.5 * angle
    sinc = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([np.cos(half), sinc * omega], axis=-1)


class FrameCheck:
    """The operators of the frame check of one collocation (module notes).

    Parameters
    ----------
    rod : Rod
    knots : ndarray (K + 1,)
        The interval ends.
    nodes : ndarray (d + 1,)
        0 and the Gauss points on [0, 1] (the interval's state columns).
    """

    def __init__(self, rod, knots, nodes):
        t0 = (np.arange(SUBSTEPS)[:, None] + (np.array([-1.0, 1.0]) / np.sqrt(3.0) + 1.0)[None, :] / 2.0)
        self.t = (t0 / SUBSTEPS).ravel()  # 2 points per substep, in [0, 1]
        self.basis = lagrange_basis(nodes, self.t)  # (2·SUBSTEPS, d + 1)
        self.widths = np.diff(knots)
        s = knots[:-1, None] + self.widths[:, None] * self.t[None, :]  # (K, 2·SUBSTEPS)
        self.stiffness = rod.stiffness(s.ravel()).reshape(*s.shape, 3)
        self.u0 = rod.curvature(s.ravel()).reshape(*s.shape, 3)
        self.arcs = s

    def at_points(self, columns: np.ndarray) -> np.ndarray:
        """States at the substeps' Gauss points from the interval columns (N, K, d + 1, n) → (N, K, G, n)."""
        return np.einsum("gr,nkrx->nkgx", self.basis, columns)

    def measure(self, columns: np.ndarray, ends: np.ndarray, moments: np.ndarray, quats: np.ndarray):
        """(rotation per interval (N, K), frame gap (N,)) of solutions given by their interval columns,
        end states (N, K, n), the internal moment (N, K, G, 3) and the quaternions (N, K, G, 4) at the points."""
        q = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
        w, r = q[..., :1], q[..., 1:]
        rm = cross_last(r, moments)
        body = moments - 2.0 * w * rm + 2.0 * cross_last(r, rm)  # Rᵀ m for the unit quaternion (w, r)
        u = body / self.stiffness + self.u0
        h = (self.widths / SUBSTEPS)[None, :, None]
        u1, u2 = u[:, :, 0::2], u[:, :, 1::2]
        turn = (0.5 * h * (np.linalg.norm(u1, axis=-1) + np.linalg.norm(u2, axis=-1))).sum(axis=2)
        omega = 0.5 * h[..., None] * (u1 + u2) + (np.sqrt(3.0) / 12.0) * h[..., None] ** 2 * cross_last(u1, u2)
        steps = _quat_exp(omega)
        q = columns[:, :, 0, 0:4] / np.linalg.norm(columns[:, :, 0, 0:4], axis=-1, keepdims=True)
        while steps.shape[2] > 1:  # the ordered product s_0 ⊗ s_1 ⊗ … pairwise (SUBSTEPS a power of 2)
            steps = _quat_mult(steps[:, :, 0::2], steps[:, :, 1::2])
        q = _quat_mult(q, steps[:, :, 0])
        end = ends[..., 0:4] / np.linalg.norm(ends[..., 0:4], axis=-1, keepdims=True)
        rel = _quat_mult(q * np.array([1.0, -1.0, -1.0, -1.0]), end)
        angle = 2.0 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))
        return turn, angle.sum(axis=1)


def predicted_frame_error(intervals: int, degree: int, turn: float) -> float:
    """The frame error of K intervals of degree d each turning by ``turn`` rad (the error model of
    :func:`intervals_for_frame`)."""
    d = degree
    c = math.factorial(d) ** 2 / (math.factorial(2 * d) * math.factorial(2 * d + 1))
    return intervals * c * (0.5 * turn) ** (2 * d + 1)


def intervals_for_frame(total_turn: float, degree: int, target: float) -> int:
    """Intervals of degree d whose frame error is about ``target`` rad for a rotation Θ spread evenly.

    Error model: Gauss collocation of degree d is the (d, d) Padé approximant of the exponential, whose
    error for the half-angle z of one interval is (d!)² / ((2d)! (2d + 1)!) z^(2d+1); over K intervals
    of z = Θ/(2K) the errors add up: K·c·(Θ/2K)^(2d+1) <= target."""
    d = degree
    c = math.factorial(d) ** 2 / (math.factorial(2 * d) * math.factorial(2 * d + 1))
    half = 0.5 * total_turn
    return max(1, int(math.ceil((c * half ** (2 * d + 1) / target) ** (1.0 / (2 * d)))))


def advice(intervals: int, degree: int, turn: np.ndarray, gap: float, tol: float, total_turn: float,
           max_turn_per_degree: float, suggested_turn_per_degree: float) -> str:
    """The message of a solution whose frame the mesh does not resolve, with the intervals to use:
    enough that the rotation per interval is within the suggested range, and that the frame error
    (by :func:`intervals_for_frame` and by the measured gap, which falls as K^(−2d) while it is small)
    is a tenth of the tolerance."""
    need_turn = int(np.ceil(total_turn / (suggested_turn_per_degree * degree))) if np.isfinite(total_turn) else 0
    need_model = intervals_for_frame(total_turn, degree, 0.1 * tol) if np.isfinite(total_turn) else 0
    need_gap = int(np.ceil(intervals * (gap / (0.1 * tol)) ** (1.0 / (2 * degree)))) if tol < gap < 0.1 else 0
    need = max(need_turn, need_model, need_gap, intervals + 1)
    worst = float(np.max(turn))
    return (f"mesh too coarse: the frame turns by up to {worst:.3g} rad within one interval (at most "
            f"{max_turn_per_degree * degree:g} for degree {degree}) and moves by {gap:.2g} rad between the "
            f"collocation and a finer integration (tolerance {tol:g} rad); refine the mesh: use at least {need} "
            f"intervals (Mesh(intervals={need}, degree={degree}) / [mesh] intervals = {need})")
