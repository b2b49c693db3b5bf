"""The fast estimator: a fitted PRB chain fitted to the observed points, then the wrench from its springs.

Two stages, both small and smooth, so that a fixed sensor layout freezes into one CasADi Function
(and C code) a controller can call:

1. **chain fit**: the joint angles φ̂ (and the chord length of each link, a nuisance parameter:
   Algorithm 2 puts the joints *on* the curve, so a link's chord is shorter than its arc) minimising
   Σ_i |(p_i − p̂(s_i; φ, c))/σ_i|², with p̂(s) the marker placed on its link at the same fraction
   of the link's arc, plus its offset from the chord at the unloaded shape (the model's own
   representation error there, :mod:`.prb_chain`): the fit compares the member's displacement from
   its unloaded shape with the chain's, and the unloaded member gives back φ0 and a zero wrench.
   Gauss-Newton from the unloaded chain, in NumPy (O(m·n) per iteration, no CasADi call). With one
   marker at the end of each link this is exactly the inverse kinematics of Eq. (10);
2. **wrench**: the least-squares solution of the chain's equilibrium K(φ̂ − φ0) = J(φ̂)ᵀw (Eq. 7),
   ŵ = (J Jᵀ)⁻¹ J K (φ̂ − φ0), exact for n = 3 (J square) and the 2-norm fit for n > 3, as
   :meth:`PRBModel.estimate_wrench`.

The data-only covariance is the delta method, C0 = G Σ Gᵀ with G = dŵ/dy through the two stages
(the chain fit differentiated through its optimality condition with the exact Hessian, at the fitted
φ̂). It describes the noise of this estimator, not its bias: the chain is an approximation of the
member, so its estimate has a model error that no noise level removes (the study measures both).
What is reported follows the rule of :mod:`.prior`, as for the continuum estimator: (ŵ, C0) when the
data resolve every component within the load range, otherwise the MAP combination of ŵ ~ N(w, C0)
with the prior N(0, diag(R)²) (:func:`.prior.combine_with_prior`) and its posterior covariance. No
component is held. The exported C function (:func:`export_estimator`) evaluates the same rule.

Points with known arc lengths only: a chain has no curvature to compare with a fibre's, and no
continuous arc length along which to project a point of unknown s without the continuum model.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..core.checks import real_array
from ..core.status import Status
from ..planar.chain import PRBModel
from . import prb_chain
from .observations import Observations, check_sigma
from .prior import check_load_range, combine_with_prior, prior_of, resolved, rule_note
from .result import RCOND, WrenchEstimate, misfit_note

#: Gauss-Newton iterations of the chain fit unrolled into the exported Function.
EXPORT_ITERATIONS = 8
#: Chain fit converged when the joint-angle step is below this (rad).
PHI_TOL = 1e-13
#: The member's unloaded shape replaces the model's own picture of it (:func:`.prb_chain.reference_of_model`)
#: where the two differ by more than this fraction of the member's length.
REFERENCE_TOL = 1e-9


class PRBEstimator:
    """The two-stage PRB estimator for one fitted model and one layout of point sensors (s known).

    Parameters
    ----------
    model : PRBModel
    point_s : array_like (m,)
        Arc lengths of the observed points (mm).
    sigma : float or array_like (m,), optional
        Point noise (mm) weighting the chain fit. None: unit weights, and the noise level is
        estimated from the fit residual (possible with more markers than one per link).
    load_range : array_like (3,), optional
        The load range R of the rule of :mod:`.prior` (N, N, N·mm); default π²/4 times the chain's
        natural wrench scales (:func:`wrench_scales_of_chain`).
    beam : Beam, optional
        The member: its unloaded shape places the markers off the joints (:mod:`.prb_chain`). None:
        the model's own picture of the unloaded member (circular arcs between its joints), exact for
        a member of constant curvature per link or a straight one;
        :func:`prbcas.estimate_wrench_from_shape` always passes the member.

    Attributes
    ----------
    chain : prb_chain.MarkerChain
        The chain fit's kinematics (NumPy).
    function : casadi.Function
        ``prb_wrench_estimator(y) → (w, phi, step)``: observations y = [x_1..x_m, y_1..y_m] (mm) →
        wrench (3) by the rule of :mod:`.prior`, fitted joint angles (n) and the size of the last
        Gauss-Newton step (rad), with :data:`EXPORT_ITERATIONS` iterations from the unloaded chain:
        what :func:`export_estimator` writes as C (built on first use). With one marker at the end of
        each link (``at_joints``) the chain fit is the closed-form inverse kinematics of Eq. (10) and
        ``step`` is 0.
    function_full : casadi.Function
        ``prb_wrench_estimator_full(y) → (w, phi, step, cov, observable, prior, w_data)``: the same with
        the covariance (3×3), the resolved flags (1/0), whether the prior was used (1/0) and the
        data-only estimate.
    """

    def __init__(self, model: PRBModel, point_s, sigma=None, load_range=None, beam=None):
        if not isinstance(model, PRBModel):
            raise ValueError(f"method='prb' needs a fitted PRBModel as model, got {type(model).__name__}")
        self.model = model
        self.point_s = real_array(point_s, "point_s must be arc lengths (mm)").ravel()
        if not np.isfinite(self.point_s).all():
            raise ValueError("point_s must be finite arc lengths (mm)")
        m, n = self.point_s.size, model.dof
        sig = prb_chain.joint_arcs(model)
        tol = 1e-9 * model.total_length
        link, _, on_base = prb_chain.marker_links(model, self.point_s)
        seen = np.unique(link[~on_base])
        if seen.size < n:
            raise ValueError(f"the PRB chain fit needs a point sensor in every one of the {n} segments "
                             f"(arc lengths ({', '.join(f'{v:g}' for v in sig[1:])}] mm); "
                             f"segments {sorted(set(range(1, n + 1)) - set((seen + 1).tolist()))} have none")
        self.noise_given = sigma is not None
        sg = np.ones(m) if sigma is None else check_sigma(sigma, m, "sigma")
        self.sigma = np.concatenate([sg, sg])
        self.scales = wrench_scales_of_chain(model)
        self.load_range = check_load_range(load_range, self.scales)
        chords, offsets = member_reference(model, self.point_s, beam)
        self.chain = prb_chain.MarkerChain(model, self.point_s, self.sigma, chords, offsets)
        self.q0 = self.chain.q0
        # One marker at the end of each link: the fit is exact and in closed form, the inverse
        # kinematics of Eq. (10) (atan2 of each chord), so nothing is iterated.
        self.at_joints = m == n and np.allclose(self.point_s, sig[1:], rtol=0, atol=tol)
        self._frozen = self._symbolic = None

    @property
    def symbolic(self) -> dict:
        """The CasADi Functions of the chain fit and the wrench (:mod:`.prb_symbolic`), built on first use."""
        if self._symbolic is None:
            from .prb_symbolic import symbolic_functions

            self._symbolic = symbolic_functions(self)
        return self._symbolic

    @property
    def function(self):
        return self._frozen_functions()[0]

    @property
    def function_full(self):
        return self._frozen_functions()[1]

    def _frozen_functions(self):
        if self._frozen is None:
            from .export import frozen_functions

            self._frozen = frozen_functions(self)
        return self._frozen

    def fit_chain(self, y, max_iter: int = 50):
        """Fitted [φ, chords], iterations and convergence of the chain fit to observations y (2m,)."""
        if self.at_joints:
            return prb_chain.inverse_kinematics(self.model, y)[0], 1, True
        return self.chain.fit(y, max_iter, PHI_TOL)

    def _sensitivity(self, q, y):
        """dφ̂/dy (n × 2m)."""
        if self.at_joints:
            return prb_chain.inverse_kinematics(self.model, y)[1]
        return self.chain.sensitivity(q, y)

    def data_estimate(self, q, y, noise_given: bool):
        """The two-stage estimate at the fitted q: (w0, C0, informed rows, σ̂ factor or None, dof, residual).

        ``informed`` spans the wrench directions J(φ̂) determines (rank); w0 and C0 are zero along
        the others. C0 is inf when no noise level was given and no marker is redundant.
        """
        n = self.model.dof
        phi = q[:n]
        w0, dw_dphi, J = prb_chain.wrench(self.model, phi)
        D = self.scales
        sv, Vt = np.linalg.svd((J * D[:, None]).T)[1:]
        informed = Vt[sv > RCOND * sv[0]] if np.isfinite(sv).all() and sv[0] > 0 else np.zeros((0, 3))
        if informed.shape[0] < 3:  # least squares for the informed directions only, zero along the others
            w0, dw_dphi = (prb_chain.wrench(self.model, phi, D[:, None] * informed.T)[:2] if informed.shape[0]
                           else (np.zeros(3), np.zeros((3, n))))
        res = self.chain.residual(q, y)
        dof = res.size - 2 * n
        factor = None
        if not noise_given and dof > 0:
            factor = float(np.sqrt(res @ res / dof))  # σ̂² = RSS/(2m − 2n) in units of the weights
        G = dw_dphi @ self._sensitivity(q, y)
        if not noise_given and factor is None:
            C0 = np.full((3, 3), np.inf)
        else:
            sigma = self.sigma * (1.0 if factor is None else factor)
            C0 = (G * sigma[None, :] ** 2) @ G.T
        return w0.ravel(), C0, informed, factor, dof, res

    def estimate(self, y, noise_given: bool | None = None, load_range=None) -> WrenchEstimate:
        """The wrench from observations y = [x (m), y (m)] by the rule of :mod:`.prior`.

        ``noise_given`` (default: whether ``sigma`` was given) says whether the weights are the noise
        level; ``load_range`` overrides the estimator's.
        """
        noise_given = self.noise_given if noise_given is None else bool(noise_given)
        R = self.load_range if load_range is None else check_load_range(load_range, self.scales)
        y = np.asarray(y, dtype=float).ravel()
        q, it, ok = self.fit_chain(y)
        w0, C0, informed, factor, dof, res = self.data_estimate(q, y, noise_given)
        unknown_noise = not noise_given and factor is None  # an exact fit leaves nothing to estimate σ from
        prior = None
        null = _orthogonal_complement(informed)
        data_cov = C0.copy()
        moved = (null ** 2).sum(axis=0) >= 0.1
        data_cov[moved, :] = np.nan
        data_cov[:, moved] = np.nan
        data_cov[moved, moved] = np.inf
        if unknown_noise:
            w, cov = w0, np.full((3, 3), np.inf)
        elif resolved(np.sqrt(np.diag(data_cov)), R).all():
            w, cov = w0, C0
        else:
            prior = prior_of(R)
            w, cov = combine_with_prior(w0, C0, R, self.scales, informed)
        observable = resolved(np.sqrt(np.diag(cov)), R)
        scale = 1.0 if factor is None else factor
        residual = float(np.sqrt(res @ res / res.size)) / scale if res.size else np.nan
        status = ("chain fit converged" if ok else "chain fit did not converge") + f" in {it} iterations"
        if unknown_noise:
            status += "; no noise level given and no redundant marker: covariance unknown (inf)"
        else:
            status += rule_note(prior, observable, R)
        if noise_given:
            status += misfit_note(float(res @ res), dof)
        sigma_hat = None if factor is None else factor * float(self.sigma[0])
        success = bool(ok and np.isfinite(w).all())
        return WrenchEstimate(np.asarray(w, float), cov, residual, success,
                              Status.SUCCESS if success else Status.MAX_ITERATIONS, it, observable, "prb",
                              self.point_s.copy(), not noise_given, q[:self.model.dof], message=status,
                              prior=prior, load_range=R, sigma_hat=sigma_hat)


def _orthogonal_complement(basis: np.ndarray) -> np.ndarray:
    """Rows spanning the complement in R³ of the rows of ``basis`` (k×3, orthonormal)."""
    if basis.shape[0] == 0:
        return np.eye(3)
    _, s, Vt = np.linalg.svd(basis)
    return Vt[basis.shape[0]:]


def wrench_scales_of_chain(model: PRBModel) -> np.ndarray:
    """Natural wrench scales of a chain: (k̄/L², k̄/L², k̄/L) with k̄ the mean joint stiffness·l."""
    L = model.total_length
    EI = float(np.mean(model.stiffness * model.lengths))
    return np.array([EI / L**2, EI / L**2, EI / L])


#: Unloaded marker positions per member and arc lengths, dropped with the member.
_UNLOADED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: PRBEstimators per model (dropped with it) and (parameters, layout, σ, load range, reference).
_ESTIMATORS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _unloaded_points(beam, arcs: np.ndarray) -> np.ndarray:
    """The member's unloaded centreline at ``arcs`` (len × 2, mm), cached per member."""
    per_beam = _UNLOADED.setdefault(beam, {})
    key = arcs.tobytes()
    pts = per_beam.get(key)
    if pts is None:
        from ..planar.solve import solve_beam

        sol = solve_beam(beam, np.zeros(3))
        if not sol.success:
            raise ValueError(f"the member's unloaded shape could not be solved ({sol.message}): the PRB estimator "
                             "places the markers on it")
        pts = sol.shape(np.clip(arcs, 0.0, beam.length))[:, :2]
        if len(per_beam) >= 16:
            per_beam.pop(next(iter(per_beam)))
        per_beam[key] = pts
    return pts


