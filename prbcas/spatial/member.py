"""The spatial member: a Kirchhoff rod with bending stiffness, torsional stiffness and precurvature.

Units are mm, N and N·mm: EI and GJ in N·mm², curvatures in 1/mm. The material frame at s = 0 is
d3 = +x (tangent), d1 = +y, d2 = +z; the constitutive law is m = R K (u − u0) with
K = diag(EI1, EI2, GJ) and u the curvature (u1, u2 bending about d1, d2; u3 twist) in the material
frame. A planar :class:`prbcas.Beam` bends about d2 (its κ0 curls the tangent toward +y = d1), so it
maps to EI2 = EI and u0 = (0, κ0, 0).

Profiles (each of EI1, EI2, GJ, u0_1, u0_2, u0_3) are handled exactly as :class:`prbcas.Beam`
handles its own: a number, a function of arc length s, or a safe expression string in ``s``, with
the same validation over [0, S] (a Beam per profile does the checking and the evaluation).
"""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Sequence

import numpy as np

from ..core.caching import DerivedCache
from ..planar.member import (
    NITINOL_E,
    Beam,
    CurvatureWarning,
    positive_value,
    section_linear_density,
    section_second_moment,
    tube_second_moment,
)

#: Poisson's ratio of nitinol used for the CTR preset's GJ = EI/(1 + ν) (Rod.ctr_inner_tube).
NITINOL_POISSON = 0.33


def _as_sequence(value):
    """A list/tuple as it is, a 1-D NumPy array as a list of its entries (so ``np.array([88, 44])``
    is taken like ``[88, 44]``), anything else (a number, a string, a function) as None."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        return [v.item() if isinstance(v, np.generic) else v for v in value]
    if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
        return value
    return None


def _is_pair(value, size: int) -> bool:
    seq = _as_sequence(value)
    return seq is not None and len(seq) == size


def _profile(length: float, value, name: str, positive: bool) -> Beam:
    """Validate one profile by the checks of :class:`prbcas.Beam` and keep the Beam as its evaluator."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CurvatureWarning)
            beam = Beam(length, value, 0.0) if positive else Beam(length, 1.0, value)
        for w in caught:  # re-issued at the caller of Rod(...), naming the profile
            warnings.warn(f"{name}: {w.message}", w.category, stacklevel=4)
        return beam
    except ValueError as exc:
        text = str(exc)
        for old in ("EI", "curvature"):
            if text.startswith(old):
                text = name + text[len(old):]
                break
        raise ValueError(text) from None


