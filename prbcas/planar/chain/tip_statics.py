"""The tip statics of a PRB chain: the wrench estimate ŵ = J⁻ᵀKΔφ and the Cartesian compliance/stiffness.

:class:`TipStatics` is part of :class:`prbcas.planar.chain.model.PRBModel`. From the Jacobian J of the
tip pose (Eq. 6-7) and the joint stiffness K: the tip wrench that a measured deflection Δφ implies
(below Eq. 16), and the tip compliance C = J (K − H)⁻¹ Jᵀ and its inverse, with the rank tests of
:mod:`prbcas.planar.chain.observability` where a direction is not observable or the tip cannot move.
"""

from __future__ import annotations

import warnings

import numpy as np

from . import observability as obs
from .least_squares import tall_least_squares


class TipStatics:
    """Wrench estimate, tip compliance and tip stiffness of a chain.

    Uses the model's ``dof``, ``phi0``, ``stiffness``, ``total_length``, ``_par``, :meth:`jacobian`
    and :meth:`function` (:class:`~prbcas.planar.chain.model.PRBModel`).
    """

    def estimate_wrench(self, phi, delta_phi=None, *, return_observable=False):
        """Tip wrench estimated from a measured deflection: ŵ = J⁻ᵀ K Δφ (below Eq. 16).

        J is taken at the deflected configuration ``phi``; Δφ = φ − φ0 unless given. For n = 3 J is
        square and this is the inverse; for n ≠ 3 it is the least-squares (Moore-Penrose) solution
        of Jᵀŵ = KΔφ, the wrench whose joint torques best match the springs' in the 2-norm.

        A wrench component along a direction the tip cannot move in produces no joint torque, so it
        cannot be estimated (:mod:`prbcas.planar.chain.observability`): at a straight chain along x, fx is
        not observable and its estimate is 0 whatever the true fx. Such configurations (J of rank
        below min(3, n)) raise an :class:`~prbcas.planar.chain.observability.UnobservableWrenchWarning`
        naming the component and the count, unless ``return_observable`` is True. For n < 3 the
        estimate is always the minimum-norm one (n torques cannot determine 3 components); that is
        not warned about.

        Parameters
        ----------
        phi : array_like (n,) or (N, n)
        delta_phi : array_like, optional
        return_observable : bool
            Also return, per configuration, whether J has full rank min(3, n) (no warning then).

        Returns
        -------
        ndarray (3,) or (N, 3)
            ŵ = [fx, fy, m] (N, N, N·mm).
        observable : bool or ndarray of bool (N,)
            Only with ``return_observable``.
        """
        phi = np.asarray(phi, dtype=float)
        single = phi.ndim == 1
        P = np.atleast_2d(phi)
        D = P - self.phi0[None, :] if delta_phi is None else np.atleast_2d(np.asarray(delta_phi, float))
        J = self.jacobian(P) if not single else self.jacobian(P[0])[None]
        rhs = (self.stiffness[None, :] * D)[..., None]  # N×n×1
        JT = np.transpose(J, (0, 2, 1))  # N×n×3
        observable = self._full_rank(J)
        # Full rank (n >= 3): the one least-squares solution, by QR over the whole stack; otherwise
        # the minimum-norm one (pinv), which has no component along the unobservable direction.
        qr_rows = observable & (self.dof >= 3)
        est = np.empty((P.shape[0], 3))
        if qr_rows.any():
            est[qr_rows] = tall_least_squares(JT[qr_rows], rhs[qr_rows, :, 0])
        rest = ~qr_rows
        if rest.any():
            est[rest] = (np.linalg.pinv(JT[rest]) @ rhs[rest])[..., 0]
        if return_observable:
            return (est[0], bool(observable[0])) if single else (est, observable)
        if not observable.all():
            bad = np.flatnonzero(~observable)
            Js = obs.scaled_jacobian(J[bad[0]], self.total_length)
            warnings.warn(
                f"{bad.size} of {observable.size} configuration(s) are singular (first: row {bad[0]}): the "
                f"wrench component along {obs.describe(obs.weak_direction(Js))} produces no joint torque, so it "
                "is not observable and the estimate has no component along it (a straight chain has no axial "
                "compliance: at a straight chain along x, fx is estimated as 0 whatever it is); pass "
                "return_observable=True to get the mask",
                obs.UnobservableWrenchWarning, stacklevel=2)
        return est[0] if single else est

    def _full_rank(self, J: np.ndarray) -> np.ndarray:
        """Per Jacobian (N, 3, n): rank min(3, n) by the scaled Gram test of :mod:`.observability`."""
        Js = obs.scaled_jacobian(J, self.total_length)
        if self.dof >= 3:
            G = Js @ np.transpose(Js, (0, 2, 1))
        else:  # n < 3: the n×n Gram matrix JᵀJ must be regular
            G = np.transpose(Js, (0, 2, 1)) @ Js
        return obs.rcond_estimate(G) >= obs.SINGULAR_RCOND

    def _load_hessian_system(self, phi, wrench) -> np.ndarray:
        """K − H at φ for ``wrench`` (None: H = 0); ValueError where it is singular (a stability limit)."""
        w = np.zeros(3) if wrench is None else np.asarray(wrench, dtype=float)
        if w.shape != (3,) or not np.isfinite(w).all():
            raise ValueError(f"wrench must be three finite numbers [fx, fy, m], got {wrench!r}")
        return np.asarray(self.function("residual_jacobian")(phi, w, self._par))

    def cartesian_compliance(self, phi, wrench=None) -> np.ndarray:
        """Tip compliance C = ∂p̂/∂w = J (K − H)⁻¹ Jᵀ (3×3) at configuration φ.

        H = ∂(J(φ)ᵀw)/∂φ is the load (geometric) stiffness of the wrench w that holds the chain at
        φ; with ``wrench`` None it is left out, giving the classic J K⁻¹ Jᵀ. The compliance is finite
        at every configuration (also a straight one, where it is singular) except at a stability
        limit, where K − H is singular; that raises ValueError.
        """
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.dof,):
            raise ValueError(f"phi must have {self.dof} entries, got shape {phi.shape}")
        J = self.jacobian(phi)
        A = self._load_hessian_system(phi, wrench)  # = K − H
        try:
            return J @ np.linalg.solve(A, J.T)
        except np.linalg.LinAlgError:
            raise ValueError(f"K − H is singular at phi = {phi.tolist()} under wrench {wrench!r}: the wrench "
                             "holds the chain at a stability (buckling) limit, where the compliance is "
                             "infinite") from None

    def cartesian_stiffness(self, phi, wrench=None, subspace=None) -> np.ndarray:
        """Tip stiffness K_c = C⁻¹ for force control: 3×3 (N/mm, N, N·mm/rad blocks), or on a subspace.

        The 3×3 compliance C (:meth:`cartesian_compliance`) is singular wherever the tip cannot move
        in some direction (:mod:`prbcas.planar.chain.observability`): always for n < 3, and for a straight
        chain, which has no axial compliance (the tip cannot move along the chain's axis). There the
        stiffness does not exist and a :class:`~prbcas.planar.chain.observability.SingularConfigurationError`
        (a ValueError) names the direction and what to use instead.

        Parameters
        ----------
        phi : array_like (n,)
        wrench : array_like (3,), optional
            The wrench holding the chain at φ (adds its load stiffness H; default none).
        subspace : sequence of {"x", "y", "theta"} or of {0, 1, 2}, optional
            Tip coordinates to keep (default all three). The result is (C_SS)⁻¹, the stiffness of
            those coordinates with the other wrench components zero; at a straight chain along x,
            ``subspace=("y", "theta")`` is the stiffness in the subspace the tip can move in.

        Returns
        -------
        ndarray (m, m)
            m = len(subspace), rows and columns in the order given.

        Raises
        ------
        SingularConfigurationError
            Where C_SS is singular (the rank test of :mod:`.observability` on the rows in ``subspace``).
        """
        idx = obs.subspace_indices(subspace)
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.dof,):
            raise ValueError(f"phi must have {self.dof} entries, got shape {phi.shape}")
        names = tuple(obs.COORDINATES[i] for i in idx)
        if len(idx) > self.dof:
            raise obs.SingularConfigurationError(
                f"a {self.dof}-DoF chain moves its tip in at most {self.dof} direction(s), so its tip compliance "
                f"in {names} is singular and has no inverse; use cartesian_compliance(phi) (finite) or "
                f"cartesian_stiffness(phi, subspace=...) with at most {self.dof} of 'x', 'y', 'theta'")
        C = self.cartesian_compliance(phi, wrench)[np.ix_(idx, idx)]
        Js = obs.scaled_jacobian(self.jacobian(phi), self.total_length)
        if obs.rcond_estimate((Js[idx] @ Js[idx].T)[None])[0] < obs.SINGULAR_RCOND:
            raise obs.SingularConfigurationError(self._singular_message(phi, Js, idx, names))
        return np.linalg.inv(C)

    def _singular_message(self, phi, Js, idx, names) -> str:
        u = obs.weak_direction(Js[idx] if len(idx) == 3 else np.vstack([Js[idx], np.zeros((3 - len(idx), self.dof))]))
        weak = np.zeros(3)
        weak[idx] = u[:len(idx)] if len(idx) < 3 else u
        theta = np.cumsum(phi)
        straight = np.allclose(np.sin(theta - theta[0]), 0.0, atol=1e-9)
        why = ("the chain is straight and a PRB chain has no axial compliance, so its tip cannot move along its "
               "own axis" if straight else "the chain is at a singular configuration")
        keep = [name for i, name in zip(idx, names) if i != int(np.argmax(np.abs(weak)))]
        return (f"the tip compliance in {names} is singular at phi = {np.round(phi, 6).tolist()}: {why} "
                f"(direction {obs.describe(weak)}), so the Cartesian stiffness there does not exist; use "
                f"cartesian_compliance(phi) (finite) or the stiffness in the subspace the tip can move in, "
                f"cartesian_stiffness(phi, subspace={tuple(keep)!r})")

