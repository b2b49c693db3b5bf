"""The PRB model (Fig. 2): segment lengths, joint stiffness, no-load angles, and what follows from them.

:class:`PRBModel` holds the parameters of an n-DoF chain and evaluates the symbolic Functions of
:mod:`prbcas.planar.chain.symbolic` (tip pose Eq. 5-6, exact Jacobian, torques τ = Jᵀw of Eq. 7), its
equilibrium (:mod:`prbcas.planar.chain.equilibrium`), the wrench estimate ŵ = J⁻ᵀKΔφ (below Eq. 16) and
the Cartesian compliance and stiffness; :meth:`PRBModel.to_dict` / :meth:`PRBModel.from_dict` are
its plain-data form (the JSON model file).
"""

from __future__ import annotations

import json
import numbers
import warnings

import numpy as np

from ...core.options import ChainOptions
from . import observability as obs
from .equilibrium import Equilibrium, chain_arrays, solve_equilibrium
from .least_squares import tall_least_squares
from .model_data import DICT_KEYS, PROVENANCE_KEYS, UNITS, check_model_data, check_stiffness_range, finite_real
from .symbolic import chain_functions


def _positive_vector(values, n_expected, name):
    if isinstance(values, (str, bytes, dict)):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}")
    try:
        v = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    if n_expected is not None and v.size != n_expected:
        raise ValueError(f"{name} must have {n_expected} entries (one per joint), got {v.size}")
    if not np.isfinite(v).all():
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    return v


