"""The spatial pseudo-rigid-body chain: n rigid segments joined by spherical spring joints.

The joint
---------
Joint i (at the start of segment i, joint 1 at the clamp) is a 3-DoF spherical joint whose
coordinates φ_i ∈ R³ are the rotation vector of segment i relative to segment i − 1, in the frame of
segment i − 1: F_i = F_{i−1} exp(φ̂_i), F_0 = [d1 d2 d3] of the clamp (y, z, x). The spring is
diagonal in those coordinates, τ_i = diag(k_i1, k_i2, k_i3)(φ_i − φ0_i): bending about the segment's
d1 and d2 axes and twist about its d3 axis (the chord).

Why this joint rather than a 2-DoF universal joint plus a twist joint: the rotation vector has no
gimbal singularity for relative rotations below π (a universal joint Rx(a)Ry(b) is singular at
b = ±90°); its bending coordinates are isotropic (exp is equivariant under rotations about d3, so
an isotropic section gets an isotropic joint, which a product of two revolute angles is not at
large angles); the inverse kinematics of the fit is the closed-form matrix logarithm; and an
in-plane deflection is φ_i = (0, φ, 0) with φ the planar joint angle, so the chain reduces exactly
to the planar revolute chain of :class:`prbcas.PRBModel` (Eq. 5-6) for in-plane loads. The
coordinates are any φ ∈ R³ (exp is defined for all of them): a joint turned past π, along a load path or
in the fit (:func:`prbcas.spatial.fit.continued_configuration`), keeps its continued angle, and the
spring K(φ − φ0) acts on it as on the planar angle.

Kinematics and statics (built once per n, :func:`prbcas.spatial.chain_functions.spatial_chain_functions`)
----------------------------------------------------------------------------------------
p̂ = Σ l_i F_i e3, R̂ = F_n exp(φ̂_{n+1}) with the fixed tip offset φ_{n+1} (the 3D analogue of the
planar φ_{n+1}). The 6 × 3n Jacobian J = [∂p̂/∂φ; J_ω] has J_ω's column j = vee(∂R̂/∂φ_j R̂ᵀ), the
angular velocity of the tip in the base frame per unit φ̇_j; both by CasADi's automatic derivatives
(exact). A dead tip wrench w = (F, M) does virtual work F·δp̂ + M·ω δt, so the joint torques are
τ = Jᵀw (Eq. 7), evaluated as one reverse-mode derivative (the residual and its Jacobian then
cost O(n) and O(n²) operations rather than the O(n³) of differentiating the explicit J), and
equilibrium is K(φ − φ0) = J(φ)ᵀw. A fixed moment in 3D has no potential, so the tangent stiffness
A = K − ∂(Jᵀw)/∂φ is not symmetric in general; an equilibrium is called *stable* when every
eigenvalue of A has a positive real part (the quasi-static flow φ̇ = −r(φ) is then asymptotically
stable; for a pure force A is the symmetric Hessian of a potential and this is positive
definiteness, the planar model's test).

Equilibrium (:meth:`SpatialPRBModel.equilibrium`): the planar chain's branch rules
(:mod:`prbcas.planar.chain.equilibrium`) with Newton (CasADi's rootfinder with the settings of a
:class:`prbcas.core.options.ChainOptions`, :func:`spatial_chain_newton`) from the guess, and load
continuation (policy :data:`prbcas.planar.chain.newton.CHAIN_RAMP`) whose steps settle along the
quasi-static flow (:meth:`SpatialPRBModel._settle`). Each outcome is a :class:`prbcas.core.status.Status` member.
"""

from __future__ import annotations

import json

import numpy as np

from ..core.options import ChainOptions
from ..planar.chain.equilibrium import Candidate, candidate, check_branch
from ..planar.chain.newton import CHAIN_RAMP, STEP_ITERATIONS, follow_path, settle
from .chain_branches import TipLoads, branch_rules
from .chain_functions import spatial_chain_functions, spatial_chain_newton
from .chain_loads import loaded_equilibrium
from .equilibrium import SpatialEquilibrium
from .loads import SpatialLoadSet


def _array(values, shape, name, positive=False):
    try:
        a = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers") from None
    if a.size != int(np.prod(shape)):
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    a = a.reshape(shape)
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite")
    if positive and (a <= 0).any():
        raise ValueError(f"{name} must be positive, got {a.tolist()}")
    return a


