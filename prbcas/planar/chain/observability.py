"""Which tip directions a PRB chain can move in, and so which wrench components it can feel.

The tip moves by δp̂ = J δφ (Eq. 5-6) and the joints feel a wrench only through τ = Jᵀw (Eq. 7).
Where J (3×n) has rank below 3 the chain cannot move its tip in some direction u, so

* the 3×3 Cartesian compliance C = J (K − H)⁻¹ Jᵀ is singular (Cu = 0) and has no inverse: no
  Cartesian stiffness exists in that direction (the PRB chain has no axial compliance, so a
  *straight* chain cannot move its tip along its own axis);
* a tip wrench along u produces no joint torque, so ŵ = J⁻ᵀKΔφ (below Eq. 16) cannot see it: at a
  straight chain along x, fx is not observable.

The test is unit-free: the position rows of J are divided by the chain length L, and the rank is
judged on the Gram matrix G = J_s J_sᵀ (m×m, m the number of tip coordinates considered) by the
reciprocal-condition estimate

    q = det(G) / (E_{m−1}(G) · tr(G)),   E_{m−1} = the sum of the principal (m−1)-minors of G,

(E_2 = (tr(G)² − tr(G²))/2 for m = 3, E_1 = tr(G) for m = 2, E_0 = 1 for m = 1). With λ the
eigenvalues of G, det/E_{m−1} = 1/Σ(1/λ_i) lies in [λ_min/m, λ_min] and tr in [λ_max, m·λ_max], so
q lies in [R/m², R], R = λ_min/λ_max = (σ_min/σ_max)² of J_s.
:data:`SINGULAR_RCOND` = 1e-15 therefore flags (σ_min/σ_max)² below 1e-15 … 9e-15 (m = 3), where
products of J with its transpose (the compliance, the normal equations of the wrench estimate) have
a condition number near 1/ε of double precision (4.5e15) and keep no reliable digit in the weak
direction. The same test, in CasADi symbols, guards the exported ``prb_cartesian_stiffness``
(:func:`prbcas.io.export.exported_functions`).
"""

from __future__ import annotations

import numpy as np

#: Tip coordinates, in the order of p̂ = [x, y, θ].
COORDINATES = ("x", "y", "theta")

#: q below this is a singular configuration (see the module notes).
SINGULAR_RCOND = 1e-15


class SingularConfigurationError(ValueError):
    """The chain cannot move its tip in some direction, so the requested stiffness does not exist."""


class UnobservableWrenchWarning(UserWarning):
    """A wrench component produces no joint torque at the given configuration(s), so its estimate is 0."""


def subspace_indices(subspace) -> list[int]:
    """Indices into [x, y, θ] of ``subspace`` (None: all three); names or integers, unique, non-empty."""
    if subspace is None:
        return [0, 1, 2]
    if isinstance(subspace, (str, int)):
        subspace = [subspace]
    out = []
    for item in subspace:
        if isinstance(item, str) and item in COORDINATES:
            i = COORDINATES.index(item)
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool) and 0 <= item < 3:
            i = int(item)
        else:
            raise ValueError(f"subspace entries must be 'x', 'y', 'theta' or 0, 1, 2, got {item!r}")
        if i in out:
            raise ValueError(f"subspace names {COORDINATES[i]!r} twice")
        out.append(i)
    if not out:
        raise ValueError("subspace must name at least one of 'x', 'y', 'theta'")
    return out


def scaled_jacobian(J: np.ndarray, length: float) -> np.ndarray:
    """J with its position rows divided by the chain length: dimensionless, (…, 3, n)."""
    return J / np.array([length, length, 1.0])[:, None]


def rcond_estimate(G: np.ndarray) -> np.ndarray:
    """q = det(G)/(E_{m−1}(G)·tr(G)) of Gram matrices G (…, m, m), m <= 3: 0 where G is zero."""
    m = G.shape[-1]
    tr = np.trace(G, axis1=-2, axis2=-1)
    if m == 1:
        return np.where(tr > 0, 1.0, 0.0)
    if m == 2:
        minors = tr
    elif m == 3:
        minors = 0.5 * (tr**2 - np.trace(G @ G, axis1=-2, axis2=-1))
    else:
        raise ValueError(f"rcond_estimate handles at most 3 coordinates, got {m}")
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.linalg.det(G) / (minors * tr)
    return np.where((tr > 0) & (minors > 0), np.clip(q, 0.0, 1.0), 0.0)


def weak_direction(Js: np.ndarray) -> np.ndarray:
    """Unit vector (in scaled tip coordinates) of the direction the tip moves least in: (3,)."""
    u, _, _ = np.linalg.svd(Js)
    v = u[:, -1]
    return v * np.sign(v[np.argmax(np.abs(v))])


def describe(v: np.ndarray) -> str:
    """'x' for a unit axis, else the components, e.g. '[0.71·x + 0.71·y]'."""
    big = np.abs(v) > 1e-6
    if big.sum() == 1:
        return COORDINATES[int(np.argmax(big))]
    return "[" + " + ".join(f"{c:.2g}·{name}" for c, name in zip(v, COORDINATES) if abs(c) > 1e-6) + "]"


def rcond_symbolic(J, length: float):
    """:func:`rcond_estimate` of the scaled 3×3 Gram matrix of a CasADi 3×n Jacobian (a CasADi scalar)."""
    import casadi as ca

    Js = ca.mtimes(ca.diag(ca.DM([1.0 / length, 1.0 / length, 1.0])), J)
    G = ca.mtimes(Js, Js.T)
    tr = ca.trace(G)
    minors = 0.5 * (tr**2 - ca.trace(ca.mtimes(G, G)))
    return ca.if_else(minors * tr > 0, ca.det(G) / (minors * tr), 0)