class PRBModel:
    """An n-DoF pseudo-rigid-body model (Fig. 2): segment lengths, joint stiffness, no-load angles.

    Parameters
    ----------
    lengths : array_like (n,)
        Segment lengths l_i (mm), positive.
    stiffness : array_like (n,)
        Torsional joint stiffness k_i (N·mm/rad), the diagonal of K_φ.
    phi0 : array_like (n,)
        No-load relative joint angles φ^0 (rad); φ0_1 is measured from the x axis.
    tip_offset : float
        φ_{n+1} (rad): the continuum's no-load tip angle minus the last segment's (Eq. 6).
    base_length : float
        Length l0 (mm) of a rigid segment between the clamp and joint 1 along the x axis
        (0 by default; the classic 3R models of :mod:`prbcas.classic` use it).
    info : dict, optional
        Free-form provenance (fit method, load counts, ...), kept by :meth:`to_dict`.
    """

    def __init__(self, lengths, stiffness, phi0, tip_offset=0.0, base_length=0.0, info=None):
        l = _positive_vector(lengths, None, "lengths")
        n = l.size
        if n < 1:
            raise ValueError("a PRB model needs at least one joint (dof >= 1)")
        if (l <= 0).any():
            raise ValueError(f"lengths must be positive (mm), got {l.tolist()}")
        k = _positive_vector(stiffness, n, "stiffness")
        if (k <= 0).any():
            raise ValueError(f"stiffness must be positive (N·mm/rad), got {k.tolist()}")
        p0 = _positive_vector(phi0, n, "phi0")
        tip_offset = finite_real(tip_offset, "tip_offset")
        base_length = finite_real(base_length, "base_length")
        if base_length < 0:
            raise ValueError(f"base_length must be >= 0 (mm), got {base_length!r}")
        if info is not None and not isinstance(info, dict):
            raise ValueError(f"info must be a mapping, got {info!r}")
        self.lengths, self.stiffness, self.phi0 = l, k, p0
        self.tip_offset, self.base_length = tip_offset, base_length
        self.info = dict(info or {})
        self._par = np.concatenate([l, k, p0, [self.tip_offset, self.base_length]])
        self._maps: dict = {}

    # -- basic quantities --------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Number of joints n."""
        return self.lengths.size

    @property
    def total_length(self) -> float:
        """l0 + Σ l_i (mm)."""
        return self.base_length + float(self.lengths.sum())

    @property
    def parameters(self) -> np.ndarray:
        """The parameter vector [l, k, φ0, φ_{n+1}, l0] fed to :func:`chain_functions`."""
        return self._par.copy()

    def function(self, name):
        """The chain Function ``name`` of :func:`chain_functions` for this DoF."""
        return chain_functions(self.dof)[name]

    def mapped(self, name, N):
        """The chain Function ``name`` over N columns with the parameters fixed (cached per N)."""
        key = (name, N)
        f = self._maps.get(key)
        if f is None:
            base = self.function(name)
            n_in = base.n_in()
            f = base.map(N, "serial")
            self._maps[key] = f = (f, n_in)
            if len(self._maps) > 32:
                self._maps.pop(next(iter(self._maps)))
        return f

    def call(self, name, phi, w=None):
        """Evaluate the chain Function ``name`` of :func:`chain_functions` at φ (n,) or a batch (N×n).

        Returns ``(out, single, N)``: the raw output (columns per configuration), whether φ was one
        configuration, and the batch size. ``w`` is one wrench or one per configuration.
        """
        phi = np.asarray(phi, dtype=float)
        single = phi.ndim == 1
        P = np.atleast_2d(phi)
        if P.shape[1] != self.dof:
            raise ValueError(f"phi must have {self.dof} entries per configuration, got shape {phi.shape}")
        N = P.shape[0]
        if N == 0:  # CasADi cannot map over zero columns: an empty batch has an empty result
            base = self.function(name)
            return np.zeros((base.size1_out(0), 0)), single, 0
        f, n_in = self.mapped(name, N)
        par = np.repeat(self._par[:, None], N, axis=1)
        if w is None:
            out = f(P.T, par)
        else:
            W = np.atleast_2d(np.asarray(w, dtype=float))
            if W.shape == (1, 3) and N > 1:
                W = np.repeat(W, N, axis=0)
            out = f(P.T, W.T, par)
        return np.asarray(out), single, N

    def _rows(self, phi):
        """(φ as an N×n float array, whether it was one configuration)."""
        P = np.asarray(phi, dtype=float)
        single = P.ndim == 1
        P = np.atleast_2d(P)
        if P.ndim != 2 or P.shape[1] != self.dof:
            raise ValueError(f"phi must have {self.dof} entries per configuration, got shape {np.shape(phi)}")
        return P, single

    def tip(self, phi) -> np.ndarray:
        """Tip pose p̂ = [x̂_n, ŷ_n, θ̂_{n+1}] of Eq. (6): (3,) or (N, 3).

        Evaluated in closed form, O(n) per configuration (:mod:`prbcas.planar.chain.closed_form`; the tests
        compare it with the symbolic ``fk`` of :func:`chain_functions`).
        """
        P, single = self._rows(phi)
        out = chain_arrays(self).tip(np.cumsum(P, axis=1))
        return out[0] if single else out

    def joints(self, phi) -> np.ndarray:
        """Points of the chain [base, (end of rigid base), joints 2..n, tip] as rows (x, y) (mm): (n+2, 2)."""
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.dof,):
            raise ValueError(f"phi must have {self.dof} entries, got shape {phi.shape}")
        return np.asarray(self.function("joints")(phi, self._par)).T

    def jacobian(self, phi) -> np.ndarray:
        """J = ∂p̂/∂φ (3×n), or (N, 3, n) for a batch: reverse cumulative sums, O(n)
        (:mod:`prbcas.planar.chain.closed_form`; equal to the AD Jacobian of :func:`chain_functions`)."""
        P, single = self._rows(phi)
        J = chain_arrays(self).jacobian(np.cumsum(P, axis=1))
        return J[0] if single else J

    def torques(self, phi, wrench) -> np.ndarray:
        """Joint torques τ = J(φ)ᵀw of Eq. (7): (n,) or (N, n), in closed form, O(n) per row."""
        P, single = self._rows(phi)
        W = np.atleast_2d(np.asarray(wrench, dtype=float))
        if W.shape == (1, 3):
            W = np.repeat(W, P.shape[0], axis=0)
        if W.shape != (P.shape[0], 3):
            raise ValueError(f"wrench must be one [fx, fy, m] or one per configuration, got shape {np.shape(wrench)}")
        out = chain_arrays(self).torques(np.cumsum(P, axis=1), W)
        return out[0] if single else out

    def equilibrium(self, wrench, guess=None, options: ChainOptions | None = None) -> Equilibrium:
        """Deflected joint angles under tip wrench(es): K(φ − φ0) = J(φ)ᵀw, stable.

        Which equilibrium: the stable one of lowest potential energy among those reached by load
        continuation from the no-load pose φ0 and by Newton from ``guess`` (default φ0); Newton's
        is kept unless the continuation's has lower energy
        (:func:`prbcas.planar.chain.equilibrium.solve_equilibrium`). ``success`` means residual within
        ``options.residual_tol`` *and* stable; ``status`` says how it was reached, or why not.

        Parameters
        ----------
        wrench : array_like (3,) or (N, 3), or LoadSet
        guess : array_like (n,) or (N, n), optional
        options : ChainOptions, optional

        Returns
        -------
        Equilibrium
        """
        return solve_equilibrium(self, wrench, guess, options or ChainOptions())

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

    # -- serialisation -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain data (JSON-ready) describing the model; :meth:`from_dict` inverts it exactly."""
        return {
            "dof": self.dof,
            "lengths": self.lengths.tolist(),
            "stiffness": self.stiffness.tolist(),
            "phi0": self.phi0.tolist(),
            "tip_offset": self.tip_offset,
            "base_length": self.base_length,
            "units": {"lengths": "mm", "stiffness": "N*mm/rad", "phi0": "rad", "tip_offset": "rad",
                      "base_length": "mm"},
            "info": self.info,
        }

    #: Keys of :meth:`to_dict`, keys a model file may carry beside them, and the units of a model.
    DICT_KEYS, PROVENANCE_KEYS, UNITS = DICT_KEYS, PROVENANCE_KEYS, UNITS

    @staticmethod
    def check_stiffness_range(stiffness) -> None:
        """Refuse joint stiffness outside the accepted range (:func:`.model_data.check_stiffness_range`)."""
        check_stiffness_range(stiffness)

    @classmethod
    def from_dict(cls, data: dict) -> PRBModel:
        """Build a model from :meth:`to_dict` output (or the JSON document written by ``prbcas fit``).

        Strict (:func:`prbcas.planar.chain.model_data.check_model_data`): every key must be one of
        :attr:`DICT_KEYS` or :attr:`PROVENANCE_KEYS`; ``lengths``, ``stiffness`` and ``phi0`` flat
        lists of numbers with one entry per joint and at most :data:`prbcas.core.limits.MAX_DOF` joints;
        ``units``, if given, those of :attr:`UNITS`; stiffness within :meth:`check_stiffness_range`.

        Raises
        ------
        ValueError
            Naming the offending key.
        """
        check_model_data(data)
        model = cls(data["lengths"], data["stiffness"], data["phi0"], data.get("tip_offset", 0.0),
                    data.get("base_length", 0.0), data.get("info"))
        if "dof" in data:
            dof = data["dof"]
            if isinstance(dof, bool) or not isinstance(dof, numbers.Integral) or dof != model.dof:
                raise ValueError(f"dof must be the integer {model.dof} (the number of lengths given), got {dof!r}")
        return model

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON with sorted keys."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    def __repr__(self) -> str:
        return (f"PRBModel(dof={self.dof}, lengths={np.round(self.lengths, 6).tolist()}, "
                f"stiffness={np.round(self.stiffness, 6).tolist()} N·mm/rad)")
