"""The PRB model (Fig. 2): segment lengths, joint stiffness, no-load angles, and what follows from them.

:class:`PRBModel` holds the parameters of an n-DoF chain and evaluates the symbolic Functions of
:mod:`prbcas.planar.chain.symbolic` (tip pose Eq. 5-6, exact Jacobian, torques τ = Jᵀw of Eq. 7), its
equilibrium (:mod:`prbcas.planar.chain.equilibrium`), the wrench estimate ŵ = J⁻ᵀKΔφ (below Eq. 16)
and the Cartesian compliance and stiffness (:mod:`prbcas.planar.chain.tip_statics`);
:meth:`PRBModel.to_dict` / :meth:`PRBModel.from_dict` are its plain-data form (the JSON model file).
"""

from __future__ import annotations

import json
import numbers

import numpy as np

from ...core.checks import real_array
from ...core.options import ChainOptions
from .equilibrium import Equilibrium, chain_arrays, solve_equilibrium
from .inertia import INERTIA_UNITS, chain_modes, inertia_from_data, with_inertia
from .model_data import DICT_KEYS, PROVENANCE_KEYS, UNITS, check_model_data, check_stiffness_range, finite_real
from .symbolic import chain_functions
from .tip_statics import TipStatics


def _positive_vector(values, n_expected, name):
    """``values`` as a flat float array of finite real numbers (``n_expected`` of them if given).

    Strings, booleans, complex numbers, None and other objects are refused in one line naming the
    argument (:func:`prbcas.core.checks.real_array`), not coerced by NumPy (``True`` would be 1)."""
    if isinstance(values, dict):
        raise ValueError(f"{name} must be a list of numbers, got {values!r}")
    v = real_array(values, f"{name} must be a list of numbers").ravel()
    if n_expected is not None and v.size != n_expected:
        raise ValueError(f"{name} must have {n_expected} entries (one per joint), got {v.size}")
    if not np.isfinite(v).all():
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    return v


class PRBModel(TipStatics):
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

    def equilibrium(self, wrench, guess=None, options: ChainOptions | None = None,
                    branch: str = "history", *, point_loads=None, distributed=None, obstacles=None) -> Equilibrium:
        """Deflected joint angles under tip wrench(es): K(φ − φ0) = J(φ)ᵀw, stable, on a branch rule.

        Which equilibrium (:mod:`prbcas.planar.chain.equilibrium` states the rules precisely):

        * ``branch="history"`` (default), no ``guess``: the stable branch continued from the unloaded
          pose φ0 along the proportional load λ·w, λ: 0 → 1;
        * ``branch="history"`` with ``guess``: the stable equilibrium Newton reaches from the guess;
          if it fails or ends unstable, the branch continued from the guess (from the load that holds
          it, :meth:`estimate_wrench`, along the straight load path to ``wrench``); then that from φ0.
          Solving a load history step by step with ``guess=`` the previous ``phi`` so follows the
          branch the member is on (hysteresis), as :func:`prbcas.solve_beam` with ``guess=`` does;
        * ``branch="lowest-energy"``: the stable equilibrium of lowest potential energy among those
          reached by Newton from ``guess`` (default φ0) and by the continuation from φ0.

        ``lower_energy_known`` flags the loads where a stable equilibrium of lower energy than the
        returned one was found (its energy in ``lower_energy``). ``success`` means residual within
        ``options.residual_tol`` *and* stable; ``status`` says how it was reached, or why not.

        Loads along the member (``point_loads``, ``distributed``, or those of a LoadSet) act at the chain
        points of their arcs (:mod:`prbcas.planar.chain.member_loads`); the equilibrium is then
        K(φ − φ0) = τ(φ) with the joint torques of all loads.

        Parameters
        ----------
        wrench : array_like (3,) or (N, 3), or LoadSet
        guess : array_like (n,) or (N, n), optional
            Joint angles to start from (e.g. the previous state of a load history).
        options : ChainOptions, optional
        branch : {"history", "lowest-energy"}
        point_loads : sequence of (s, fx, fy, m), or mapping, optional
            Point wrenches at arcs 0 < s <= S (one wrench: tuples; several: ``LoadSet``'s mapping form).
        distributed : pair (qx, qy), or (N, 2) array, optional
            Distributed force (N/mm), numbers or profiles of s.
        obstacles : sequence of prbcas.Point / Wall / Circle, optional
            Rigid frictionless obstacles the links (as segments) keep clear of, for one tip wrench: the
            result is then a :class:`prbcas.planar.chain.contact.ChainContactEquilibrium` with ``contacts``
            (:func:`prbcas.planar.chain.contact.chain_contact_equilibrium`, docs/contact.md); not combined
            with loads along the member or a branch rule.

        Returns
        -------
        Equilibrium
        """
        if obstacles is not None:
            if point_loads is not None or distributed is not None or branch != "history":
                raise ValueError("obstacles are not combined with point_loads, distributed or branch= on a chain; "
                                 "give the tip wrench and the obstacles alone")
            from .contact import chain_contact_equilibrium  # the contact module imports this one

            return chain_contact_equilibrium(self, wrench, obstacles, guess)
        return solve_equilibrium(self, wrench, guess, options or ChainOptions(), branch, point_loads, distributed)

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
        } | self._inertia_dict()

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
        inertia = inertia_from_data(data, model.dof)
        if inertia is not None:
            model.inertia = inertia
        return model

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON with sorted keys."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    def __repr__(self) -> str:
        return (f"PRBModel(dof={self.dof}, lengths={np.round(self.lengths, 6).tolist()}, "
                f"stiffness={np.round(self.stiffness, 6).tolist()} N·mm/rad)")

    # -- dynamics (prbcas.planar.chain.inertia) ------------------------------------------------------
    #: Link inertia (:class:`~prbcas.planar.chain.inertia.LinkInertia`): None for a static (massless) model.
    inertia = None

    def with_inertia(self, beam, linear_density, *, n_modes: int | None = None) -> PRBModel:
        """This model carrying link masses, centres and inertias; the statics are unchanged.

        ``n_modes=None``: lumped (each link carries its arc of the member); ``n_modes=q``: the lumping of
        an effective density fitted so that the chain's first q frequencies equal the continuum's
        (:func:`prbcas.modes`). See :mod:`prbcas.planar.chain.inertia`.

        Parameters
        ----------
        beam : Beam
            The member the model describes.
        linear_density : float, callable or str
            Its mass per length μ(s) (kg/m).
        n_modes : int, optional
            Fit the first ``n_modes`` frequencies (at most the DoF).
        """
        return with_inertia(self, beam, linear_density, n_modes)

    def modes(self, n: int = 3, *, wrench=None, return_shapes: bool = False):
        """The chain's first ``n`` natural frequencies (Hz) about φ0, or about its equilibrium under ``wrench``
        (:func:`prbcas.planar.chain.inertia.chain_modes`); needs :meth:`with_inertia`."""
        return chain_modes(self, n, wrench, return_shapes)

    def _inertia_dict(self) -> dict:
        """The inertia entries of :meth:`to_dict` (none for a model without inertia), with their units."""
        if self.inertia is None:
            return {}
        return self.inertia.to_dict() | {"units": {**UNITS, **INERTIA_UNITS}}
