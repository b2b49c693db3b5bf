"""Algorithm 2: PRB joints placed on the deformed continuum shape, stiffness in closed form.

For segment arc lengths l (equal, S/n, by default) the joints sit at arc lengths s_i = l_1 + … + l_i
on the continuum solution. For the no-load shape and for every load q:

1. the absolute segment angles θ̂_i = atan2(y_i − y_{i−1}, x_i − x_{i−1}) (Eq. 10), put on the branch
   of the continuum's tangent θ(s) (:func:`prbcas.planar.fit.joints.inverse_kinematics`);
2. the relative joint angles φ_1 = θ̂_1, φ_i = θ̂_i − θ̂_{i−1}, and Δφ^q = φ^q − φ^0;
3. the joint torques τ^q = J(φ^q)ᵀ w^q (Eq. 7) with J at the deflected configuration (step 9);

and then k_i = Σ_q τ_i^q Δφ_i^q / Σ_q (Δφ_i^q)² (Eq. 14), the minimiser of E_f (Eq. 11-13).

Link lengths (``links``)
------------------------
``"arc"`` (the paper's method): link i is as long as its segment's arc, l_i. A chord is shorter than
its arc, so the chain's no-load tip overshoots the continuum's along the member.
``"chord"``: link i is the chord of the *unloaded* centreline between the joints' arc positions,
c_i = |r0(s_i) − r0(s_{i−1})|. The joints are still placed at s_i on the deformed shape (Eq. 10),
the stiffness is refitted by Eq. (14) with the chord-link Jacobian, and the unloaded chain passes
through the unloaded centreline at every joint and at the tip. The model records ``links`` and the
joint arc lengths s_0..s_n (``info["joint_arc_lengths"]``), which :func:`prbcas.evaluate` uses.

Fit quality
-----------
Eq. (14) is, joint by joint, a least-squares line through the origin, τ_i ≈ k_i Δφ_i. Its relative
residual ρ_i = ‖τ_i − k_i Δφ_i‖ / ‖τ_i‖ (``info["relative_residual"]``) is 0 when the joint's torque
is exactly linear in its deflection over the loads and 1 when the spring explains none of it.
When max_i ρ_i > :data:`~prbcas.planar.fit.errors.POOR_FIT_RESIDUAL` the fit warns (:class:`FitWarning`)
and records ``info["fit_warning"]``.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence

import numpy as np

from ...core.status import Status
from .. import BatchSolution, Beam, Mesh
from ..chain import PRBModel
from ..chain.equilibrium import chain_arrays
from ..chain.member_loads import chain_length, load_torques
from ..solve import solution_for
from .errors import POOR_FIT_RESIDUAL, FitError, FitWarning
from .joints import check_dof, check_lengths, chord_joint_angles, chord_vectors, inverse_kinematics, joint_arc_lengths

#: The link-length rules of :func:`fit_prb` (module notes).
LINKS = ("arc", "chord")
#: A joint whose deflection |Δφ_i^q| stays below this (rad) for every load has only round-off of the
#: continuum solution and Eq. (10) to fit (about 1e-15 rad): its stiffness is undetermined.
STILL_JOINT_RAD = 1e-12


def check_links(links) -> str:
    """``links``: ``"arc"`` (the paper's, l_i = arc length) or ``"chord"`` (unloaded chords)."""
    if not isinstance(links, str) or links not in LINKS:
        raise ValueError(f"links must be one of {', '.join(repr(k) for k in LINKS)}, got {links!r}")
    return links


def fit_prb(beam: Beam, loads=None, dof=3, lengths=None, solution: BatchSolution | None = None,
            mesh: Mesh | None = None, links: str = "arc"):
    """Fit n-DoF PRB model(s) by the decoupled method (Algorithm 2, Eq. 9-14).

    Parameters
    ----------
    beam : Beam
    loads : LoadSet
        The loading conditions w^q; may be omitted when ``solution`` is given.
    dof : int or sequence of int
        DoF n. A sequence returns one model per entry, all from the same continuum solves.
    lengths : array_like, optional
        Segment arc lengths (mm) summing to S (only with an int ``dof``); default equal, S/n. They
        place the joints; with ``links="chord"`` the links are the chords between those joints.
    solution : BatchSolution, optional
        Precomputed continuum solutions of ``beam`` under ``loads``, reused as they are.
    mesh : Mesh, optional
        Collocation mesh for the continuum solves when ``solution`` is not given.
    links : {"arc", "chord"}
        Link lengths: the segments' arc lengths (default, the paper's) or the unloaded chords
        between the joints (module notes).

    Returns
    -------
    PRBModel or list of PRBModel
        ``model.info`` records the method, ``status`` (a :class:`prbcas.Status` value: ``"success"``),
        ``converged`` (True), ``iterations`` (0: Eq. 14 is a closed form) and ``n_unknowns`` (n), as
        Algorithm 1's :func:`~prbcas.fit_prb_coupled` does, ``links``, ``joint_arc_lengths`` (s_0..s_n, mm), the
        number of loads used and of loads left out because their continuum solve failed, E_f
        (Eq. 11, mean over the loads), the per-joint ``relative_residual`` ρ_i of Eq. (14) and,
        for a poor fit, ``fit_warning``.

    Raises
    ------
    ValueError
        For dof < 1, bad lengths, an unknown ``links`` or an empty load set.
    FitError
        (a ValueError) When every continuum solve failed, or Eq. (14) gives a joint an
        undetermined or non-positive stiffness.

    Warns
    -----
    FitWarning
        When max_i ρ_i > :data:`~prbcas.planar.fit.errors.POOR_FIT_RESIDUAL`.
    """
    links = check_links(links)
    if isinstance(dof, np.ndarray):
        dof = dof.tolist()
    if isinstance(dof, Sequence) and not isinstance(dof, str):
        dofs = [check_dof(n) for n in dof]
        if not dofs:
            raise ValueError("dof must be an integer >= 1 or a non-empty sequence of them")
        if len(set(dofs)) != len(dofs):
            raise ValueError(f"dof lists each DoF once, got {list(dof)!r}")
        if lengths is not None:
            raise ValueError("lengths can only be given with a single integer dof")
        many = True
    else:
        dofs, many = [check_dof(dof)], False
    if lengths is not None:
        check_lengths(lengths, dofs[0], beam.length)
    sol = solution_for(beam, loads, solution, mesh)
    ok = sol.success
    if not ok.any():
        statuses = sorted(set(map(str, sol.status)))[:3]
        raise FitError(f"all {len(sol)} continuum solves failed (status: {'; '.join(statuses)}); nothing to fit")
    good = sol.converged() if not ok.all() else sol
    models = [_fit_one(beam, good, n, lengths if not many else None, sol.n_failed, links) for n in dofs]
    for model in models:
        if "fit_warning" in model.info:
            warnings.warn(model.info["fit_warning"], FitWarning, stacklevel=2)
    return models if many else models[0]


def _fit_one(beam: Beam, sol: BatchSolution, n: int, lengths, n_failed: int, links: str) -> PRBModel:
    t0 = time.perf_counter()
    s = joint_arc_lengths(check_lengths(lengths, n, beam.length))
    s[-1] = beam.length  # the cumulative sum may round past S
    model = fit_shapes(s, sol.unloaded.shape(s), sol.shape(s), float(sol.unloaded.tip[2]), sol.loads, links,
                       beam.length)
    model.info["n_failed"] = int(n_failed)
    model.info["fit_time"] = time.perf_counter() - t0
    return model


def fit_shapes(s: np.ndarray, unloaded: np.ndarray, shapes: np.ndarray, tip_angle0: float, loads, links: str,
               length: float) -> PRBModel:
    """Algorithm 2 from the continuum's shapes at the joint arcs: Eq. (10) IK, Eq. (14) stiffness.

    Parameters
    ----------
    s : ndarray (n+1,)
        Joint arc lengths s_0 = 0, ..., s_n = S (mm).
    unloaded : ndarray (n+1, 3)
        The no-load shape (x, y, θ) at ``s``.
    shapes : ndarray (N, n+1, 3)
        The shapes under the loads.
    tip_angle0 : float
        The continuum's no-load tip angle (rad).
    loads : LoadSet
        The loads; with loads along the member, the joint torques of Eq. (14) are those of all loads,
        τ_i = Σ_j J_i(s_j)ᵀ w_j + ∫ J_i(s)ᵀ q(s) ds (:func:`prbcas.planar.chain.member_loads.load_torques`).
    links : {"arc", "chord"}
    length : float
        The member's arc length S (mm).
    """
    n = s.size - 1
    phi0 = inverse_kinematics(unloaded)
    tip_offset = float(tip_angle0 - phi0.sum())
    if links == "arc":
        l = np.diff(s)
    else:  # the chords of the unloaded centreline between consecutive joints
        l = np.hypot(*np.diff(unloaded[:, :2], axis=0).T)
        if (l <= 1e-12 * length).any():
            bad = np.flatnonzero(l <= 1e-12 * length) + 1
            raise FitError(f"the unloaded centreline closes on itself over segments {bad.tolist()}: their chords "
                           "have zero length; use links='arc' or other segment lengths")
    provisional = PRBModel(l, np.ones(n), phi0, tip_offset)
    phi, tau = _angles_and_torques(provisional, shapes, loads, s)  # N×n each
    dphi = phi - phi0[None, :]
    k = eq14_stiffness(tau, dphi)
    sq = k[None, :] * dphi - tau
    np.square(sq, out=sq)  # the squared residuals of Eq. (11), once for ρ and E_f
    rho = np.sqrt(sq.sum(axis=0) / np.maximum((tau**2).sum(axis=0), np.finfo(float).tiny))
    N = phi.shape[0]
    info = {
        "method": "decoupled (Algorithm 2)",
        # the provenance keys of Algorithm 1 that apply to a closed form (Eq. 14 is solved exactly, once)
        "status": Status.SUCCESS.value,
        "converged": True,
        "iterations": 0,
        "n_unknowns": int(n),  # the stiffnesses k_i; the joint angles come from the continuum (Eq. 10)
        "links": links,
        "joint_arc_lengths": s.tolist(),
        "n_loads": int(N),
        "n_failed": 0,
        "E_f": float(sq.sum() / N),
        "relative_residual": rho.tolist(),
        "fit_time": 0.0,
    }
    if not loads.along.is_empty:
        info["loads_along_member"] = True
    if rho.max() > POOR_FIT_RESIDUAL:
        info["fit_warning"] = _poor_fit_message(n, rho, N, float(np.abs(shapes[:, -1, 2] - tip_angle0).max()))
    return PRBModel(l, k, phi0, tip_offset, info=info)


#: Loads per block of :func:`_angles_and_torques`: its temporaries (a few n-wide rows per load) stay in cache.
BLOCK = 256


def _angles_and_torques(provisional: PRBModel, shapes: np.ndarray, loads, s: np.ndarray):
    """φ^q by Eq. (10) and τ^q of Eq. (14) (N×n each): J(φ^q)ᵀ w^q for tip loads (Eq. 7), the torques of
    all loads with loads along the member.

    For tip loads the link directions θ_j = φ_1 + … + φ_j are those of the chords (Δx, Δy) the angles
    come from (Eq. 10), so their cosines and sines are Δx/r, Δy/r (no trigonometric call; equal to
    cos/sin of the summed angles to round-off, ~n·ε·|θ|); both are computed in blocks of
    :data:`BLOCK` loads (the same operations per load)."""
    if not loads.along.is_empty:
        phi = inverse_kinematics(shapes)
        layout = loads.along.layout(chain_length(s))
        return phi, load_torques(provisional, phi, layout, loads.along.parameters(loads.wrenches), sigma=s)
    chain, W = chain_arrays(provisional), loads.wrenches
    N, n = shapes.shape[0], shapes.shape[1] - 1
    phi, tau = np.empty((N, n)), np.empty((N, n))
    for a in range(0, N, BLOCK):
        block = shapes[a:a + BLOCK]
        dx, dy = chord_vectors(block)
        phi[a:a + BLOCK] = chord_joint_angles(dx, dy, block[..., 2])
        tau[a:a + BLOCK] = chain.torques_from_chords(dx, dy, W[a:a + BLOCK])
    return phi, tau


def eq14_stiffness(tau: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """k_i = Σ_q τ_i^q Δφ_i^q / Σ_q (Δφ_i^q)² (Eq. 14), the minimiser of E_f (Eq. 11-13).

    Parameters
    ----------
    tau, dphi : ndarray (N, n)
        Joint torques J(φ^q)ᵀw^q and deflections Δφ^q, one row per load.

    Raises
    ------
    FitError
        Naming the joints whose stiffness is undetermined (|Δφ_i^q| <= :data:`STILL_JOINT_RAD` for
        every q: only round-off, no deflection to fit) or non-positive, with what to change.
    """
    n = dphi.shape[1]
    num = (tau * dphi).sum(axis=0)
    den = (dphi**2).sum(axis=0)
    still = np.abs(dphi).max(axis=0) <= STILL_JOINT_RAD
    if still.any():
        bad = np.flatnonzero(still) + 1
        raise FitError(f"joints {bad.tolist()} never deflect under these loads: their stiffness is undetermined "
                       "by Eq. (14); give loads that bend the member there")
    k = num / den
    if (k <= 0).any():
        bad = np.flatnonzero(k <= 0) + 1
        raise FitError(
            f"Eq. (14) gives non-positive stiffness at joints {bad.tolist()} "
            f"({', '.join(f'{v:.4g}' for v in k[k <= 0])} N·mm/rad) of the {n}-DoF model: over the load set "
            "those joints deflect, on balance, against the torque the loads put on them (Σ τ_i Δφ_i <= 0), "
            "which no torsional spring does. The member bends more between two joints than one rigid "
            "link can follow (or the loads cross a buckled shape). Use more DoF or a narrower load range."
        )
    return k


def _poor_fit_message(n: int, rho: np.ndarray, n_loads: int, turn: float) -> str:
    worst = int(np.argmax(rho))
    return (f"the {n}-DoF fit represents the member poorly over its {n_loads} loads: at joint {worst + 1} "
            f"the spring misses {100 * rho[worst]:.0f}% of the joint torque (relative residual of Eq. 14 "
            f"> {100 * POOR_FIT_RESIDUAL:.0f}%; the tip turns up to {turn:.3g} rad from its no-load angle). "
            "Use more DoF or a narrower load range.")