def member_reference(model, point_s: np.ndarray, beam=None):
    """Unloaded chords c⁰ and marker offsets e (:mod:`.prb_chain`): the model's own picture of the unloaded
    member, or the member's unloaded shape where ``beam`` is given and the picture misses it by more than
    :data:`REFERENCE_TOL`·S (so the estimate depends on the model and the layout only wherever it can)."""
    own = prb_chain.reference_of_model(model, point_s)
    if beam is None:
        return own
    sig = prb_chain.joint_arcs(model)
    pts = _unloaded_points(beam, np.concatenate([sig, point_s]))
    given = prb_chain.reference_of_points(model, point_s, pts[:sig.size], pts[sig.size:])
    tol = REFERENCE_TOL * beam.length
    if np.max(np.abs(own[0] - given[0])) <= tol and np.max(np.abs(own[1] - given[1]), initial=0.0) <= tol:
        return own
    return given


def cached_estimator(model, point_s, sigma, load_range=None, beam=None) -> PRBEstimator:
    """The :class:`PRBEstimator` of these arguments, built once and kept with the model (at most 16 per model)."""
    if not isinstance(model, PRBModel):
        return PRBEstimator(model, point_s, sigma, load_range=load_range, beam=beam)
    ps = np.asarray(point_s, dtype=float).ravel()
    scales = wrench_scales_of_chain(model)
    R = None if load_range is None else check_load_range(load_range, scales)
    key = (model.parameters.tobytes(), repr(model.info.get("joint_arc_lengths")), ps.tobytes(),
           None if sigma is None else np.asarray(sigma, dtype=float).tobytes(),
           None if R is None else R.tobytes(), None if beam is None else id(beam))
    per_model = _ESTIMATORS.setdefault(model, {})
    entry = per_model.get(key)
    if entry is None or (beam is not None and entry[1]() is not beam):  # an id reused by another member
        entry = (PRBEstimator(model, ps, sigma, load_range=R, beam=beam),
                 weakref.ref(beam) if beam is not None else type(None))
        if len(per_model) >= 16:
            per_model.pop(next(iter(per_model)))
        per_model[key] = entry
    return entry[0]


