"""Buckling of the trivial branch: the load factor at which the unloaded shape loses stability.

For a straight member under a pure axial force (more generally, a wrench under which the unloaded
shape is itself an equilibrium), Newton and IPOPT started from that shape stay on it beyond the
buckling load: it is a saddle of Π_h (Eq. 3/9), between two symmetric buckled branches. The load
factor λ* of the first bifurcation follows from the Hessian alone, ∇²Π_h = H0 + λG at the unloaded
shape, so a caller can say "the load exceeds the buckling load λ*·|w|" instead of only "unstable".
"""

from __future__ import annotations

import numpy as np

from ..core.options import ContinuumOptions
from .collocation import discretise


def buckling_load_factor(beam, wrench, mesh=None, options: ContinuumOptions | None = None) -> float | None:
    """λ* at which the *unloaded* shape loses stability under λ·w, or None if it is no equilibrium under w.

    When the unloaded shape is itself an equilibrium under w (a straight member under a pure axial
    force), ∇²Π_h there is H0 + λG with G the load part of the Hessian (linear in w), and λ* is the
    smallest λ > 0 making it singular: 1/μ_max of the pencil −L⁻¹GL⁻ᵀ (H0 = LLᵀ). λ* < 1 means the
    wrench exceeds the discrete model's buckling load λ*·|w| (for a uniform cantilever, π²EI/(4S²)).

    Parameters
    ----------
    beam : Beam
    wrench : array_like (3,)
        [fx, fy, m] (N, N, N·mm).
    mesh : Mesh, optional
    options : ContinuumOptions, optional
        Its ``residual_tol`` decides whether the unloaded shape is an equilibrium under w.

    Returns
    -------
    float or None
        λ*, or None when the unloaded shape is no equilibrium under w or never loses stability.
    """
    options = options or ContinuumOptions()
    col = discretise(beam, mesh)
    z0, w = col.z_unloaded, np.asarray(wrench, dtype=float)
    g = np.abs(np.asarray(col.gradient(z0, w))).max() / col.residual_scale(*w)
    if not g <= options.residual_tol:  # not an equilibrium under w: no trivial branch to buckle from
        return None
    H0 = np.asarray(col.hessian(z0, np.zeros(3)))
    G = np.asarray(col.hessian(z0, w)) - H0
    L = np.linalg.cholesky(H0)
    Li = np.linalg.inv(L)
    mu = np.linalg.eigvalsh(-Li @ G @ Li.T).max()
    return float(1.0 / mu) if mu > 0 else None
