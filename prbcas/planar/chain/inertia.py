"""Inertia of a PRB chain: rigid-link masses, the chain's mass matrix and its natural frequencies.

Each link i (length l_i, absolute angle θ̂_i = φ_1 + … + φ_i, Eq. 5) is a rigid body of mass m_i with
centre c_i = (a_i, b_i) in its own frame (origin at joint i, x along the segment) and moment of
inertia I_i about that centre. Its kinetic energy is ½ m_i |ċ_i|² + ½ I_i θ̂̇_i², so the chain's mass
matrix is M(φ) = Lᵀ [Σ_i m_i J_iᵀ J_i + diag(I)] L with J_i = ∂c_i/∂θ̂ and θ̂ = L φ (L lower triangular
of ones). The potential V = ½ (φ − φ0)ᵀ K (φ − φ0) − w·p̂(φ) has the Hessian
K_φ = K + Lᵀ diag(l_i (fx cos θ̂_i + fy sin θ̂_i)) L (the tip moment is linear in φ); the frequencies
are those of K_φ v = ω² M v at φ0 or at a loaded equilibrium (:func:`chain_modes`).

How the masses are chosen (:func:`with_inertia`):

* **lumped** (``n_modes=None``): the member's arc [s_i, s_{i+1}] is given to link i, with s_i the
  arc length in proportion to the chain's length up to joint i, (l0 + Σ_{j<i} l_j)/(l0 + Σ l_j)·S; the
  unloaded arc, placed in the link's frame by its chord, gives m_i = ∫μ ds, the centre and I_i
  (Gauss–Legendre, :data:`ARC_POINTS` points per arc). The arc before joint 1 is clamped and ignored.
* **fitted** (``n_modes=q``): the same lumping of an effective density μ(s)·exp(Σ_{k<q} a_k P_k(2s/S − 1))
  (P_k Legendre), with the q coefficients a solved (Levenberg–Marquardt on the q log-frequency ratios,
  a square system) so that the chain's first q frequencies equal the continuum's
  (:func:`prbcas.planar.modes.modes`).

Units: the model stores masses in kg, centres in mm and inertias in kg·mm² (the JSON keys ``masses``,
``centres``, ``inertias``); the dynamics are computed in the set consistent with mm, N and s, mass in
tonnes (1 t = 1000 kg, 1 N = 1 t·mm/s²). Frequencies are in Hz.
"""

from __future__ import annotations

import copy
import numbers
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre
from scipy.linalg import eigh
from scipy.optimize import least_squares

from ...core.profiles.profile import evaluate_profile
from ..modes import chebyshev_operators, check_beam, density_profile, modes
from .model_data import INERTIA_KEYS, INERTIA_UNITS  # noqa: F401  (the units of the JSON entries)

#: Gauss–Legendre points per link arc in the lumping.
ARC_POINTS = 24
#: Chebyshev degree of the unloaded curve r0(s) used by the lumping.
CURVE_NODES = 128
#: Relative frequency mismatch of a fit beyond which a warning is issued.
FIT_TOLERANCE = 1e-6


@dataclass(frozen=True)
class LinkInertia:
    """Per-link rigid-body inertia of a planar chain (module notes).

    Attributes
    ----------
    masses : ndarray (n,)
        m_i (kg), positive.
    centres : ndarray (n, 2)
        Centre of mass (a_i, b_i) in link i's frame (mm).
    inertias : ndarray (n,)
        I_i about the centre, axis z (kg·mm²), >= 0.
    """

    masses: np.ndarray
    centres: np.ndarray
    inertias: np.ndarray

    @classmethod
    def checked(cls, masses, centres, inertias, n: int) -> LinkInertia:
        """Build from plain data, refusing wrong shapes or values with a one-line ValueError."""
        out = []
        for name, value, shape in (("masses", masses, (n,)), ("centres", centres, (n, 2)),
                                   ("inertias", inertias, (n,))):
            try:
                v = np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be numbers, got {value!r}"[:200]) from None
            if v.shape != shape:
                raise ValueError(f"{name} must have shape {shape} (one entry per joint), got {v.shape}")
            if not np.isfinite(v).all():
                raise ValueError(f"{name} must be finite, got {v.tolist()}")
            out.append(v)
        if (out[0] <= 0).any():
            raise ValueError(f"masses must be positive (kg), got {out[0].tolist()}")
        if (out[2] < 0).any():
            raise ValueError(f"inertias must be >= 0 (kg*mm^2), got {out[2].tolist()}")
        return cls(*out)

    def to_dict(self) -> dict:
        """The JSON entries ``masses``, ``centres``, ``inertias`` (units :data:`INERTIA_UNITS`)."""
        return {"masses": self.masses.tolist(), "centres": self.centres.tolist(), "inertias": self.inertias.tolist()}


