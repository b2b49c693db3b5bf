"""Published fixed-parameter PRB models of a straight uniform cantilever, as baselines.

Each function returns a :class:`~prbcas.planar.chain.model.PRBModel` built from a published table of
*characteristic radius factors* γ_i (segment lengths as fractions of the beam length L) and
*stiffness coefficients* (joint stiffness in units of EI/L). The first segment of length γ0·L is
rigid and carries no joint: it is the chain's ``base_length`` (see :mod:`prbcas.planar.chain`), so the
tip pose, Jacobian (Eq. 6-7) and equilibrium of these models are the same code as for the models
of Algorithm 2.

Stiffness convention
--------------------
The 3R models (Su 2009; Chen, Xiong and Huang 2011) give dimensionless coefficients k̄_i with
k_i = k̄_i·EI/L, L the length of the whole beam (not of a segment). Two checks support this reading
and are in ``tests/planar/test_classic.py``: under a pure end moment M the chain's tip rotation is
M·Σ 1/k_i = (ML/EI)·Σ 1/k̄_i, and Σ 1/k̄_i = 1.007 (Su) and 0.999 (Chen), i.e. the exact circular
arc θ = ML/EI of a uniform beam; and under a vertical end force the tip then stays within 2% of L
of the elliptic-integral solution up to α² = PL²/EI = 10 (measured: Su 1.91%, Chen 1.44%).
Reading k̄_i·EI/(γ_i L) instead would make the chain about 3.4 times too stiff (error > 10% of L
at α² = 5).

Howell's 1R model gives K_Θ with the spring constant K = γ·K_Θ·EI/L (Howell and Midha 1995,
Howell 2001 Sec. 5.3): the transverse force F_t on the pseudo-rigid link of length γL balances
K·Θ = F_t·γL, i.e. F_t L²/EI = K_Θ·Θ.

These coefficients were fitted for straight beams of uniform EI only, so every function refuses a
curved or non-uniform :class:`~prbcas.beam.Beam`.
"""

from __future__ import annotations

import numpy as np

from .. import Beam
from ..chain import PRBModel

#: Samples of EI(s) and κ0(s) used to decide whether a Beam is straight and uniform.
_CHECK_SAMPLES = 201
#: Relative spread of EI(s) accepted as "uniform".
_UNIFORM_RTOL = 1e-9

#: Howell and Midha (1995): vertical end force (n = 0), optimised values.
HOWELL_1R = {"gamma": 0.8517, "K_theta": 2.67617, "c_theta": 1.2385}
#: Howell (2001), the rounded values commonly used in design.
HOWELL_1R_ROUNDED = {"gamma": 0.85, "K_theta": 2.65, "c_theta": 1.24}
#: Su (2009), J. Mechanisms Robotics 1(2), 021008: γ0..γ3 and k̄1..k̄3.
SU_3R = {"gamma": (0.10, 0.35, 0.40, 0.15), "k": (3.51, 2.99, 2.58)}
#: Chen, Xiong and Huang (2011), Precision Engineering 35(3) 505-511: γ0..γ3 and k̄1..k̄3.
CHEN_3R = {"gamma": (0.125, 0.35, 0.388, 0.136), "k": (3.25, 2.84, 2.95)}


def _straight_uniform(beam, model: str) -> tuple[float, float]:
    """(L, EI) of a straight uniform Beam; ValueError naming ``model`` otherwise."""
    if not isinstance(beam, Beam):
        raise ValueError(f"beam must be a prbcas.Beam, got {type(beam).__name__}")
    L = beam.length
    s = np.linspace(0.0, L, _CHECK_SAMPLES)
    EI = beam.EI(s)
    kappa = beam.curvature(s)
    if np.abs(kappa).max() * L > 0.0:
        i = int(np.argmax(np.abs(kappa)))
        raise ValueError(
            f"{model} applies to straight beams only (its coefficients were fitted for a straight "
            f"cantilever), but {beam!r} has curvature {kappa[i]:g} 1/mm at s = {s[i]:g} mm; "
            "use prbcas.fit_prb for curved members"
        )
    spread = (EI.max() - EI.min()) / EI.max()
    if spread > _UNIFORM_RTOL:
        raise ValueError(
            f"{model} applies to beams of uniform EI only, but {beam!r} has EI from {EI.min():g} to "
            f"{EI.max():g} N·mm² along its length; use prbcas.fit_prb for non-uniform members"
        )
    return L, float(EI[0])


def _chain(L, EI, gammas, kbar, info) -> PRBModel:
    g = np.asarray(gammas, dtype=float)
    return PRBModel(
        lengths=g[1:] * L,
        stiffness=np.asarray(kbar, dtype=float) * EI / L,
        phi0=np.zeros(g.size - 1),
        tip_offset=0.0,
        base_length=g[0] * L,
        info=info,
    )


