"""The flexible member: length, flexural rigidity EI(s) and unloaded curvature κ0(s).

Units throughout prbcas are mm, N and N·mm: EI in N·mm², κ0 = 1/r in 1/mm (paper Section II, where
r(s) is the radius of curvature of Eq. 2).
"""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np

from ..core.caching import DerivedCache
from ..core.profiles.expressions import SafeExpression
from ..core.profiles.profile import POSITIVE_RANGE, Profile, as_profile, check_profile, evaluate_profile

#: Range accepted for EI (N·mm²): :data:`prbcas.core.profiles.profile.POSITIVE_RANGE`.
EI_RANGE = POSITIVE_RANGE
#: Unloaded turning ∫|κ0| ds (rad) above which a curvature is taken for a radius given by mistake: two turns.
PLAUSIBLE_TURNING = 4.0 * math.pi


class CurvatureWarning(UserWarning):
    """The unloaded member turns more than :data:`PLAUSIBLE_TURNING`: a radius given as the curvature?"""


def warn_if_radius(curvature, length: float, stacklevel: int = 2) -> None:
    """Warn (:class:`CurvatureWarning`) when ∫|κ0| ds over [0, S] exceeds :data:`PLAUSIBLE_TURNING`.

    ``curvature`` evaluates κ0 (1/mm) on an array of arc lengths (mm). The integral is Simpson's rule
    on 257 points; a profile that is not finite there is left to the other checks.
    """
    s = np.linspace(0.0, length, 257)
    with np.errstate(all="ignore"):
        k = np.abs(np.asarray(curvature(s), dtype=float))
        turn = float(np.sum(k * np.r_[1.0, np.tile([4.0, 2.0], 127), 4.0, 1.0]) * (s[1] - s[0]) / 3.0)
    if not math.isfinite(turn) or turn <= PLAUSIBLE_TURNING:
        return
    peak = float(np.max(k))
    warnings.warn(
        f"the unloaded member turns by {turn:.3g} rad ({turn / (2 * math.pi):.3g} full turns) over its "
        f"{length:g} mm: curvature is κ0 = 1/R in 1/mm; did you give a radius? (curvature={peak:g} means "
        f"R = {1.0 / peak:.3g} mm; for R = {peak:g} mm give curvature=1/{peak:g})", CurvatureWarning,
        stacklevel=stacklevel)


