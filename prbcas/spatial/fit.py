"""Algorithm 2 in 3D: spatial PRB joints placed on the deformed rod, stiffness in closed form.

For segment lengths l (equal, S/n, by default) the joints sit at arc lengths s_i = l_1 + … + l_i of
the continuum solution. For the no-load shape and every load q:

1. segment frames from the chords p(s_i) − p(s_{i−1}) plus the material twist: the rod's frame at
   the segment's mid arc length turned by the smallest rotation onto the chord
   (:func:`segment_frames`; in the plane, the chord angle of Eq. 10);
2. joint coordinates by inverse kinematics, φ_i = log(F_{i−1}ᵀ F_i) (the 3D Eq. 10), the rotation
   vector continued along the member so that it passes π as the planar joint angle does
   (:func:`continued_configuration`), and Δφ^q = φ^q − φ^0; the tip offset φ_{n+1} = log(F_nᵀ R(S))
   of the no-load shape, continued the same way;
3. joint torques τ^q = J(φ^q)ᵀ w^q (Eq. 7) with the exact 6 × 3n Jacobian at the deflected chain;

and then, per joint i and axis a (bending about d1, d2; twist), the least-squares stiffness of
Eq. (14): k_ia = Σ_q τ_ia^q Δφ_ia^q / Σ_q (Δφ_ia^q)². In-plane loads give φ = (0, φ_planar, 0) and
the planar τ, so k_i2 is exactly the planar fit's k_i.

An axis that no load deflects (twist under in-plane loads) has no stiffness by Eq. (14):
``undetermined="error"`` (default) refuses the fit; ``"continuum"`` sets it by the compliance over
the span between the midpoints of the segments the joint connects (for the base joint, from the clamp
to the first midpoint), k_ia = 1/∫ ds/K_a(s) (:func:`prbcas.spatial.stability.joint_stiffness`): what
Eq. (14) gives the fitted joints of a uniform rod on pure moments, 2EI/l_1 at the base and
2EI/(l_{i−1} + l_i) further on, where a chord turns by half the arc's angle at the base joint; it
lists the axes in ``model.info["undetermined"]``.
"""

from __future__ import annotations

import numbers
import time
from collections.abc import Sequence

import numpy as np

from ..core.limits import MAX_DOF
from ..core.mesh import Mesh
from .chain import SpatialPRBModel
from .loads import SpatialLoadSet
from .member import Rod
from .rotations import BASE_FRAME, continued_log, exp_np, log_so3, principal_log, rotation_angle, rotation_between
from .solve import RodBatchSolution, solve_rods
from .stability import joint_stiffness

AXES = ("bend_d1", "bend_d2", "twist")
UNDETERMINED = ("error", "continuum")


def _check_dof(dof) -> int:
    if isinstance(dof, bool) or not isinstance(dof, numbers.Integral) or not 1 <= dof <= MAX_DOF:
        raise ValueError(f"dof (number of joints) must be an integer in [1, {MAX_DOF}], got {dof!r}")
    return int(dof)