def inertia_from_data(data: dict, n: int) -> LinkInertia | None:
    """The inertia of a model mapping (all three keys, or none of them)."""
    present = [k for k in INERTIA_KEYS if k in data]
    if not present:
        return None
    if len(present) != len(INERTIA_KEYS):
        missing = [k for k in INERTIA_KEYS if k not in data]
        raise ValueError(f"a model with inertia needs {', '.join(INERTIA_KEYS)}; {', '.join(missing)} missing")
    return LinkInertia.checked(data["masses"], data["centres"], data["inertias"], n)


# -- the chain's dynamics -----------------------------------------------------------------------------
def _require_inertia(model) -> LinkInertia:
    inertia = getattr(model, "inertia", None)
    if inertia is None:
        raise ValueError("this PRB model has no inertia: build one with model.with_inertia(beam, linear_density)")
    return inertia


def mass_matrix(model, phi) -> np.ndarray:
    """M(φ) (n×n, t·mm²) of the chain's kinetic energy ½ φ̇ᵀ M φ̇ (module notes)."""
    inertia = _require_inertia(model)
    phi = np.asarray(phi, dtype=float)
    n = model.dof
    th = np.cumsum(phi)
    c, s = np.cos(th), np.sin(th)
    lever = np.column_stack([-s, c]) * model.lengths[:, None]  # ∂p_{j+1}/∂θ̂_j = l_j e⊥(θ̂_j)
    a, b = inertia.centres[:, 0], inertia.centres[:, 1]
    own = np.column_stack([-s * a - c * b, c * a - s * b])  # ∂(R(θ̂_i) c_i)/∂θ̂_i
    m = inertia.masses * 1e-3  # kg → t
    Mt = np.diag(inertia.inertias * 1e-3)
    for i in range(n):
        J = np.zeros((2, n))
        J[:, :i] = lever[:i].T
        J[:, i] = own[i]
        Mt += m[i] * J.T @ J
    L = np.tril(np.ones((n, n)))
    return L.T @ Mt @ L


def stiffness_matrix(model, phi, wrench=None) -> np.ndarray:
    """The Hessian K_φ (n×n, N·mm/rad) of the chain's potential at φ under the tip wrench (module notes)."""
    K = np.diag(model.stiffness)
    if wrench is None:
        return K
    th = np.cumsum(np.asarray(phi, dtype=float))
    fx, fy = float(wrench[0]), float(wrench[1])
    L = np.tril(np.ones((model.dof, model.dof)))
    return K + L.T @ np.diag(model.lengths * (fx * np.cos(th) + fy * np.sin(th))) @ L


def check_count(n_modes, dof: int, name: str = "n") -> int:
    """A positive integer number of modes, at most the chain's DoF."""
    if isinstance(n_modes, bool) or not isinstance(n_modes, numbers.Integral) or n_modes < 1:
        raise ValueError(f"{name} must be a positive integer, got {n_modes!r}")
    if n_modes > dof:
        raise ValueError(f"{name}={n_modes} modes exceed what a {dof}-DoF chain has ({dof})")
    return int(n_modes)


def chain_modes(model, n_modes: int = 3, wrench=None, return_shapes: bool = False):
    """The chain's first natural frequencies (Hz) about φ0, or about its equilibrium under ``wrench``.

    With ``return_shapes`` also the mode shapes as columns of joint-angle amplitudes (n × n_modes, unit
    largest entry, the tip joint's sign positive).
    """
    n_modes = check_count(n_modes, model.dof)
    _require_inertia(model)
    if wrench is None:
        phi, w = model.phi0, None
    else:
        w = np.asarray(wrench, dtype=float)
        if w.shape != (3,) or not np.isfinite(w).all():
            raise ValueError(f"wrench must be three finite numbers [fx, fy, m] (N, N, N·mm), got {wrench!r}")
        eq = model.equilibrium(w)
        if not eq.success:
            raise ValueError(f"no stable chain equilibrium under wrench {w.tolist()}: {eq.status}")
        phi = eq.phi
    K, M = stiffness_matrix(model, phi, w), mass_matrix(model, phi)
    w2, V = eigh(K, M, subset_by_index=(0, n_modes - 1))
    if w2[0] <= 0:
        raise ValueError("the chain's equilibrium is not stable: no vibration modes about it")
    freqs = np.sqrt(w2) / (2.0 * np.pi)
    if not return_shapes:
        return freqs
    V = V / np.abs(V).max(axis=0)
    return freqs, V * np.where(V[-1] < 0, -1.0, 1.0)