class SpatialPRBModel:
    """A spatial PRB chain of n spherical spring joints (module notes).

    Parameters
    ----------
    lengths : array_like (n,)
        Segment lengths (mm).
    stiffness : array_like (n, 3)
        Joint stiffness per axis [bending about d1, bending about d2, twist] (N·mm/rad).
    phi0 : array_like (n, 3)
        No-load joint rotation vectors (rad).
    tip_offset : array_like (3,)
        Rotation vector of the tip frame relative to the last segment (rad).
    info : dict, optional
        Provenance (fit method, load counts), kept by :meth:`to_dict`.
    """

    def __init__(self, lengths, stiffness, phi0, tip_offset=(0.0, 0.0, 0.0), info=None):
        l = _array(lengths, (np.size(lengths),), "lengths", positive=True)
        n = l.size
        if n < 1:
            raise ValueError("a spatial PRB model needs at least one joint")
        self.lengths = l
        self.stiffness = _array(stiffness, (n, 3), "stiffness", positive=True)
        self.phi0 = _array(phi0, (n, 3), "phi0")
        self.tip_offset = _array(tip_offset, (3,), "tip_offset")
        if info is not None and not isinstance(info, dict):
            raise ValueError("info must be a mapping")
        self.info = dict(info or {})
        self._par = np.concatenate([l, self.stiffness.ravel(), self.phi0.ravel(), self.tip_offset])
        self._maps: dict = {}

    @property
    def dof(self) -> int:
        """Number of joints n (each has 3 coordinates)."""
        return self.lengths.size

    @property
    def parameters(self) -> np.ndarray:
        """Parameters [l, k (row-major n×3), φ0 (row-major), tip offset] of :func:`spatial_chain_functions`."""
        return self._par.copy()

    @property
    def n_coordinates(self) -> int:
        """3n joint coordinates."""
        return 3 * self.dof

    def _fn(self, name):
        return spatial_chain_functions(self.dof)[name]

    def _configs(self, q):
        try:
            Q = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"q must be joint rotation vectors (numbers) of shape ({self.dof}, 3) or "
                             f"(N, {self.dof}, 3)") from None
        single = Q.ndim <= 2 and Q.size == self.n_coordinates and (Q.ndim < 2 or Q.shape == (self.dof, 3))
        Q = Q.reshape(-1, self.n_coordinates) if Q.size % self.n_coordinates == 0 else None
        if Q is None or not np.isfinite(Q).all():
            raise ValueError(f"q must be finite joint rotation vectors of shape ({self.dof}, 3) or (N, {self.dof}, 3)")
        return Q, single

    def _map(self, name, Q, W=None):
        key = (name, Q.shape[0])
        f = self._maps.get(key)
        if f is None:
            if len(self._maps) > 32:
                self._maps.pop(next(iter(self._maps)))
            f = self._maps[key] = self._fn(name).map(Q.shape[0])
        par = np.repeat(self._par[:, None], Q.shape[0], axis=1)
        return np.asarray(f(Q.T, par) if W is None else f(Q.T, W.T, par))

    def tip(self, q):
        """Tip position (3,) and rotation (3, 3) (columns d1 d2 d3); arrays over N for a batch."""
        Q, single = self._configs(q)
        out = self._map("fk", Q).T  # N × 12
        p, R = out[:, :3], out[:, 3:].reshape(-1, 3, 3).transpose(0, 2, 1)  # column-major vec(R)
        return (p[0], R[0]) if single else (p, R)

    def points(self, q) -> np.ndarray:
        """Base, joints 2..n and tip of one configuration: (n + 1, 3) (mm)."""
        Q, single = self._configs(q)
        if not single:
            raise ValueError("points takes one configuration")
        return np.asarray(self._fn("points")(Q[0], self._par)).T

    def jacobian(self, q) -> np.ndarray:
        """The exact 6 × 3n Jacobian [∂p̂/∂φ; J_ω] (CasADi AD); (N, 6, 3n) for a batch."""
        Q, single = self._configs(q)
        out = self._map("jacobian", Q).reshape(6, Q.shape[0], self.n_coordinates).transpose(1, 0, 2)
        return out[0] if single else out

    def _wrenches(self, w, N=None):
        W = np.asarray(w.wrenches if isinstance(w, SpatialLoadSet) else w, dtype=float)
        single = W.ndim == 1
        W = np.atleast_2d(W)
        if W.shape[1] != 6 or not np.isfinite(W).all():
            raise ValueError(f"wrench must be finite rows [fx, fy, fz, mx, my, mz], got shape {W.shape}")
        if N is not None and W.shape[0] == 1 and N > 1:
            W = np.repeat(W, N, axis=0)
        return W, single

    def torques(self, q, w) -> np.ndarray:
        """τ = J(φ)ᵀw (Eq. 7): (n, 3), or (N, n, 3)."""
        Q, single = self._configs(q)
        W, _ = self._wrenches(w, Q.shape[0])
        out = self._map("torque", Q, W).T.reshape(-1, self.dof, 3)
        return out[0] if single else out

    def _residuals(self, Q, W):
        r = self._map("residual", Q, W).T
        tau = self._map("torque", Q, W).T
        scale = np.abs(self.stiffness).max() * (1 + np.abs(Q - self.phi0.ravel()).max(axis=1)) + np.abs(tau).max(axis=1)
        return np.abs(r).max(axis=1) / scale

    def _stable(self, Q, W) -> np.ndarray:
        """Per row: every eigenvalue of the tangent stiffness A(φ, w) has a positive real part."""
        m = self.n_coordinates
        A = self._map("residual_jacobian", Q, W).reshape(m, Q.shape[0], m).transpose(1, 0, 2)
        return np.linalg.eigvals(A).real.min(axis=1) > 0

    def equilibrium(self, w, guess=None, options: ChainOptions | None = None,
                    branch: str = "history", *, point_loads=None, distributed=None) -> SpatialEquilibrium:
        """Joint coordinates under dead tip wrench(es) w: K(φ − φ0) = J(φ)ᵀw, by the planar chain's branch rules.

        Loads along the rod (``point_loads``, ``distributed``, or those a SpatialLoadSet carries) act at
        the chain points of their arcs, and the equilibrium is K(φ − φ0) = τ(φ) with the torques of all
        loads (:func:`prbcas.spatial.chain_loads.loaded_equilibrium`, the same branch rules); without
        them this is the tip-load solve below, unchanged.

        ``branch="history"`` (default; stated in :mod:`prbcas.planar.chain.equilibrium`): no ``guess``, the
        stable branch continued from φ0 along λ·w; with ``guess``, Newton from it if it ends stable, else
        the branch continued from the guess (from the wrench holding it, :meth:`estimate_wrench`), else
        from φ0. Continuation steps settle along the quasi-static flow (:meth:`_settle`).
        ``"lowest-energy"``: the stable one of least potential among Newton's and the continuation's from
        φ0; pure forces only (a dead moment in 3D has no potential). ``lower_energy_known`` and
        ``lower_energy`` report a stable equilibrium of lower energy found (pure forces); ``status`` is
        SUCCESS (Newton's equilibrium), SUCCESS_BY_CONTINUATION, UNSTABLE or CONTINUATION_STALLED.

        Parameters
        ----------
        w : array_like (6,) or (N, 6), or SpatialLoadSet
            Tip wrenches; a SpatialLoadSet may carry loads along the rod.
        guess : array_like (n, 3) or (N, n, 3), optional
        options : ChainOptions, optional
            Newton settings and the accepted relative residual (default ``ChainOptions()``).
        branch : {"history", "lowest-energy"}
        point_loads : sequence of (s, fx, fy, fz, mx, my, mz), or mapping, optional
            Point wrenches at arcs 0 < s <= S (one wrench: tuples; several: SpatialLoadSet's mapping form).
        distributed : triple (qx, qy, qz), or (N, 3) array, optional
            Distributed force (N/mm), numbers or profiles of s.
        """
        if (point_loads is not None or distributed is not None
                or (isinstance(w, SpatialLoadSet) and not w.along.is_empty)):
            return loaded_equilibrium(self, w, guess, options, branch, point_loads=point_loads,
                                      distributed=distributed)
        options = options or ChainOptions()
        if not isinstance(options, ChainOptions):
            raise ValueError(f"options must be a prbcas.ChainOptions, got {type(options).__name__}")
        branch = check_branch(branch)
        W, single = self._wrenches(w)
        return branch_rules(TipLoads(self, options), W, single, guess, branch)

    def _energy(self, Q, W, P) -> np.ndarray:
        """½ Σ k (φ − φ0)² − F·p̂ per load (N·mm); NaN where the load has a moment (no potential)."""
        dq = Q - self.phi0.ravel()[None]
        V = 0.5 * np.sum(self.stiffness.ravel()[None] * dq * dq, axis=1) - np.sum(W[:, :3] * P, axis=1)
        return np.where(np.any(W[:, 3:] != 0, axis=1), np.nan, V)

    def _newton(self, G, W, options: ChainOptions) -> np.ndarray:
        """CasADi's Newton rootfinder (:func:`spatial_chain_newton`) from each row of G under each row of W."""
        key = ("newton", options, G.shape[0])
        newton = self._maps.get(key)
        if newton is None:
            if len(self._maps) > 32:
                self._maps.pop(next(iter(self._maps)))
            newton = self._maps[key] = spatial_chain_newton(self.dof, options).map(G.shape[0])
        return np.asarray(newton(G.T, W.T, np.repeat(self._par[:, None], G.shape[0], axis=1))).T

    def _accepted(self, Q, W, options: ChainOptions) -> np.ndarray:
        """Per row: finite, relative residual within ``options.residual_tol``, and stable."""
        good = np.isfinite(Q).all(axis=1)
        if not good.any():
            return good
        ok = good & (self._residuals(np.where(good[:, None], Q, 0.0), W) <= options.residual_tol)
        return ok & self._stable(np.where(good[:, None], Q, 0.0), W)

    def _candidate(self, rows, Q, W, options: ChainOptions, reached=None) -> Candidate:
        """The results Q of the loads ``rows`` (``reached``: of a continuation) as a branch-rule candidate."""
        def measure(Qr, r):
            Qf = np.where(np.isfinite(Qr), Qr, 0.0)
            return (self._residuals(Qf, W[r]), self._accepted(Qr, W[r], options),
                    self._energy(Qf, W[r], self._map("fk", Qf, None).T[:, :3]))

        return candidate(np.repeat(self.phi0.ravel()[None], W.shape[0], axis=0), rows, Q, reached, measure)

    def _continued(self, rows, W, Q0, W0, options: ChainOptions) -> Candidate:
        """Continuation of the loads ``rows`` from Q0 under W0 (default φ0, no load) to W on the straight load
        path (:func:`prbcas.planar.chain.newton.follow_path`, ``CHAIN_RAMP``), each step settling (:meth:`_settle`)."""
        if rows.size == 0:
            return self._candidate(rows, None, W, options)

        def solve(guess, Q, Wt):
            Qn = self._settle(guess, Wt, options, STEP_ITERATIONS)
            return Qn, self._accepted(Qn, Wt, options)

        Q, reached, _ = follow_path(solve, W[rows], self.phi0.ravel() if Q0 is None else Q0, W0, CHAIN_RAMP)
        return self._candidate(rows, Q, W, options, reached)

    def _settle(self, Q, W, options: ChainOptions, iterations: int) -> np.ndarray:
        """Each row of Q settles under W (:func:`prbcas.planar.chain.newton.settle`: V decreases at every
        iterate where the load is a pure force, the residual elsewhere)."""
        def jacobian(Qr, Wr):
            m = self.n_coordinates
            return self._map("residual_jacobian", Qr, Wr).reshape(m, Qr.shape[0], m).transpose(1, 0, 2)

        return settle(lambda Qr, Wr: self._map("residual", Qr, Wr).T, jacobian,
                      lambda Qr, Wr: self._energy(Qr, Wr, self._map("fk", Qr).T[:, :3]), Q, W,
                      float(self.stiffness.max()), options, iterations)

    def estimate_wrench(self, q, delta_q=None) -> np.ndarray:
        """ŵ = (Jᵀ)⁺ K Δφ: the tip wrench that holds the chain at q (least squares; (6,) or (N, 6))."""
        Q, single = self._configs(q)
        D = (Q - self.phi0.ravel()) if delta_q is None else np.asarray(delta_q, float).reshape(Q.shape)
        J = self.jacobian(Q.reshape(-1, self.dof, 3)) if Q.shape[0] > 1 else self.jacobian(Q[0])[None]
        tau = D * self.stiffness.ravel()
        out = np.array([np.linalg.lstsq(J[i].T, tau[i], rcond=None)[0] for i in range(Q.shape[0])])
        return out[0] if single else out

    def cartesian_compliance(self, q, w=None) -> np.ndarray:
        """6 × 6 compliance C = J A⁻¹ Jᵀ at configuration q under wrench w (A the tangent stiffness;
        A = K at w = 0): δ[p̂; rotation] = C δw for a small extra tip wrench."""
        Q, single = self._configs(q)
        if not single:
            raise ValueError("cartesian_compliance takes one configuration")
        W = np.zeros(6) if w is None else self._wrenches(w)[0][0]
        A = np.asarray(self._fn("residual_jacobian")(Q[0], W, self._par))
        J = self.jacobian(Q[0])
        return J @ np.linalg.solve(A, J.T)

    def to_dict(self) -> dict:
        """Plain data: ``kind``, ``lengths``, ``stiffness``, ``phi0``, ``tip_offset``, ``info``."""
        return {"kind": "spatial-prb", "lengths": self.lengths.tolist(), "stiffness": self.stiffness.tolist(),
                "phi0": self.phi0.tolist(), "tip_offset": self.tip_offset.tolist(),
                "info": json.loads(json.dumps(self.info, default=float))}

    @classmethod
    def from_dict(cls, data: dict) -> SpatialPRBModel:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict) or data.get("kind") != "spatial-prb":
            raise ValueError("not a spatial PRB model: expected a mapping with kind = 'spatial-prb'")
        missing = [k for k in ("lengths", "stiffness", "phi0", "tip_offset") if k not in data]
        if missing:
            raise ValueError(f"spatial PRB model data lacks {', '.join(missing)}")
        return cls(data["lengths"], data["stiffness"], data["phi0"], data["tip_offset"], data.get("info"))

    def __repr__(self) -> str:
        return f"SpatialPRBModel(n={self.dof}, length={self.lengths.sum():g} mm)"

