"""Where the PRB joints sit on the member and what their angles are (Algorithm 2, steps 2-8; Eq. 10).

Shared by the fits (:mod:`prbcas.planar.fit`) and the metrics (:mod:`prbcas.planar.metrics`): the accepted DoF,
segment lengths, the arc lengths of the joints, and the inverse kinematics of Eq. (10) from points
on a continuum shape to relative joint angles.
"""

from __future__ import annotations

import numbers

import numpy as np

from ...core.limits import MAX_DOF  # the one DoF bound of fits, model files and exports (issue 15)


def check_dof(dof) -> int:
    """A DoF: an integer in [1, MAX_DOF]."""
    if isinstance(dof, bool) or not isinstance(dof, numbers.Integral) or not 1 <= dof <= MAX_DOF:
        raise ValueError(f"dof must be an integer >= 1 and <= {MAX_DOF}, got {dof!r}")
    return int(dof)


def check_lengths(lengths, dof: int, S: float) -> np.ndarray:
    """Segment lengths: ``None`` (equal, S/n) or ``dof`` positive numbers summing to S."""
    if lengths is None:
        return np.full(dof, S / dof)
    try:
        l = np.asarray(lengths, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError("lengths must be numbers (mm)") from None
    if l.size != dof:
        raise ValueError(f"lengths must have dof = {dof} entries, got {l.size}")
    if not np.isfinite(l).all() or (l <= 0).any():
        raise ValueError(f"lengths must be positive finite numbers (mm), got {l.tolist()}")
    if abs(l.sum() - S) > 1e-9 * S:
        raise ValueError(f"lengths must sum to the member length S = {S:g} mm, got {l.sum():.12g}")
    return l


def joint_arc_lengths(lengths: np.ndarray) -> np.ndarray:
    """[0, l1, l1+l2, …, Σl]: the n+1 points of Algorithm 2, step 6."""
    return np.concatenate([[0.0], np.cumsum(lengths)])


def inverse_kinematics(points) -> np.ndarray:
    """Relative joint angles φ from points on the centreline (Eq. 10).

    Parameters
    ----------
    points : ndarray (..., n+1, 2) or (..., n+1, 3)
        Points on the centreline at the joint arc lengths, base first, as rows (x, y) or, as the
        continuum shapes give them (:meth:`BatchSolution.shape`), (x, y, θ) with θ(s) the tangent angle.

    Returns
    -------
    ndarray (..., n)
        φ_1 = θ̂_1 and φ_i = θ̂_i − θ̂_{i−1}, with θ̂_i the direction of chord i (Eq. 10).

    Notes
    -----
    atan2 gives each chord's direction only modulo 2π. With the tangent θ(s) given, chord i is put
    on the branch nearest the mean (θ(s_{i−1}) + θ(s_i))/2 of the tangents at its ends: a chord of a
    segment whose tangent turns monotonically by less than 2π lies between its end tangents (on a
    circular arc it is exactly their mean), so the angles are right however far the member turns
    between two joints. With points only, chord angles are unwrapped chord to chord (``numpy.unwrap``),
    which is right only while consecutive chords differ by less than π.
    """
    points = np.asarray(points, dtype=float)
    if points.shape[-1] not in (2, 3) or points.ndim < 2:
        raise ValueError(f"points must be (..., n+1, 2) or (..., n+1, 3) arrays, got shape {points.shape}")
    dx, dy = chord_vectors(points)
    return chord_joint_angles(dx, dy, points[..., 2] if points.shape[-1] == 3 else None, overwrite=True)


def chord_vectors(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Δx, Δy) of the n chords between consecutive points (..., n+1, ≥2): two (..., n) arrays."""
    x, y = points[..., 0], points[..., 1]
    return np.subtract(x[..., 1:], x[..., :-1]), np.subtract(y[..., 1:], y[..., :-1])


def chord_joint_angles(dx: np.ndarray, dy: np.ndarray, tangent: np.ndarray | None = None,
                       overwrite: bool = False) -> np.ndarray:
    """Relative joint angles φ (Eq. 10) from the chords (Δx, Δy) (..., n) and, if given, the tangent θ(s)
    at the n+1 points (..., n+1) that picks each chord's branch (:func:`inverse_kinematics`). With
    ``overwrite`` the chord angles are written over ``dx`` (few large temporaries)."""
    chord = np.arctan2(dy, dx, out=dx if overwrite else None)
    if tangent is not None:
        turn = np.add(tangent[..., 1:], tangent[..., :-1])
        turn *= 0.5  # the mean of the end tangents
        turn -= chord
        turn /= 2 * np.pi
        np.round(turn, out=turn)
        turn *= 2 * np.pi
        theta = np.add(chord, turn, out=turn)
    else:
        theta = np.unwrap(chord, axis=-1)
    phi = np.empty_like(theta)
    phi[..., :1] = theta[..., :1]
    np.subtract(theta[..., 1:], theta[..., :-1], out=phi[..., 1:])
    return phi


def check_model_links(model) -> None:
    """Check what a model records about its links (``info["links"]``, ``info["joint_arc_lengths"]``).

    ``links`` is ``"arc"`` or ``"chord"`` when given; a chord-link model (whose link lengths are not
    arc lengths) must record where its joints sit on the member; recorded joint arc lengths are n or
    n+1 finite, increasing numbers >= 0 (mm).

    Raises
    ------
    ValueError
        Saying which entry is wrong and what is allowed.
    """
    links = model.info.get("links")
    if links is not None and links not in ("arc", "chord"):
        raise ValueError(f"info.links must be 'arc' or 'chord', got {links!r}")
    sigma = model.info.get("joint_arc_lengths")
    if sigma is None:
        if links == "chord":
            raise ValueError("a chord-link model (info.links = 'chord') must record info.joint_arc_lengths, "
                             "the arc lengths of its base, joints and tip on the member (mm)")
        return
    try:
        v = np.asarray(sigma, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"info.joint_arc_lengths must be a list of numbers (mm), got {sigma!r}") from None
    if v.ndim != 1 or v.size not in (model.dof, model.dof + 1):
        raise ValueError(f"info.joint_arc_lengths must have {model.dof + 1} entries (base, joints, tip) for a "
                         f"{model.dof}-DoF model, got {np.size(sigma)}")
    if not np.isfinite(v).all() or (v < 0).any() or (np.diff(v) <= 0).any():
        raise ValueError(f"info.joint_arc_lengths must be increasing finite numbers >= 0 (mm), got {v.tolist()}")


def model_joint_arc_lengths(model, S: float) -> np.ndarray:
    """Arc lengths on the continuum of the chain's base point, joints and tip.

    Algorithm 2 with arc links (and the classic models) use segment lengths equal to arc lengths: the
    cumulative sum, ending at S. Algorithm 1's links and Algorithm 2's chord links are chords of the
    unloaded centreline; their fits record where the joints sit on it (``info["joint_arc_lengths"]``),
    and those points are used.
    """
    check_model_links(model)
    sigma = model.info.get("joint_arc_lengths")
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float)
        return sigma if sigma.size == model.dof + 1 else np.concatenate([[model.base_length], sigma])
    if abs(model.total_length - S) > 1e-6 * S:
        raise ValueError(f"model length {model.total_length:g} mm differs from the beam's {S:g} mm and the model "
                         "records no joint arc lengths (info['joint_arc_lengths'])")
    s = np.concatenate([[model.base_length], model.base_length + np.cumsum(model.lengths)])
    s[-1] = S  # the cumulative sum may round past S
    return s