class Beam(DerivedCache):
    """A planar flexible member clamped at s = 0 and loaded at its tip s = S.

    Parameters
    ----------
    length : float
        Arc length S of the member (mm), positive and finite.
    EI : float, callable or str
        Flexural rigidity EI(s) (N·mm²) of Eq. (2)-(3): a positive number, a function of arc
        length s, or an expression string in ``s`` such as ``"17.185*(1 - s/100)"``. Must be finite
        and strictly positive on [0, S].
    curvature : float, callable or str, optional
        Unloaded curvature κ0(s) = 1/r(s) (1/mm) of Eq. (2); 0 (the default) for a straight member.
    name : str, optional
        A label used in reports.

    Notes
    -----
    Conventions (``docs/guide.md#conventions``, drawn in ``figures/conventions.png`` by
    ``studies/conventions.py``): units mm, N, N·mm. The member is clamped at s = 0 with its base at
    the origin and its tangent along +x (θ(0) = 0; θ is the tangent's angle from +x, counter-clockwise
    positive). κ0 > 0 curls it counter-clockwise, toward +y. A tip wrench [fx, fy, m] is a dead load
    in the base (global) frame; m > 0 is counter-clockwise (about +z).

    Callables are evaluated on NumPy arrays of arc length when they accept them, otherwise one float at
    a time. The member's properties enter the discretisation only through their values at the
    quadrature points, so any function of s works.
    """

    def __init__(self, length: float, EI: Profile, curvature: Profile = 0.0, name: str = ""):
        if isinstance(length, bool) or not isinstance(length, numbers.Real):
            raise ValueError(f"length must be a positive number (mm), got {length!r}")
        length = float(length)
        if not math.isfinite(length) or length <= 0.0:
            raise ValueError(f"length must be a positive finite number (mm), got {length!r}")
        self._length = length
        self._EI, self._EI_text = as_profile(EI, "EI")
        self._kappa, self._kappa_text = as_profile(curvature, "curvature")
        self.name = str(name)
        #: Mass per unit length (kg/m) when known (set by :meth:`tube` from ``density``), else None: kept
        #: for dynamics (``prbcas.to_mjcf(model, linear_density=beam.linear_density)``); statics ignore it.
        self.linear_density = None
        self._check()

    # -- validation ------------------------------------------------------------------------------
    def _check(self) -> None:
        """EI and κ0 finite on [0, S], EI > 0 on [0, S] (:func:`prbcas.core.profiles.profile.check_profile`)."""
        check_profile(self._EI, "EI", self._length, positive=True)
        check_profile(self._kappa, "curvature", self._length, positive=False)
        warn_if_radius(self.curvature, self._length, stacklevel=4)

    # -- properties ------------------------------------------------------------------------------
    @property
    def length(self) -> float:
        """Arc length S (mm)."""
        return self._length

    @property
    def is_straight(self) -> bool:
        """True when κ0 is identically zero (given as the number 0)."""
        return isinstance(self._kappa, float) and self._kappa == 0.0

    @property
    def is_uniform(self) -> bool:
        """True when EI is a constant number."""
        return isinstance(self._EI, float)

    def EI(self, s) -> np.ndarray:
        """Flexural rigidity EI(s) (N·mm²) at arc lengths ``s`` (mm)."""
        s = np.asarray(s, dtype=float)
        return evaluate_profile(self._EI, s.ravel()).reshape(s.shape)

    def curvature(self, s) -> np.ndarray:
        """Unloaded curvature κ0(s) = 1/r(s) (1/mm) at arc lengths ``s`` (mm)."""
        s = np.asarray(s, dtype=float)
        return evaluate_profile(self._kappa, s.ravel()).reshape(s.shape)

    def to_dict(self) -> dict:
        """Plain-data description (numbers or expression strings), when the profiles allow one.

        Raises
        ------
        ValueError
            If EI or the curvature is a Python callable, which has no plain-data form.
        """
        out = {"length": self._length, "name": self.name}
        for key, fn, text in (("EI", self._EI, self._EI_text), ("curvature", self._kappa, self._kappa_text)):
            if isinstance(fn, float):
                out[key] = fn
            elif isinstance(fn, SafeExpression):
                out[key] = text
            else:
                raise ValueError(
                    f"{key} is a Python callable; give it as a number or an expression string in s to "
                    "serialise the beam"
                )
        return out

    #: Keys of :meth:`to_dict` / :meth:`from_dict`.
    DICT_KEYS = ("length", "EI", "curvature", "name")

    @classmethod
    def from_dict(cls, data: dict) -> Beam:
        """Inverse of :meth:`to_dict`.

        Raises
        ------
        ValueError
            If ``data`` is not a mapping, lacks ``length`` or ``EI``, has keys other than
            :attr:`DICT_KEYS`, or holds invalid values.
        """
        if not isinstance(data, dict):
            raise ValueError(
                f"a beam must be a mapping with keys {', '.join(cls.DICT_KEYS)}, got {type(data).__name__}"
            )
        unknown = sorted(str(k) for k in data if k not in cls.DICT_KEYS)
        if unknown:
            raise ValueError(f"unknown beam key(s) {', '.join(unknown)}; allowed are {', '.join(cls.DICT_KEYS)}")
        missing = [k for k in ("length", "EI") if k not in data]
        if missing:
            raise ValueError(f"beam data lacks {' and '.join(missing)} (required)")
        name = data.get("name", "")
        if not isinstance(name, str):
            raise ValueError(f"beam name must be a string, got {name!r}")
        return cls(data["length"], data["EI"], data.get("curvature", 0.0), name=name)



    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Beam({label}length={self._length:g}, EI={self._EI_text}, curvature={self._kappa_text})"

    # -- from material and section ---------------------------------------------------------------
    @classmethod
    def tube(cls, length: float, E: float, outer_diameter: float, inner_diameter: float = 0.0,
             curvature: Profile = 0.0, density: float | None = None, name: str = "") -> Beam:
        """A member of circular (tube or solid) section from its material and diameters.

        EI = E·I with I = π (D⁴ − d⁴)/64 (:func:`tube_second_moment`).

        Parameters
        ----------
        length : float
            Arc length S (mm).
        E : float
            Young's modulus in N/mm² = MPa, prbcas's unit of stress (mm, N): a modulus in GPa is
            ×1000, e.g. nitinol's 60 GPa is ``E=60e3``.
        outer_diameter : float
            Outer diameter D (mm).
        inner_diameter : float, optional
            Inner diameter d (mm), 0 ≤ d < D; 0 (the default) for a solid wire.
        curvature : float, callable or str, optional
            Unloaded curvature κ0 = 1/R (1/mm), as for :class:`Beam`; R = 27 mm is ``1/27``.
        density : float, optional
            Mass density ρ of the material (kg/m³, e.g. 6450 for nitinol). Statics do not use it; it is
            kept as :attr:`linear_density` = ρ·π (D² − d²)/4 (kg/m) for dynamics.
        name : str, optional

        Examples
        --------
        >>> beam = Beam.tube(27.0, E=71e3, outer_diameter=0.406, inner_diameter=0.203, curvature=1 / 27)
        """
        E = positive_value(E, "E", "N/mm² = MPa (a modulus in GPa is x1000)")
        I = section_second_moment(outer_diameter, inner_diameter)
        beam = cls(length, E * I, curvature, name=name)
        beam.linear_density = section_linear_density(density, outer_diameter, inner_diameter)
        return beam

    # -- presets for the paper's members ---------------------------------------------------------
    @classmethod
    def catheter(cls) -> Beam:
        """Straight catheter of Section V-A: E = 350 MPa, I = 4.91e-2 mm⁴, S = 50 mm."""
        return cls(50.0, CATHETER_E * CATHETER_I, 0.0, name="catheter (V-A)")

    @classmethod
    def ctr_inner_tube(cls) -> Beam:
        """CTR inner tube of Table III: nitinol E = 71 GPa, d = 0.203/0.406 mm, r = 27 mm, S = 27 mm."""
        return cls(27.0, NITINOL_E * tube_second_moment(0.203, 0.406), 1.0 / 27.0, name="CTR inner tube (V-B)")

    @classmethod
    def variable_curvature_tube(cls) -> Beam:
        """Section V-C: the CTR inner tube with radius of curvature r(s) linear, 27 mm at s = 0 to 9 mm at s = S."""
        S = 27.0
        return cls(
            S,
            NITINOL_E * tube_second_moment(0.203, 0.406),
            f"1/(27 - 18*s/{S:g})",
            name="variable-curvature tube (V-C)",
        )

    @classmethod
    def variable_stiffness_catheter(cls) -> Beam:
        """Section V-D: the V-A catheter with EI(s) = EI·(1 − s/(2S))."""
        S = 50.0
        EI = CATHETER_E * CATHETER_I
        return cls(S, f"{EI!r}*(1 - s/(2*{S:g}))", 0.0, name="variable-stiffness catheter (V-D)")


