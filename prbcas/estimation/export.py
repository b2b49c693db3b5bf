"""The frozen PRB estimator: one CasADi Function (and C code) per sensor layout, with the rule of :mod:`.prior`.

The function a controller calls evaluates, for observations y = [x_1..x_m, y_1..y_m] (mm):

1. the chain fit: the closed-form inverse kinematics of Eq. (10) when the markers sit at the segment
   ends, otherwise :data:`.prb.EXPORT_ITERATIONS` Gauss-Newton iterations from the unloaded chain, with the
   markers placed on the links as :mod:`.prb_chain` places them (their unloaded offsets frozen in);
2. the data-only wrench w0 = (J Jᵀ)⁻¹ J K (φ̂ − φ0) (Eq. 7) and its delta-method covariance
   C0 = G Σ Gᵀ, G = dw0/dy through the fit's optimality condition (with σ̂² = RSS/(2m − 2n) in place
   of σ² when the estimator was built without σ);
3. the rule of :mod:`.prior` (:func:`.prior.rule_expression`): (w0, C0) when every sqrt(C0_jj) is at
   most RESOLVED_FRACTION·R_j, otherwise the MAP combination with the prior N(0, diag(R)²) and its
   posterior covariance. No component is held.

It is what :meth:`.prb.PRBEstimator.estimate` computes, with two limits of a branch-free function:
J(φ̂) must have full rank (a chain with all links exactly collinear has no axial information and
gives NaN; the Python estimator then uses the informed directions only), and the chain fit runs a
fixed number of iterations (check ``step``). Built without σ and with one marker per segment (no
redundant marker), there is no noise level: the function returns w0 with an infinite covariance and
no component resolved, as the Python estimator does.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

from .prior import rule_expression

_FULL_OUTPUTS = ["w", "phi", "step", "cov", "observable", "prior", "w_data"]


def _chain_fit(est, y):
    """Symbolic (q̂, last step, dq̂/dy) of the chain fit of a :class:`.prb.PRBEstimator`."""
    n = est.model.dof
    sym = est.symbolic
    if est.at_joints:
        q = sym["ik"](y)
        return q, ca.MX(0), sym["sensitivity"](q, y)
    from .prb import EXPORT_ITERATIONS

    # MX with a QR solve per step keeps the generated C small (an SX solve expands O(n³) terms).
    q, last = ca.MX(ca.DM(est.chain.q0)), None
    for _ in range(EXPORT_ITERATIONS):
        M, g = sym["normal"](q, y)
        last = -ca.solve(M, g, "qr")
        q = q + last
    Hqq, Hqy = sym["hessians"](q, y)
    return q, ca.norm_inf(last), -ca.solve(Hqq, Hqy, "qr")[:n, :]


def frozen_functions(est):
    """``(function, function_full)`` of a :class:`.prb.PRBEstimator` (see its Attributes)."""
    m2 = 2 * est.point_s.size
    n = est.model.dof
    y = ca.MX.sym("y", m2)
    q, step, dphi_dy = _chain_fit(est, y)
    phi = q[:n]
    w0, dw_dphi, _ = est.symbolic["wrench"](phi)
    G = ca.mtimes(dw_dphi, dphi_dy)
    var = ca.DM(est.sigma**2)
    dof = m2 - 2 * n
    if not est.noise_given and dof <= 0:  # no noise level: w0, infinite covariance, nothing resolved
        w, C, observable, prior = w0, ca.MX(ca.DM.inf(3, 3)), ca.MX(ca.DM.zeros(3)), ca.MX(0)
    else:
        if not est.noise_given:
            res = est.symbolic["residual"](q, y)
            var = var * (ca.dot(res, res) / dof)
        C0 = ca.mtimes(G * ca.repmat(var.T, 3, 1), G.T)
        w, C, observable, prior = rule_expression(w0, C0, est.load_range, est.scales)
    base = "prb_wrench_estimator"
    f = ca.Function(base, [y], [w, phi, step], ["y"], ["w", "phi", "step"])
    full = ca.Function(base + "_full", [y], [w, phi, step, C, observable, prior, w0], ["y"], _FULL_OUTPUTS)
    return f, full


def export_estimator(model, point_s, out_dir, sigma=None, name: str = "prb_wrench_estimator",
                     load_range=None, beam=None) -> dict:
    """Write the frozen PRB estimator of a sensor layout as ``NAME.casadi`` and C code ``NAME.c``/``.h``.

    Parameters
    ----------
    model : PRBModel
    point_s : array_like (m,)
        Arc lengths of the markers (mm).
    out_dir : path
    sigma : float or array_like (m,), optional
        Marker noise (mm). None: estimated in the function from the fit residual (needs more markers
        than one per segment; otherwise the covariance is infinite and nothing is resolved).
    name : str
    load_range : array_like (3,), optional
        Load range R of the rule (N, N, N·mm); default π²/4 times the chain's natural wrench scales.
    beam : Beam, optional
        The member, whose unloaded shape places markers off the joints (:class:`.prb.PRBEstimator`).

    Returns
    -------
    dict
        Paths written: ``casadi``, ``c``, ``h``.

    Notes
    -----
    The C file holds two functions. ``NAME(y) → (w, phi, step)`` returns the wrench (3) by the rule
    of :mod:`.prior` (the maximum-likelihood wrench when the data resolve every component within
    the load range, otherwise the MAP estimate with the prior N(0, diag(R)²)), the joint angles (n)
    and the last chain-fit step (rad; check it is small). ``NAME_full(y) → (w, phi, step, cov,
    observable, prior, w_data)`` adds the covariance (3×3, column-major; the posterior one when
    ``prior`` is 1), the resolved flags (std_j <= RESOLVED_FRACTION·R_j, 1/0), whether the prior was
    used (1/0) and the data-only wrench. See :mod:`.export` for the limits of the frozen function.
    """
    from ..io.c_solve import mark_unused_parameters
    from .prb import PRBEstimator

    est = PRBEstimator(model, point_s, sigma, load_range=load_range, beam=beam)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    y = ca.MX.sym("y", 2 * est.point_s.size)
    f = ca.Function(name, [y], est.function.call([y]), ["y"], ["w", "phi", "step"])
    full = ca.Function(f"{name}_full", [y], est.function_full.call([y]), ["y"], _FULL_OUTPUTS)
    paths = {"casadi": out / f"{name}.casadi"}
    f.save(str(paths["casadi"]))
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    gen.add(f)
    gen.add(full)
    gen.generate(str(out) + "/")
    paths["c"], paths["h"] = out / f"{name}.c", out / f"{name}.h"
    # CasADi leaves some parameters unused: marked, so that gcc -Wall -Wextra compiles it without warnings
    paths["c"].write_text(mark_unused_parameters(paths["c"].read_text()))
    return {k: str(v) for k, v in paths.items()}