def estimate_prb(model, obs: Observations, beam=None, load_range=None) -> WrenchEstimate:
    """``method="prb"`` of :func:`prbcas.estimate_wrench_from_shape` (the estimator cached per model and layout)."""
    if model is None:
        raise ValueError("method='prb' needs a fitted PRB model: model=prbcas.fit_prb(beam, loads, dof=n)")
    if len(obs.curvatures) or obs.point_s is None or not len(obs.points):
        raise ValueError("method='prb' estimates from points with known arc lengths s only; use "
                         "method='continuum' for curvatures or points of unknown s")
    if not isinstance(model, PRBModel):
        raise ValueError(f"method='prb' needs a fitted PRBModel as model, got {type(model).__name__}")
    if beam is not None and abs(model.total_length - beam.length) > 1e-6 * beam.length:
        raise ValueError(f"the model's length {model.total_length:g} mm differs from the member's {beam.length:g} mm")
    est = cached_estimator(model, obs.point_s, obs.sigma, load_range=load_range, beam=beam)
    return est.estimate(obs.vector(), noise_given=obs.noise_given)


def export_estimator(model: PRBModel, point_s, out_dir, sigma=None, name: str = "prb_wrench_estimator",
                     load_range=None, beam=None) -> dict:
    """Write the frozen PRB estimator of a sensor layout as CasADi and C: see :func:`.export.export_estimator`."""
    from .export import export_estimator as _export

    return _export(model, point_s, out_dir, sigma=sigma, name=name, load_range=load_range, beam=beam)