#: Young's modulus of the V-A catheter (N/mm² = MPa).
CATHETER_E = 350.0
#: Second moment of area of the V-A catheter (mm⁴).
CATHETER_I = 4.91e-2
#: Young's modulus of nitinol used in V-B (N/mm²).
NITINOL_E = 71e3


def tube_second_moment(inner_diameter: float, outer_diameter: float) -> float:
    """Second moment of area I = π (D⁴ − d⁴)/64 of a tube (mm⁴) from its diameters (mm)."""
    if not 0.0 <= inner_diameter < outer_diameter:
        raise ValueError(
            f"need 0 <= inner_diameter < outer_diameter, got {inner_diameter!r} and {outer_diameter!r}"
        )
    return math.pi * (outer_diameter**4 - inner_diameter**4) / 64.0


def positive_value(value, name: str, unit: str) -> float:
    """``value`` as a positive finite float, or a one-line ValueError naming ``name`` and its ``unit``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number in {unit}, got {value!r}")
    return float(value)


def section_second_moment(outer_diameter, inner_diameter) -> float:
    """I (mm⁴) of a circular section from checked diameters (mm)."""
    D = positive_value(outer_diameter, "outer_diameter", "mm")
    if isinstance(inner_diameter, bool) or not isinstance(inner_diameter, numbers.Real) \
            or not math.isfinite(inner_diameter):
        raise ValueError(f"inner_diameter must be a finite number in mm (0 for a solid wire), got {inner_diameter!r}")
    return tube_second_moment(float(inner_diameter), D)


def section_linear_density(density, outer_diameter: float, inner_diameter: float) -> float | None:
    """Mass per length ρ·A (kg/m) from density ρ (kg/m³) and the section's area A (mm² → m²); None if no ρ."""
    if density is None:
        return None
    rho = positive_value(density, "density", "kg/m³ (e.g. 6450 for nitinol)")
    area_mm2 = math.pi * (float(outer_diameter) ** 2 - float(inner_diameter) ** 2) / 4.0
    return rho * area_mm2 * 1e-6