# -- lumping and fitting --------------------------------------------------------------------------------
def _arc_bounds(model, length: float) -> np.ndarray:
    """Arc lengths s_1 … s_{n+1} of the joints and the tip, in proportion to the chain's lengths."""
    ends = model.base_length + np.concatenate([[0.0], np.cumsum(model.lengths)])
    return length * ends / ends[-1]


def _curve(beam):
    """A function s → (x0, y0) of the member's unloaded centre line (spectral, :mod:`prbcas.planar.modes`)."""
    ops = chebyshev_operators(beam.length, CURVE_NODES)
    theta = ops.integral @ beam.curvature(ops.s)
    xy = np.column_stack([ops.integral @ np.cos(theta), ops.integral @ np.sin(theta)])
    return lambda s: ops.evaluate(xy, s).T


def lumped_inertia(model, beam, density) -> LinkInertia:
    """Each link carries its arc of the member with linear density ``density(s)`` (kg/m; module notes)."""
    curve = _curve(beam)
    bounds = _arc_bounds(model, beam.length)
    x, w = legendre.leggauss(ARC_POINTS)
    masses, centres, inertias = [], [], []
    for i in range(model.dof):
        sa, sb = bounds[i], bounds[i + 1]
        s = 0.5 * (sa + sb) + 0.5 * (sb - sa) * x
        q = 0.5 * (sb - sa) * w * density(s) * 1e-3  # kg per quadrature point (μ in kg/mm)
        ends = curve(np.array([sa, sb]))
        chord = ends[1] - ends[0]
        chi = np.arctan2(chord[1], chord[0])
        rot = np.array([[np.cos(chi), np.sin(chi)], [-np.sin(chi), np.cos(chi)]])
        rho = (curve(s) - ends[0]) @ rot.T
        m = q.sum()
        c = q @ rho / m
        masses.append(m)
        centres.append(c)
        inertias.append(float(q @ np.sum((rho - c) ** 2, axis=1)))
    return LinkInertia.checked(masses, centres, inertias, model.dof)


def _with(model, inertia: LinkInertia, record: dict):
    new = copy.copy(model)
    new.info = dict(model.info, inertia=record)
    new.inertia = inertia
    return new


def fitted_inertia(model, beam, linear_density, mu, n_modes: int):
    """(LinkInertia, effective-density coefficients a, target Hz, achieved Hz): the fitted lumping."""
    target = modes(beam, linear_density, n_modes)
    S = beam.length

    def density(a):
        return lambda s: mu(s) * np.exp(legendre.legval(2.0 * s / S - 1.0, a))

    def residual(a):
        trial = _with(model, lumped_inertia(model, beam, density(a)), {})
        return np.log(chain_modes(trial, n_modes) / target)

    sol = least_squares(residual, np.zeros(n_modes), method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    inertia = lumped_inertia(model, beam, density(sol.x))
    achieved = chain_modes(_with(model, inertia, {}), n_modes)
    return inertia, sol.x, target, achieved


def with_inertia(model, beam, linear_density, n_modes=None):
    """A copy of ``model`` carrying link inertia: lumped (``n_modes=None``) or fitted to the continuum's first
    ``n_modes`` frequencies (module notes); the statics are untouched. The method, the density and the
    frequencies are recorded in ``info["inertia"]``."""
    beam = check_beam(beam)
    fn = density_profile(linear_density, beam.length)

    def mu(s):
        return evaluate_profile(fn, np.asarray(s, dtype=float))

    record = {"method": "lumped", "linear_density_kg_per_m": linear_density if isinstance(linear_density, (int, float))
              else str(linear_density), "beam_length_mm": beam.length}
    if n_modes is None:
        return _with(model, lumped_inertia(model, beam, mu), record)
    n_modes = check_count(n_modes, model.dof, "n_modes")
    inertia, a, target, achieved = fitted_inertia(model, beam, linear_density, mu, n_modes)
    err = achieved / target - 1.0
    if np.abs(err).max() > FIT_TOLERANCE:
        warnings.warn(f"the fitted inertia matches the first {n_modes} frequencies only to "
                      f"{np.abs(err).max():.2e} (relative)", stacklevel=3)
    record.update(method="fitted", n_modes=n_modes, density_coefficients=a.tolist(),
                  continuum_hz=target.tolist(), chain_hz=achieved.tolist())
    return _with(model, inertia, record)