class Rod(DerivedCache):
    """A spatial Kirchhoff rod (inextensible, unshearable) clamped at s = 0, loaded at s = S.

    Parameters
    ----------
    length : float
        Arc length S (mm).
    EI : profile or pair of profiles
        Bending stiffness (N·mm²): one profile for an isotropic section, or (EI1, EI2) about d1 and
        d2. A profile is a positive number, a function of s or an expression string in ``s``.
    GJ : profile
        Torsional stiffness (N·mm²), positive.
    curvature : profile or three profiles, optional
        Intrinsic curvature u0(s) in the material frame (1/mm): a single profile is a planar κ0,
        u0 = (0, κ0, 0) (the member curls toward +y as a planar Beam does); three give (u1, u2, u3),
        u3 being a pretwist rate.
    name : str, optional

    Raises
    ------
    ValueError
        For a non-positive length, or a profile that is not finite (positive for stiffness) on [0, S].

    Notes
    -----
    Conventions (``docs/guide.md#conventions``, drawn in ``figures/conventions.png`` by
    ``studies/conventions.py``): units mm, N, N·mm. The rod is clamped at s = 0 with its base at the
    origin; its material frame R = [d1 d2 d3] there is d1 = +y, d2 = +z, d3 = +x (the tangent). A
    planar κ0 > 0 curls it toward +y = d1 (counter-clockwise about +z, as a :class:`prbcas.Beam`).
    A tip wrench [fx, fy, fz, mx, my, mz] is a dead load in the base (global) frame.
    """

    def __init__(self, length, EI, GJ, curvature=0.0, name: str = ""):
        if isinstance(length, bool) or not isinstance(length, numbers.Real) or not np.isfinite(length) \
                or length <= 0:
            raise ValueError(f"length must be a positive finite number (mm), got {length!r}")
        S = float(length)
        self._length = S
        EI = _as_sequence(EI) if _as_sequence(EI) is not None else EI
        curvature = _as_sequence(curvature) if _as_sequence(curvature) is not None else curvature
        bend = EI if _is_pair(EI, 2) else (EI, EI)
        if isinstance(EI, Sequence) and not isinstance(EI, str) and not _is_pair(EI, 2):
            raise ValueError(f"EI must be one stiffness profile or a pair (EI1, EI2), got {len(EI)} entries")
        self._isotropic = not _is_pair(EI, 2)
        if _is_pair(curvature, 3):
            u0 = tuple(curvature)
            self._planar_curvature = False
        elif isinstance(curvature, Sequence) and not isinstance(curvature, str):
            raise ValueError("curvature must be one planar profile κ0 or three profiles (u1, u2, u3) in the "
                             f"material frame, got {len(curvature)} entries")
        else:
            u0 = (0.0, curvature, 0.0)
            self._planar_curvature = True
        self._stiff = [_profile(S, bend[0], "EI1" if not self._isotropic else "EI", True),
                       _profile(S, bend[1], "EI2" if not self._isotropic else "EI", True),
                       _profile(S, GJ, "GJ", True)]
        self._u0 = [_profile(S, u, f"curvature u{i + 1}" if not self._planar_curvature else "curvature", False)
                    for i, u in enumerate(u0)]
        self._spec = {"EI": EI, "GJ": GJ, "curvature": curvature}
        self.name = str(name)
        #: Mass per unit length (kg/m) when known (set by :meth:`tube` from ``density``), else None.
        self.linear_density = None

    @property
    def length(self) -> float:
        """Arc length S (mm)."""
        return self._length

    def stiffness(self, s) -> np.ndarray:
        """Diagonal of K = diag(EI1, EI2, GJ) (N·mm²) at arc lengths ``s``: shape (len(s), 3)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.stack([self._stiff[0].EI(s), self._stiff[1].EI(s), self._stiff[2].EI(s)], axis=-1)

    def curvature(self, s) -> np.ndarray:
        """Intrinsic curvature u0 (1/mm) in the material frame at arc lengths ``s``: (len(s), 3)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.stack([u.curvature(s) for u in self._u0], axis=-1)

    @property
    def is_planar(self) -> bool:
        """True when the rod has an in-plane curvature only (u0 = (0, κ0, 0)), as a planar Beam."""
        return self._planar_curvature

    @classmethod
    def from_beam(cls, beam: Beam, GJ) -> Rod:
        """The spatial rod of a planar :class:`prbcas.Beam`: EI and κ0 as the beam's, with torsion GJ.

        Number and expression profiles are carried over as such; callable ones as the beam's own
        evaluators.
        """
        if not isinstance(beam, Beam):
            raise ValueError(f"beam must be a prbcas.Beam, got {type(beam).__name__}")
        try:
            d = beam.to_dict()
            EI, kappa = d["EI"], d["curvature"]
        except ValueError:  # a callable profile: use the beam's evaluators
            EI, kappa = beam.EI, beam.curvature
        return cls(beam.length, EI, GJ, curvature=kappa, name=beam.name)

    @classmethod
    def tube(cls, length, E, outer_diameter, inner_diameter=0.0, *, G=None, poisson=None, curvature=0.0,
             density=None, name: str = "") -> Rod:
        """An isotropic rod of circular (tube or solid) section from its material and diameters.

        EI = E·I with I = π (D⁴ − d⁴)/64 and GJ = G·J with J = 2I (polar moment of a circle).

        Parameters
        ----------
        length : float
            Arc length S (mm).
        E : float
            Young's modulus in N/mm² = MPa (a modulus in GPa is ×1000: 60 GPa is ``E=60e3``).
        outer_diameter, inner_diameter : float
            Diameters D and d (mm), 0 ≤ d < D; d = 0 (the default) for a solid wire.
        G : float, optional
            Shear modulus in N/mm² = MPa. Give G or ``poisson``, not both.
        poisson : float, optional
            Poisson's ratio ν in (−1, 0.5]: G = E/(2(1 + ν)).
        curvature : profile or three profiles, optional
            Intrinsic curvature (1/mm), as for :class:`Rod`: a planar κ0 = 1/R, R = 27 mm is ``1/27``.
        density : float, optional
            Mass density ρ (kg/m³), kept as :attr:`linear_density` = ρ·π (D² − d²)/4 (kg/m) for dynamics.
        name : str, optional

        Examples
        --------
        >>> rod = Rod.tube(27.0, E=71e3, outer_diameter=0.406, inner_diameter=0.203, poisson=0.33, curvature=1 / 27)
        """
        E = positive_value(E, "E", "N/mm² = MPa (a modulus in GPa is x1000)")
        I = section_second_moment(outer_diameter, inner_diameter)
        if (G is None) == (poisson is None):
            raise ValueError("give the shear modulus G (N/mm² = MPa) or Poisson's ratio poisson, exactly one")
        if G is not None:
            G = positive_value(G, "G", "N/mm² = MPa (a modulus in GPa is x1000)")
        else:
            if isinstance(poisson, bool) or not isinstance(poisson, numbers.Real) or not -1.0 < poisson <= 0.5:
                raise ValueError(f"poisson must be a number in (-1, 0.5], got {poisson!r}")
            G = E / (2.0 * (1.0 + float(poisson)))
        rod = cls(length, E * I, G * 2.0 * I, curvature=curvature, name=name)
        rod.linear_density = section_linear_density(density, outer_diameter, inner_diameter)
        return rod

    @classmethod
    def ctr_inner_tube(cls) -> Rod:
        """CTR inner tube of Table III in 3D: nitinol E = 71 GPa, d = 0.203/0.406 mm, r = 27 mm,
        S = 27 mm, and GJ = EI/(1 + ν) (J = 2I, G = E/(2(1 + ν))) with ν = 0.33."""
        EI = NITINOL_E * tube_second_moment(0.203, 0.406)
        return cls(27.0, EI, EI / (1.0 + NITINOL_POISSON), curvature=1.0 / 27.0, name="CTR inner tube (3D)")

    def to_dict(self) -> dict:
        """Plain data (numbers or expression strings) of the rod.

        Raises
        ------
        ValueError
            If a profile is a Python callable, which has no plain-data form.
        """
        def plain(v, key):
            if _is_pair(v, 2) or _is_pair(v, 3):
                return [plain(x, key) for x in v]
            if isinstance(v, (str, numbers.Real)) and not isinstance(v, bool):
                return v if isinstance(v, str) else float(v)
            raise ValueError(f"{key} is a Python callable; give it as a number or an expression string in s")

        return {"length": self._length, "name": self.name,
                **{k: plain(v, k) for k, v in self._spec.items()}}

    @classmethod
    def from_dict(cls, data: dict) -> Rod:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise ValueError(f"a rod must be a mapping with keys length, EI, GJ, curvature, name; got "
                             f"{type(data).__name__}")
        unknown = sorted(set(data) - {"length", "EI", "GJ", "curvature", "name"})
        if unknown:
            raise ValueError(f"unknown rod key(s) {', '.join(unknown)}; allowed are length, EI, GJ, curvature, name")
        missing = [k for k in ("length", "EI", "GJ") if k not in data]
        if missing:
            raise ValueError(f"rod data lacks {' and '.join(missing)} (required)")
        return cls(data["length"], data["EI"], data["GJ"], data.get("curvature", 0.0), name=data.get("name", ""))



    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Rod({label}length={self._length:g}, EI={self._spec['EI']!r}, GJ={self._spec['GJ']!r}, " \
               f"curvature={self._spec['curvature']!r})"