def howell_1r(beam: Beam, rounded: bool = False) -> PRBModel:
    """Howell's 1R pseudo-rigid-body model of a cantilever under a vertical end force.

    A rigid segment of length (1 − γ)L along the x axis, one pin joint, and a pseudo-rigid link
    of length γL with a torsional spring K = γ·K_Θ·EI/L (Howell and Midha 1995, "Parametric
    deflection approximations for end-loaded, large-deflection beams in compliant mechanisms",
    J. Mech. Des. 117(1) 156-165; paper ref. [15]; Howell, *Compliant Mechanisms*, 2001, Sec. 5.3).

    Values, for a vertical end force (load ratio n = 0):

    * default: γ = 0.8517, K_Θ = 2.67617 (the optimised values), so K = 2.27929·EI/L;
    * ``rounded=True``: γ = 0.85, K_Θ = 2.65, the values commonly used in design.

    Howell states that the tip of the 1R chain stays within 0.5% (of the tip deflection) of the
    beam's tip path for pseudo-rigid-body angles Θ <= 64.3° (reproduced in the tests), and gives
    Θ <= 58.5° as the range of K_Θ. Under the load itself, with K_Θ constant, the tip error is
    larger: up to 1.0% of L for Θ <= 58.5° (worst near α² = 1), 1.7% at α² = 10.
    Only the vertical-force values are implemented; Howell tabulates γ(n), K_Θ(n) for inclined
    forces, which this baseline deliberately does not use.

    Parameters
    ----------
    beam : Beam
        A straight cantilever of uniform EI.
    rounded : bool
        Use the rounded γ = 0.85, K_Θ = 2.65 instead of 0.8517, 2.67617.

    Returns
    -------
    PRBModel
        One joint at x = (1 − γ)L, ``base_length`` = (1 − γ)L. Note that the chain's tip angle is
        Θ; the beam's tip angle is approximately c_θ·Θ with c_θ = 1.2385 (1.24 rounded), which a
        constant ``tip_offset`` cannot express, so the model's tip *angle* is not an estimate of
        the beam's (``info["c_theta"]`` records the factor).

    Raises
    ------
    ValueError
        For a curved or non-uniform beam.
    """
    L, EI = _straight_uniform(beam, "howell_1r")
    p = HOWELL_1R_ROUNDED if rounded else HOWELL_1R
    g, K = p["gamma"], p["K_theta"]
    info = {
        "method": "classic: Howell 1R" + (" (rounded 0.85/2.65)" if rounded else ""),
        "source": "Howell & Midha 1995, J. Mech. Des. 117(1):156-165",
        "gamma": g, "K_theta": K, "c_theta": p["c_theta"],
        "stiffness_convention": "K = gamma*K_theta*EI/L",
    }
    return _chain(L, EI, (1.0 - g, g), (g * K,), info)


def su_3r(beam: Beam) -> PRBModel:
    """Su's PRB 3R model of a cantilever under combined tip loads.

    Four rigid segments γ0·L (rigid base, no joint), γ1·L, γ2·L, γ3·L joined by three pin joints
    with springs k_i = k̄_i·EI/L (H.-J. Su, "A pseudorigid-body 3R model for determining large
    deflection of cantilever beams subject to tip loads", J. Mechanisms Robotics 1(2) 021008, 2009;
    paper ref. [16]):

    γ0, γ1, γ2, γ3 = 0.10, 0.35, 0.40, 0.15;  k̄1, k̄2, k̄3 = 3.51, 2.99, 2.58.

    The stiffness convention k = k̄·EI/L (L the beam length) is the one under which the pure-moment
    rotation is the exact arc (Σ 1/k̄_i = 1.007) and the vertical-force tip error stays within 2%
    of L up to α² = 10 (measured 1.91%; see the module notes and ``tests/planar/test_classic.py``). Su
    reports a largest error of 1.2% against FEA; his error measure and load domain differ from
    the tip distance over α² <= 10 used here.

    Parameters
    ----------
    beam : Beam
        A straight cantilever of uniform EI.

    Returns
    -------
    PRBModel
        3 joints, ``base_length`` = 0.10·L.

    Raises
    ------
    ValueError
        For a curved or non-uniform beam.
    """
    L, EI = _straight_uniform(beam, "su_3r")
    info = {
        "method": "classic: Su 3R",
        "source": "Su 2009, J. Mechanisms Robotics 1(2):021008",
        "gamma": list(SU_3R["gamma"]), "k_bar": list(SU_3R["k"]),
        "stiffness_convention": "k_i = k_bar_i*EI/L",
    }
    return _chain(L, EI, SU_3R["gamma"], SU_3R["k"], info)


def chen_3r(beam: Beam) -> PRBModel:
    """Chen, Xiong and Huang's PSO-optimised PRB 3R model of a cantilever under tip loads.

    The layout of :func:`su_3r` with the parameters found by an improved particle swarm optimiser
    (G. Chen, B. Xiong, X. Huang, "Finding the optimal characteristic parameters for 3R
    pseudo-rigid-body model using an improved particle swarm optimizer", Precision Engineering
    35(3) 505-511, 2011; paper ref. [17]):

    γ0, γ1, γ2, γ3 = 0.125, 0.35, 0.388, 0.136;  k̄1, k̄2, k̄3 = 3.25, 2.84, 2.95,  k_i = k̄_i·EI/L.

    The four γ as quoted sum to 0.999, not 1 (rounding in the quoted values). prbcas divides
    them by their sum, so the chain has the beam's length (every segment 0.1% longer); without it
    the tip would fall 0.1% of L short of the beam even unloaded.

    Takes the straight cantilever of uniform EI that :func:`su_3r` takes, and refuses a curved or
    non-uniform one in the same way; the 3-joint chain it returns has ``base_length`` = 0.125·L/0.999.
    """
    L, EI = _straight_uniform(beam, "chen_3r")
    g = np.asarray(CHEN_3R["gamma"], dtype=float)
    info = {
        "method": "classic: Chen-Xiong-Huang 3R (PSO)",
        "source": "Chen, Xiong & Huang 2011, Precision Engineering 35(3):505-511",
        "gamma": g.tolist(), "gamma_normalised": (g / g.sum()).tolist(), "k_bar": list(CHEN_3R["k"]),
        "stiffness_convention": "k_i = k_bar_i*EI/L",
    }
    return _chain(L, EI, g / g.sum(), CHEN_3R["k"], info)


__all__ = ["howell_1r", "su_3r", "chen_3r", "HOWELL_1R", "HOWELL_1R_ROUNDED", "SU_3R", "CHEN_3R"]