def check_lengths(lengths, n: int, S: float) -> np.ndarray:
    """``None`` (equal segments S/n) or n positive lengths (mm) summing to S."""
    if lengths is None:
        return np.full(n, S / n)
    try:
        l = np.asarray(lengths, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError("lengths must be numbers (mm)") from None
    if l.size != n or not np.isfinite(l).all() or (l <= 0).any():
        raise ValueError(f"lengths must be {n} positive finite numbers (mm), got {np.asarray(lengths).tolist()}")
    if abs(l.sum() - S) > 1e-9 * S:
        raise ValueError(f"lengths must sum to the rod length S = {S:g} mm, got {l.sum():.12g}")
    return l


#: Sub-steps per rod interval of the path along which joint coordinates are continued; doubled
#: (up to :data:`MAX_PATH_STEPS`) until no step turns the frame by more than :data:`PATH_STEP_ANGLE`.
PATH_STEPS, MAX_PATH_STEPS, PATH_STEP_ANGLE = 4, 4096, np.pi / 8
#: Sub-steps of the (smallest, below π) rotation between a mid-span material frame and its segment frame.
CHORD_STEPS = 4


def chain_configuration(sol, lengths: np.ndarray, S: float):
    """Joint coordinates (N, n, 3) of the continuum solution(s) at the joints of ``lengths``, and the
    last segment frames (N, 3, 3). ``sol`` is a RodBatchSolution or a RodSolution (module notes,
    :func:`continued_configuration`)."""
    phi, _, last = continued_configuration(sol, lengths, S)
    return phi, last


def continued_configuration(sol, lengths: np.ndarray, S: float):
    """Joint coordinates (..., n, 3), tip offsets (..., 3) and last segment frames (..., 3, 3), each
    rotation vector continued along the member (3D Eq. 10 past π).

    φ_i is a rotation vector of F_{i−1}ᵀF_i; which one (|φ| may pass π, as the planar joint angle
    may) is fixed by continuity along the path of frames P from F_{i−1} to F_i: the smallest rotation
    from F_{i−1} onto the rod's frame R at the mid arc length of segment i − 1 (the clamp for i = 1),
    R(s) along the rod to the mid arc length of segment i, and the smallest rotation onto F_i; φ_i is
    the rotation vector of F_{i−1}ᵀP continued from 0 (:func:`prbcas.spatial.rotations.continued_log`).
    In the plane this is the planar chord-angle difference exactly. The tip offset φ_{n+1} is the same
    from F_n to R(S).
    """
    s = np.concatenate([[0.0], np.cumsum(lengths)])
    s[-1] = S
    mid = 0.5 * (s[:-1] + s[1:])
    mid_frames = sol.frames(mid)
    frames = segment_frames(sol.shape(s), mid_frames)  # (..., n, 3, 3)
    nodes = np.concatenate([[0.0], mid, [S]])
    steps = PATH_STEPS
    while True:
        t = np.linspace(0.0, 1.0, steps + 1)
        arcs = nodes[:-1, None] + (nodes[1:] - nodes[:-1])[:, None] * t  # (n + 1, steps + 1)
        R = sol.frames(arcs.ravel()).reshape(frames.shape[:-3] + arcs.shape + (3, 3))
        turn = rotation_angle(np.swapaxes(R[..., :-1, :, :], -1, -2) @ R[..., 1:, :, :])
        if np.nan_to_num(turn, nan=0.0).max(initial=0.0) <= PATH_STEP_ANGLE:  # NaN rows: failed solves
            break
        if steps >= MAX_PATH_STEPS:
            raise ValueError("the rod's frame turns too fast between the joints to continue the joint rotations")
        steps *= 2
    lead = frames.shape[:-3]
    start = np.concatenate([np.broadcast_to(BASE_FRAME, lead + (1, 3, 3)), frames], axis=-3)  # F_0 … F_n
    end = np.concatenate([frames, R[..., -1:, -1, :, :]], axis=-3)  # F_1 … F_n, R(S)
    path = np.concatenate([_geodesic(start, R[..., 0, :, :]), R, _geodesic(R[..., -1, :, :], end)], axis=-3)
    psi = continued_log(np.swapaxes(start, -1, -2)[..., None, :, :] @ path)  # (..., n + 1, 3)
    return psi[..., :-1, :], psi[..., -1, :], frames[..., -1, :, :]


def _geodesic(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Frames A exp(t log(AᵀB)), t = 0 … 1 in :data:`CHORD_STEPS` steps: (..., CHORD_STEPS + 1, 3, 3)."""
    v = principal_log(np.swapaxes(A, -1, -2) @ B)
    t = np.linspace(0.0, 1.0, CHORD_STEPS + 1)[:, None]
    return A[..., None, :, :] @ exp_np(v[..., None, :] * t)


def segment_frames(points: np.ndarray, mid_frames: np.ndarray) -> np.ndarray:
    """Segment frames from chords plus the material twist (Algorithm 2 in 3D, step 1).

    The frame of segment i is the continuum's material frame at the segment's mid arc length,
    turned by the smallest rotation that takes its d3 onto the chord p(s_i) − p(s_{i−1}).

    Parameters
    ----------
    points : (..., n + 1, 3)
    mid_frames : (..., n, 3, 3)
    """
    chord = np.diff(points, axis=-2)
    chord /= np.linalg.norm(chord, axis=-1, keepdims=True)
    return rotation_between(mid_frames[..., :, 2], chord) @ mid_frames


def joint_coordinates(frames: np.ndarray) -> np.ndarray:
    """Principal rotation vectors φ_i = log(F_{i−1}ᵀ F_i), |φ_i| < π, of segment frames (..., n, 3, 3),
    F_0 the clamp (3D Eq. 10 without continuation; :func:`continued_configuration` continues past π)."""
    base = np.broadcast_to(BASE_FRAME, frames.shape[:-3] + (1, 3, 3))
    prev = np.concatenate([base, frames[..., :-1, :, :]], axis=-3)
    return log_so3(np.swapaxes(prev, -1, -2) @ frames)


def solution_for(rod, loads, solution, mesh) -> RodBatchSolution:
    """``solution`` checked against ``rod`` and ``loads``, or the continuum solves of ``loads``."""
    if solution is not None:
        if not isinstance(solution, RodBatchSolution):
            raise ValueError("solution must be a RodBatchSolution from prbcas.spatial.solve_rods")
        if solution.rod is not rod:
            raise ValueError("solution was computed for another rod")
        if loads is not None and not np.array_equal(np.asarray(SpatialLoadSet(loads)), solution.loads.wrenches):
            raise ValueError("solution was computed for other loads")
        return solution
    if loads is None:
        raise ValueError("give loads (a SpatialLoadSet) or a precomputed solution")
    return solve_rods(rod, loads, mesh=mesh)


def fit_prb(rod: Rod, loads=None, dof=3, lengths=None, solution: RodBatchSolution | None = None,
            mesh: Mesh | None = None, undetermined: str = "error"):
    """Fit spatial PRB model(s) of ``dof`` joints by the decoupled method (Algorithm 2 in 3D).

    Parameters
    ----------
    rod : Rod
    loads : SpatialLoadSet or array_like (N, 6)
        The loading conditions; may be omitted when ``solution`` is given.
    dof : int or sequence of int
        Number of joints n (each a 3-coordinate spherical joint, :mod:`prbcas.spatial.chain`). A
        sequence returns one model per entry from the same continuum solves.
    lengths : array_like, optional
        Segment lengths (mm) summing to S (only with an int ``dof``); default equal.
    solution : RodBatchSolution, optional
        Precomputed continuum solutions of ``rod`` under ``loads``.
    mesh : Mesh, optional
    undetermined : {"error", "continuum"}
        What to do with a joint axis no load deflects (module notes).

    Returns
    -------
    SpatialPRBModel or list of SpatialPRBModel
    """
    if undetermined not in UNDETERMINED:
        raise ValueError(f"undetermined must be one of {UNDETERMINED}, got {undetermined!r}")
    many = isinstance(dof, (Sequence, np.ndarray)) and not isinstance(dof, str)
    dofs = [_check_dof(n) for n in (list(dof) if many else [dof])]
    if many and (not dofs or len(set(dofs)) != len(dofs)):
        raise ValueError("dof must be an integer or a non-empty list of distinct integers")
    if many and lengths is not None:
        raise ValueError("lengths can only be given with a single integer dof")
    if lengths is not None:
        check_lengths(lengths, dofs[0], rod.length)
    sol = solution_for(rod, loads, solution, mesh)
    if not sol.success.any():
        seen = ", ".join(sorted({st.value for st in sol.status})[:2])
        raise ValueError(f"all {len(sol)} continuum solves failed ({seen}); nothing to fit")
    good = sol.converged()
    models = [_fit_one(rod, good, n, lengths, sol.n_failed, undetermined) for n in dofs]
    return models if many else models[0]


def _fit_one(rod, sol, n, lengths, n_failed, undetermined) -> SpatialPRBModel:
    t0 = time.perf_counter()
    S = rod.length
    l = check_lengths(lengths, n, S)
    phi0, tip_offset, _ = continued_configuration(sol.unloaded, l, S)
    phi, _ = chain_configuration(sol, l, S)  # N × n × 3
    dphi = phi - phi0[None]
    provisional = SpatialPRBModel(l, np.ones((n, 3)), phi0, tip_offset)
    tau = provisional.torques(phi, sol.loads.wrenches).reshape(-1, n, 3)
    num = (tau * dphi).sum(axis=0)
    den = (dphi**2).sum(axis=0)
    # an axis is undetermined when its deflections are round-off relative to the largest one
    none = den <= (1e-20 * den.max() if den.max() > 0 else np.inf)
    k = np.where(none, np.nan, num / np.where(none, 1.0, den))
    filled = []
    if none.any():
        if undetermined == "error":
            pairs = [f"joint {i + 1} {AXES[a]}" for i, a in zip(*np.nonzero(none))]
            raise ValueError(f"no load deflects {', '.join(pairs[:6])}{' …' if len(pairs) > 6 else ''}: their "
                             "stiffness is undetermined by Eq. (14); add loads that do, or pass "
                             "undetermined='continuum'")
        rule = joint_stiffness(rod, l)
        for i, a in zip(*np.nonzero(none)):
            k[i, a] = float(rule[i, a])
            filled.append([int(i + 1), AXES[a]])
    if (k <= 0).any():
        bad = [f"joint {i + 1} {AXES[a]}" for i, a in zip(*np.nonzero(k <= 0))]
        raise ValueError(f"Eq. (14) gives non-positive stiffness at {', '.join(bad)}: the loads do not deflect "
                         "those axes in the sense of their torque")
    info = {"method": "decoupled (Algorithm 2, 3D)", "n_loads": int(len(sol)), "n_failed": int(n_failed),
            "E_f": float(((k[None] * dphi - tau) ** 2).sum() / len(sol)), "undetermined": filled,
            "fit_time": time.perf_counter() - t0}
    return SpatialPRBModel(l, k, phi0, tip_offset, info=info)
