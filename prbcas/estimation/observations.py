"""Observations of a member's shape, validated at the API boundary.

Points p_i (mm) in the base frame with their arc lengths s_i if known, curvatures κ_j (1/mm) at known
arc lengths, and the noise standard deviations of each. Every check raises a ``ValueError`` that says
which argument is wrong and what is allowed, before any solver runs or anything large is allocated.

Limits: at most :data:`MAX_SENSORS` points and curvatures together (the estimators' memory and time
grow linearly with them, about 70 kB and 5 ms per point on the default mesh), and noise standard
deviations in [:data:`SIGMA_MIN`, :data:`SIGMA_MAX`], so that σ², the whitened residuals and the
covariance are normal floating-point numbers whatever the member's geometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.checks import real_array

#: Most sensors (points plus curvatures) in one estimate or one sensor layout.
MAX_SENSORS = 10_000
#: Smallest and largest noise standard deviation accepted (mm for points, 1/mm for curvatures).
SIGMA_MIN, SIGMA_MAX = 1e-100, 1e100


@dataclass(frozen=True)
class Observations:
    """Validated shape observations (see :func:`prbcas.estimate_wrench_from_shape`).

    Attributes
    ----------
    points : ndarray (mp, 2)
    point_s : ndarray (mp,) or None
        None when the arc lengths of the points are unknown.
    sigma : ndarray (mp,) or None
        Point noise standard deviation per point (mm, isotropic); None: estimated from the residual.
    curvatures, curvature_s : ndarray (mc,)
    sigma_curvature : ndarray (mc,) or None
    """

    points: np.ndarray
    point_s: np.ndarray | None
    sigma: np.ndarray | None
    curvatures: np.ndarray
    curvature_s: np.ndarray
    sigma_curvature: np.ndarray | None

    @property
    def noise_given(self) -> bool:
        return self.sigma is not None or self.sigma_curvature is not None

    @property
    def count(self) -> int:
        """Scalar observations: 2 per point (1 when its arc length is unknown), 1 per curvature."""
        per_point = 2 if self.point_s is not None else 1
        return per_point * len(self.points) + len(self.curvatures)

    @classmethod
    def build(cls, length: float, points=None, s=None, sigma=None, curvatures=None, curvature_s=None,
              sigma_curvature=None) -> Observations:
        """Check the arguments of :func:`prbcas.estimate_wrench_from_shape` for a member of length S."""
        if points is None and curvatures is None:
            raise ValueError("give points (m×2, mm) and/or curvatures (with curvature_s) to estimate from")
        check_count(points, "points")
        check_count(curvatures, "curvatures")
        if points is not None:
            P = as_array(points, "points", "of shape (m, 2)")
            if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] == 0:
                raise ValueError(f"points must have shape (m, 2) with m >= 1 (x, y in mm), got {P.shape}")
            ps = None if s is None else check_arc_lengths(s, P.shape[0], length, "s")
            sig = check_sigma(sigma, P.shape[0], "sigma")
        else:
            if s is not None or sigma is not None:
                raise ValueError("s and sigma describe points: give points too, or leave them out")
            P, ps, sig = np.zeros((0, 2)), np.zeros(0), None
        if curvatures is not None:
            k = as_array(curvatures, "curvatures", "of shape (mc,)").ravel()
            if k.size == 0:
                raise ValueError("curvatures must not be empty")
            if curvature_s is None:
                raise ValueError("curvatures need their arc lengths curvature_s (mm)")
            ks = check_arc_lengths(curvature_s, k.size, length, "curvature_s")
            sk = check_sigma(sigma_curvature, k.size, "sigma_curvature")
        else:
            if curvature_s is not None or sigma_curvature is not None:
                raise ValueError("curvature_s and sigma_curvature describe curvatures: give curvatures too")
            k, ks, sk = np.zeros(0), np.zeros(0), None
        both = len(P) and len(k)
        if both and (sig is None) != (sk is None):
            raise ValueError("points and curvatures together need both sigma and sigma_curvature (their "
                             "units differ, so their weights cannot be estimated from one residual)")
        if len(P) + len(k) > MAX_SENSORS:
            raise ValueError(f"{len(P)} points and {len(k)} curvatures exceed the limit of {MAX_SENSORS} sensors "
                             "per estimate (memory and time grow with them): subsample the observations")
        obs = cls(P, ps, sig, k, ks, sk)
        if obs.count < 3:
            raise ValueError(f"{obs.count} scalar observation(s) cannot determine the 3 wrench components; "
                             "give at least 3 (a point counts 2 with s known, 1 without)")
        return obs

    def sigmas(self) -> np.ndarray:
        """Noise per scalar observation [σ_x (mp), σ_y (mp), σ_κ (mc)], ones where not given."""
        sp = np.ones(len(self.points)) if self.sigma is None else self.sigma
        sk = np.ones(len(self.curvatures)) if self.sigma_curvature is None else self.sigma_curvature
        return np.concatenate([sp, sp, sk])

    def vector(self) -> np.ndarray:
        """[x (mp), y (mp), κ (mc)]."""
        return np.concatenate([self.points[:, 0], self.points[:, 1], self.curvatures])


def check_count(value, name: str) -> None:
    """Refuse more than :data:`MAX_SENSORS` observations before converting them to an array."""
    try:
        n = len(value)
    except TypeError:  # None or a scalar: the other checks speak
        return
    if n > MAX_SENSORS:
        raise ValueError(f"{n} {name} exceed the limit of {MAX_SENSORS} sensors per estimate (memory and time grow "
                         "with them): subsample the observations")


def as_array(value, name: str, shape_hint: str) -> np.ndarray:
    """A finite float array, or a ValueError naming the argument.

    Strings, booleans, complex numbers and None are refused, not coerced (:func:`prbcas.core.checks.real_array`).
    """
    if value is None:
        raise ValueError(f"{name} must be numeric {shape_hint}, got None")
    arr = real_array(value, f"{name} must be numeric {shape_hint}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite (no NaN or inf) {shape_hint}")
    return arr


def check_arc_lengths(s, m: int, length: float, name: str) -> np.ndarray:
    """m arc lengths in [0, S]."""
    s = as_array(s, name, f"of shape ({m},)").ravel()
    if s.size != m:
        raise ValueError(f"{name} must have one arc length per observation ({m}), got {s.size}")
    if (s < 0).any() or (s > length * (1 + 1e-12)).any():
        raise ValueError(f"{name} must lie in [0, S] = [0, {length:g}] mm")
    return np.minimum(s, length)


def check_sigma(sigma, m: int, name: str) -> np.ndarray | None:
    """None (estimate the noise) or m positive standard deviations (a scalar is broadcast)."""
    if sigma is None:
        return None
    sig = as_array(sigma, name, f"(a positive scalar or {m} values)").ravel()
    if sig.size == 1:
        sig = np.full(m, float(sig[0]))
    if sig.size != m:
        raise ValueError(f"{name} must be a scalar or have one value per observation ({m}), got {sig.size}")
    if (sig <= 0).any():
        raise ValueError(f"{name} must be positive, got {sig.min():g}")
    check_sigma_range(sig, name)
    return sig


def check_sigma_range(sig, name: str) -> None:
    """σ in [SIGMA_MIN, SIGMA_MAX]: outside, σ² or the covariance would underflow or overflow."""
    lo, hi = float(np.min(sig)), float(np.max(sig))
    if lo < SIGMA_MIN or hi > SIGMA_MAX:
        bad = lo if lo < SIGMA_MIN else hi
        raise ValueError(f"{name} = {bad:g} is outside [{SIGMA_MIN:g}, {SIGMA_MAX:g}]: its square and the "
                         "covariance would not be normal floating-point numbers; state the noise in these units "
                         "(mm, 1/mm) within that range")
