"""Solutions of the collocation evaluated at any arc lengths: shapes and tip poses (NumPy).

:class:`ShapeEvaluation` is part of :class:`prbcas.planar.collocation.Collocation`: x(s), y(s) of a
solution are the same d-point Gauss sums as the discrete energy's tip (Eq. 5's continuum counterpart
x′ = cos θ, y′ = sin θ), over the whole intervals before s and the partial one up to s; every
method is vectorised over loads, O(N·(K + len(s))·d) work and memory.
"""

from __future__ import annotations

import numpy as np

from .lagrange import lagrange_basis


def cos_sin(a: np.ndarray, overwrite: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(cos a, sin a) from one tangent of the half angle: with t = tan(a/2), cos a = (1 − t²)/(1 + t²)
    and sin a = 2t/(1 + t²), identities for every a (t stays finite in floating point).

    The same numbers to within 2 ulp of 1 (absolute), at a fraction of the cost: NumPy vectorises
    ``tan`` but not float64 ``cos``/``sin``, whose per-element cost dominated the shapes at many points.
    Used for the partial intervals of :meth:`ShapeEvaluation.shape` (len(s)·d angles per load); the
    whole-interval sums, which give the tip poses every table is built from, keep ``cos``/``sin``.
    With ``overwrite`` the sine is written over ``a`` (a temporary of the caller's): fewer passes over
    memory, the same numbers bit for bit.
    """
    t = np.multiply(a, 0.5, out=a if overwrite else None)
    np.tan(t, out=t)
    t2 = t * t
    inv = t2 + 1.0
    np.reciprocal(inv, out=inv)
    np.subtract(1.0, t2, out=t2)
    t2 *= inv  # cos a
    t *= 2.0
    t *= inv  # sin a
    return t2, t


class ShapeEvaluation:
    """Shapes and tip poses of solutions Z (N × K·d) of a :class:`~prbcas.planar.collocation.Collocation`.

    Uses the collocation's mesh, beam, interval length ``h`` (or, where not :attr:`uniform`, the
    knots ``knot_s`` and widths ``widths``), ``n_intervals``, ``nodes_local``, ``gauss_t``,
    ``gauss_w``, the Gauss block ``_Lq``, ``_node_index`` and ``_shape_cache``.
    """

    def _shape_operators(self, s: np.ndarray):
        """For arc lengths s: their intervals k, and the Lagrange blocks giving θ(s) and θ at the
        Gauss points of the partial interval [s_k, s] (s_k + τ·h·t_j), with their weights."""
        key = s.tobytes()
        ops = self._shape_cache.get(key)
        if ops is not None:
            return ops
        K, d = self.n_intervals, self.mesh.degree
        if self.uniform:
            h = self.h
            k = np.clip(np.floor(s / h).astype(int), 0, K - 1)
            tau = (s - k * h) / h
        else:  # per-interval widths (knots at the loads along the member)
            k = np.clip(np.searchsorted(self.knot_s, s, side="right") - 1, 0, K - 1)
            h = self.widths[k]
            tau = (s - self.knot_s[k]) / h
        Ls, _ = lagrange_basis(self.nodes_local, tau)  # P×(d+1)
        Lp, _ = lagrange_basis(self.nodes_local, (tau[:, None] * self.gauss_t[None, :]).ravel())
        w_part = (tau * h)[:, None] * self.gauss_w[None, :]  # P×d
        ops = (k, Ls, Lp.reshape(s.size, d, d + 1), w_part)
        if len(self._shape_cache) < 64:
            self._shape_cache[key] = ops
        return ops

    def shape(self, Z: np.ndarray, s, tips: bool = False):
        """[x, y, θ] at arc lengths ``s`` for solutions ``Z`` (N×Kd): an array N×len(s)×3.

        x(s) = (Gauss rule over the whole intervals before s) + (the d-point rule on [s_k, s]),
        the same quadrature as the tip; O(N·(K + len(s))·d) work and memory. With ``tips`` True,
        also the tip poses of :meth:`tips` (the same numbers), from the same interval sums:
        ``(shape, tips)``.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise ValueError(f"arc lengths s must be a 1-D array, got shape {s.shape}")
        if not np.isfinite(s).all() or (s < 0).any() or (s > self.beam.length * (1 + 1e-12)).any():
            raise ValueError(f"arc lengths s must lie in [0, S] = [0, {self.beam.length:g}] mm")
        Z = np.atleast_2d(Z)
        N = Z.shape[0]
        k, Ls, Lp, w_part = self._shape_operators(s)
        theta_t = self._loads_last(Z)
        # only the intervals up to the last point are needed (all of them for the tips)
        last = self.n_intervals if tips else (int(k.max()) + 1 if k.size else 0)
        nodes_p = self._node_index[k]
        w_rows, L_rows = w_part[:, None, :], Ls[:, None, :]
        out = np.empty((N, s.size, 3))
        tip = np.empty((N, 3)) if tips else None
        for a in range(0, N, self.SHAPE_CHUNK):
            T = theta_t[:, a:a + self.SHAPE_CHUNK]
            # x, y at the start of every interval: cumulative sums of the per-interval Gauss rules
            cx, cy = self._interval_sums(T, last)
            start_x = np.zeros((last, T.shape[1]))
            start_y = np.zeros((last, T.shape[1]))
            np.cumsum(cx[:-1], axis=0, out=start_x[1:])
            np.cumsum(cy[:-1], axis=0, out=start_y[1:])
            at = T[nodes_p]  # P×(d+1)×n: each point's interval
            ang = Lp @ at  # P×d×n at the Gauss points of [s_k, s], batched matrix products
            c, sn = cos_sin(ang, overwrite=True)
            block = np.empty((3, s.size, T.shape[1]))  # x, y, θ per point and load, written out in one copy
            np.matmul(w_rows, c, out=block[0][:, None, :])
            np.matmul(w_rows, sn, out=block[1][:, None, :])
            np.matmul(L_rows, at, out=block[2][:, None, :])
            block[0] += start_x[k]
            block[1] += start_y[k]
            out[a:a + self.SHAPE_CHUNK] = block.transpose(2, 1, 0)
            if tips:
                tip[a:a + self.SHAPE_CHUNK] = np.column_stack([cx.sum(axis=0), cy.sum(axis=0), T[-1]])
        return (out, tip) if tips else out

    #: Loads per chunk of :meth:`shape` and :meth:`tips` (their temporaries, about 50·len(s) bytes
    #: per load, stay in cache).
    SHAPE_CHUNK = 256

    @staticmethod
    def _loads_last(Z: np.ndarray) -> np.ndarray:
        """θ at all nodes, θ(0) = 0 first, with the loads last ((Kd + 1) × N): gathering a point's d+1
        nodal values then copies whole rows, where gathering columns of the N × nodes array costs
        more than the trigonometry; chunks of loads keep the temporaries in cache."""
        theta_t = np.zeros((Z.shape[1] + 1, Z.shape[0]))
        theta_t[1:] = Z.T
        return theta_t

    def _interval_sums(self, T: np.ndarray, last: int) -> tuple[np.ndarray, np.ndarray]:
        """∫cos θ and ∫sin θ over each of the first ``last`` intervals by the d-point Gauss rule, for
        the loads-last nodal values T: two last × n arrays."""
        th_q = self._Lq @ T[self._node_index[:last]]  # last×d×n at the Gauss points
        if not self.uniform:
            wq = self.widths[:last, None] * self.gauss_w[None, :]  # last×d
            return np.einsum("kd,kdn->kn", wq, np.cos(th_q)), np.einsum("kd,kdn->kn", wq, np.sin(th_q))
        wq = self.h * self.gauss_w
        return wq @ np.cos(th_q), wq @ np.sin(th_q)

    def _at_points(self, Z: np.ndarray, L: np.ndarray) -> np.ndarray:
        """θ at p points per interval (L: p × (d+1)) for solutions Z (N×Kd): N × K·p, O(N·K)."""
        Z = np.atleast_2d(Z)
        theta_t = self._loads_last(Z)
        return (L @ theta_t[self._node_index]).reshape(self.n_intervals * L.shape[0], Z.shape[0]).T

    def tips(self, Z: np.ndarray) -> np.ndarray:
        """Tip poses [x(S), y(S), θ(S)] for solutions ``Z`` (N×Kd): N×3 (the interval sums of
        :meth:`shape`, added interval by interval)."""
        Z = np.atleast_2d(Z)
        theta_t = self._loads_last(Z)
        K = self.n_intervals
        out = np.empty((Z.shape[0], 3))
        for a in range(0, Z.shape[0], self.SHAPE_CHUNK):
            T = theta_t[:, a:a + self.SHAPE_CHUNK]
            cx, cy = self._interval_sums(T, K)
            out[a:a + self.SHAPE_CHUNK] = np.column_stack([cx.sum(axis=0), cy.sum(axis=0), T[-1]])
        return out
