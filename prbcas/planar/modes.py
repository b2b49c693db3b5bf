"""In-plane natural frequencies and mode shapes of the continuum (inextensible Euler–Bernoulli rod).

The member is clamped at s = 0 and free at s = S. Its configuration is the tangent angle θ(s); the
position r(s) = ∫₀^s (cos θ, sin θ) follows (inextensibility). Small vibrations θ = θ* + δθ about an
equilibrium θ* (the unloaded shape θ0 = ∫κ0 by default, or a loaded one) solve the generalised
eigenproblem of the second variations of the potential and kinetic energies:

    K[δθ, δθ] = ∫ EI δθ′² ds + ∫ (fx cos θ* + fy sin θ*) δθ² ds       (Hessian of Π of Eq. 1-3;
                                                                           the load term is 0 unloaded)
    M[δθ, δθ] = ∫ μ |δr(s)|² ds,   δr(s) = ∫₀^s n*(σ) δθ(σ) dσ,   n* = (−sin θ*, cos θ*)

K v = ω² M v. M is the kinetic energy ½∫μ|ṙ|² ds exactly, rotary inertia of the cross-section
excluded (Euler–Bernoulli); for a precurved member n* turns along s, which is the tangential–normal
coupling of a curved member (a normal rotation at σ moves every point beyond it tangentially too).
The tip moment's potential −m θ(S) is linear and adds nothing to K.

Discretisation: Rayleigh–Ritz on polynomials of degree N in s with δθ(0) = 0, stored by values at the
N + 1 Chebyshev–Lobatto points (the unknowns are the curvature change κ = δθ′ there,
δθ = ∫κ: :func:`modal_matrices`); derivative, running integral and Clenshaw–Curtis weights are the
spectral matrices of that interpolant (:func:`chebyshev_operators`). For smooth EI, μ and κ0 the
frequencies converge exponentially in N (from above, as for any Ritz method); a mode is trusted
only up to index N/4 (:data:`NODES_PER_MODE`), beyond which it is refused.

Units: lengths mm, forces N, EI N·mm². ``linear_density`` is taken in kg/m and converted to the
consistent mass unit of mm, N, s, the tonne (1 N = 1 t·mm/s²): μ [t/mm] = μ [kg/m]·1e-6. Frequencies
are returned in Hz.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as C
from scipy.linalg import eigh

from ..core.profiles.profile import as_profile, check_profile, evaluate_profile
from .member import Beam

#: kg/m → t/mm (the mass per length consistent with mm, N, s).
KG_PER_M_TO_T_PER_MM = 1e-6
#: Chebyshev degree used by default (resolves the first DEFAULT_NODES / NODES_PER_MODE modes).
DEFAULT_NODES = 64
#: A mode of index i is resolved on degree N when N >= NODES_PER_MODE·i.
NODES_PER_MODE = 4
#: Largest accepted degree (the matrices are dense).
MAX_NODES = 512


@dataclass(frozen=True)
class ChebyshevOperators:
    """Spectral operators on [0, S] for values at the N + 1 Chebyshev–Lobatto points ``s`` (ascending).

    Attributes
    ----------
    s : ndarray (N+1,)
    D : ndarray (N+1, N+1)
        d/ds of the interpolant, at the points.
    integral : ndarray (N+1, N+1)
        ∫₀^{s_k} of the interpolant.
    weights : ndarray (N+1,)
        Clenshaw–Curtis weights (∫₀^S, the last row of ``integral``).
    to_coefficients : ndarray (N+1, N+1)
        Values → Chebyshev coefficients in x = 1 − 2s/S.
    """

    s: np.ndarray
    D: np.ndarray
    integral: np.ndarray
    weights: np.ndarray
    to_coefficients: np.ndarray
    length: float

    def evaluate(self, values, s) -> np.ndarray:
        """The interpolant of ``values`` at arc lengths ``s``: (P,), or (m, P) for values with m columns."""
        x = 1.0 - 2.0 * np.asarray(s, dtype=float) / self.length
        return C.chebval(x, self.to_coefficients @ np.asarray(values, dtype=float))


def chebyshev_operators(length: float, N: int) -> ChebyshevOperators:
    """The operators of :class:`ChebyshevOperators` for degree N on [0, length]."""
    k = np.arange(N + 1)
    x = np.cos(np.pi * k / N)  # 1 → −1, i.e. s = S(1 − x)/2 ascending from 0
    s = 0.5 * length * (1.0 - x)
    T = C.chebvander(x, N)
    Tinv = np.linalg.inv(T)
    eye = np.eye(N + 1)
    dT = np.column_stack([C.chebval(x, C.chebder(eye[j])) for j in range(N + 1)])
    iT = np.column_stack([C.chebval(x, C.chebint(eye[j], lbnd=1.0)) for j in range(N + 1)])
    D = (-2.0 / length) * dT @ Tinv  # dx/ds = −2/S
    integral = (-0.5 * length) * iT @ Tinv  # ∫₀^s f ds' = (S/2) ∫_x^1 f dx'
    return ChebyshevOperators(s, D, integral, integral[-1].copy(), Tinv, float(length))


def density_profile(linear_density, length: float):
    """The checked linear density μ(s) (kg/m) as a profile: a positive finite number or profile."""
    if isinstance(linear_density, (list, tuple, np.ndarray)):
        raise ValueError("linear_density must be a number (kg/m), a function of s or an expression string in s, "
                         f"got {type(linear_density).__name__}")
    if isinstance(linear_density, numbers.Real) and not isinstance(linear_density, bool):
        v = float(linear_density)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"linear_density must be a positive finite number (kg/m), got {linear_density!r}")
    fn, _ = as_profile(linear_density, "linear_density")
    check_profile(fn, "linear_density (kg/m)", length, positive=True)
    return fn


def check_beam(beam) -> Beam:
    """A planar Beam, or a one-line ValueError (a spatial Rod is refused: no spatial modes yet)."""
    if type(beam).__name__ == "Rod":
        raise ValueError("prbcas.modes covers planar members (Beam) only; a spatial Rod has no modal analysis yet "
                         "(docs/dynamics.md says why)")
    if not isinstance(beam, Beam):
        raise ValueError(f"beam must be a prbcas Beam, got {type(beam).__name__}")
    return beam


def check_n_modes(n_modes, nodes: int) -> int:
    """n_modes as a positive integer resolved by degree ``nodes`` (:data:`NODES_PER_MODE`)."""
    if isinstance(n_modes, bool) or not isinstance(n_modes, numbers.Integral) or n_modes < 1:
        raise ValueError(f"n_modes must be a positive integer, got {n_modes!r}")
    if n_modes * NODES_PER_MODE > nodes:
        raise ValueError(f"n_modes={n_modes} is beyond what the mesh resolves: degree {nodes} resolves at most "
                         f"{nodes // NODES_PER_MODE} modes; pass nodes >= {NODES_PER_MODE * n_modes}")
    return int(n_modes)


def _nodes(nodes, n_modes) -> int:
    if nodes is None:
        if isinstance(n_modes, numbers.Integral) and not isinstance(n_modes, bool) and n_modes > 0:
            return int(min(MAX_NODES, max(DEFAULT_NODES, 2 * NODES_PER_MODE * n_modes)))
        return DEFAULT_NODES
    if isinstance(nodes, bool) or not isinstance(nodes, numbers.Integral) or not 8 <= nodes <= MAX_NODES:
        raise ValueError(f"nodes must be an integer in [8, {MAX_NODES}], got {nodes!r}")
    return int(nodes)


def equilibrium_angle(beam: Beam, ops: ChebyshevOperators, wrench) -> tuple[np.ndarray, np.ndarray]:
    """(θ*(s) at ``ops.s``, the tip force [fx, fy]): unloaded θ0 = ∫κ0, or solved under ``wrench``."""
    if wrench is None:
        return ops.integral @ beam.curvature(ops.s), np.zeros(2)
    from .solve import solve_beam  # the static solver, only for a loaded equilibrium

    w = np.asarray(wrench, dtype=float)
    if w.shape != (3,) or not np.isfinite(w).all():
        raise ValueError(f"wrench must be three finite numbers [fx, fy, m] (N, N, N·mm), got {wrench!r}")
    sol = solve_beam(beam, w)
    if not sol.success:
        raise ValueError(f"no equilibrium of the member under wrench {w.tolist()}: {sol.status}")
    return np.asarray(sol.shape(ops.s))[:, 2], w[:2]


def modal_matrices(beam: Beam, mu_t_per_mm: np.ndarray, ops: ChebyshevOperators, theta: np.ndarray,
                   force: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple]:
    """K, M on the nodal curvature change κ = δθ′ (δθ = ∫₀^s κ, so δθ(0) = 0), and the maps κ → δθ, δx, δy.

    In κ the elastic part of K is the diagonal ∫EI κ² (well conditioned), so the lowest modes are the
    largest eigenvalues 1/ω² of M u = (1/ω²) K u, computed to rounding error relative to ‖M‖.
    """
    W = ops.weights
    I = ops.integral
    load = force[0] * np.cos(theta) + force[1] * np.sin(theta)
    K = np.diag(W * beam.EI(ops.s)) + I.T @ ((W * load)[:, None] * I)
    Rx = I @ (-np.sin(theta)[:, None] * I)
    Ry = I @ (np.cos(theta)[:, None] * I)
    Wm = (W * mu_t_per_mm)[:, None]
    M = Rx.T @ (Wm * Rx) + Ry.T @ (Wm * Ry)
    return 0.5 * (K + K.T), 0.5 * (M + M.T), (I, Rx, Ry)


@dataclass(frozen=True)
class ModeShapes:
    """Mode shapes at arc lengths ``s``: rows are modes, normalised to unit largest displacement.

    Attributes
    ----------
    s : ndarray (P,)
        Arc lengths (mm).
    theta : ndarray (n_modes, P)
        δθ(s) (rad per unit of the displacement scale).
    x, y : ndarray (n_modes, P)
        δx(s), δy(s) (dimensionless: the largest |δr| is 1), sign so that the tip's δy ≥ 0 (δx ≥ 0 if δy = 0).
    """

    s: np.ndarray
    theta: np.ndarray
    x: np.ndarray
    y: np.ndarray


def _shapes(ops, V, maps, points) -> ModeShapes:
    s = np.linspace(0.0, ops.length, points)
    dth, dx, dy = (ops.evaluate(m @ V, s) for m in maps)
    scale = np.max(np.hypot(dx, dy), axis=1)
    sign = np.where(np.abs(dy[:, -1]) > 1e-9 * scale, np.sign(dy[:, -1]), np.sign(dx[:, -1]) + (dx[:, -1] == 0))
    f = (sign / scale)[:, None]
    return ModeShapes(s, dth * f, dx * f, dy * f)


def _lowest(K, M, n_modes):
    """The n_modes smallest ω² of K v = ω² M v, as the largest 1/ω² of M v = (1/ω²) K v (K must be SPD)."""
    try:
        np.linalg.cholesky(K)
    except np.linalg.LinAlgError:
        raise ValueError("the equilibrium is not stable (its stiffness K is not positive definite): "
                         "no vibration modes about it") from None
    n = K.shape[0]
    lam, V = eigh(M, K, subset_by_index=(n - n_modes, n - 1))
    return 1.0 / lam[::-1], V[:, ::-1]


def modes(beam: Beam, linear_density, n_modes: int = 3, *, wrench=None, return_shapes: bool = False,
          nodes: int | None = None, points: int = 201):
    """Natural frequencies (Hz) of the member's in-plane small vibrations (module notes).

    Parameters
    ----------
    beam : Beam
        Clamped at s = 0; straight or precurved (a spatial Rod is refused).
    linear_density : float, callable or str
        Mass per length μ(s) in kg/m (converted to t/mm, the unit consistent with mm and N).
    n_modes : int
        How many of the lowest modes (refused beyond :data:`NODES_PER_MODE` per mode of the degree).
    wrench : array_like (3,), optional
        [fx, fy, m] (N, N, N·mm): vibrate about the loaded equilibrium (dead tip load) instead of the
        unloaded shape.
    return_shapes : bool
        Also return :class:`ModeShapes` at ``points`` equally spaced arc lengths.
    nodes : int, optional
        Chebyshev degree N (default max(64, 8·n_modes)).

    Returns
    -------
    ndarray (n_modes,), or (ndarray, ModeShapes)
        Frequencies f_i = ω_i/2π in Hz, ascending.
    """
    beam = check_beam(beam)
    mu = density_profile(linear_density, beam.length)
    N = _nodes(nodes, n_modes)
    n_modes = check_n_modes(n_modes, N)
    ops = chebyshev_operators(beam.length, N)
    theta, force = equilibrium_angle(beam, ops, wrench)
    mu_nodes = evaluate_profile(mu, ops.s) * KG_PER_M_TO_T_PER_MM
    K, M, maps = modal_matrices(beam, mu_nodes, ops, theta, force)
    w2, V = _lowest(K, M, n_modes)
    freqs = np.sqrt(w2) / (2.0 * np.pi)
    if not return_shapes:
        return freqs
    if isinstance(points, bool) or not isinstance(points, numbers.Integral) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    return freqs, _shapes(ops, V, maps, int(points))
