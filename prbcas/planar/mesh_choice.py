"""The cheapest collocation mesh that keeps a member's shapes within a tolerance, checked by solving.

The default ``Mesh(16, 5)`` is chosen to be safe on every paper member, including large deflections
of the catheter; a smooth member needs far less (the CTR tube's tips are the same to 1e-14·S on
``Mesh(3, 5)``, a fifth of the work: ``studies/benchmarks/work_precision.py``). :func:`coarsest_mesh`
finds such a mesh for a given member and load set by measurement, not by a bound: it solves a
sample of the loads on a fine reference mesh and on candidate meshes in order of size, and returns
the first whose shapes match the reference everywhere on the sample.

What it checks is what the PRB fits use: x, y (relative to S) and θ (rad) of the centreline at
evenly spaced arc lengths (the tip included), for every sampled load. The sample is evenly spread
over the continuation order of the loads and includes the loads of largest force and largest
moment, where the deformation is largest; loads between the sampled ones are not checked, so the
returned report says how many were.
"""

from __future__ import annotations

import numpy as np

from .collocation import Mesh
from .loads import LoadSet
from .member import Beam
from .solve import continuation_order, solve_beams

#: Candidate meshes in order of unknowns (K·d); each must pass Mesh.check_member for the member.
CANDIDATES = ((2, 4), (3, 4), (2, 6), (3, 5), (4, 5), (5, 5), (6, 5), (8, 5), (12, 5), (16, 5),
              (24, 5), (32, 5), (48, 5), (64, 5))
#: The reference mesh when none is given: finer than every candidate, in K and in degree.
REFERENCE = Mesh(96, 6)


def coarsest_mesh(beam: Beam, loads, tol: float = 1e-10, *, sample: int = 64, points: int = 21,
                  reference: Mesh | None = None, candidates=None) -> tuple[Mesh, dict]:
    """The candidate mesh with the fewest unknowns whose shapes match the reference's within ``tol``.

    Parameters
    ----------
    beam : Beam
    loads : LoadSet or array_like (N, 3)
        The loads the mesh is for (N, N, N·mm).
    tol : float
        Largest allowed difference from the reference: of x and y relative to S, and of θ in rad,
        at every checked arc length of every sampled load. In (0, 1e-3].
    sample : int
        How many loads to solve (at most N; the loads of largest |f| and |m| are added). 2 to 10 000.
    points : int
        Arc lengths checked per load, evenly spaced over [0, S]. 2 to 1000.
    reference : Mesh, optional
        Default :data:`REFERENCE`, ``Mesh(96, 6)``.
    candidates : sequence of Mesh, optional
        Default :data:`CANDIDATES`, in order of unknowns; those finer than ``reference`` or refused
        by :meth:`Mesh.check_member` are skipped.

    Returns
    -------
    mesh : Mesh
        The first candidate that passed, or ``reference`` if none did (then ``report["met"]`` is False).
    report : dict
        ``met``, ``tol``, ``n_loads``, ``n_sampled``, ``reference`` and ``tried``: per candidate its
        mesh, its largest difference (``max_deviation``; None where a solve failed), the failed
        loads and whether it passed, in the order tried (the search stops at the first pass).

    Raises
    ------
    ValueError
        For a beam that is not a Beam, a tolerance, sample or point count out of range, bad loads,
        or sampled loads that fail on the reference mesh.
    """
    if not isinstance(beam, Beam):
        raise ValueError(f"beam must be a prbcas.Beam, got {type(beam).__name__}")
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (0 < tol <= 1e-3):
        raise ValueError(f"tol must be a number in (0, 1e-3] (relative to S and in rad), got {tol!r}")
    for name, value, lo, hi in (("sample", sample, 2, 10_000), ("points", points, 2, 1000)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    if not isinstance(loads, LoadSet):
        loads = LoadSet(loads)
    if len(loads) == 0:
        raise ValueError("loads must hold at least one load")
    reference = reference or REFERENCE
    if not isinstance(reference, Mesh):
        raise ValueError(f"reference must be a prbcas.Mesh, got {type(reference).__name__}")
    cands = [Mesh(*c) if not isinstance(c, Mesh) else c for c in (candidates or CANDIDATES)]
    ref_size = reference.intervals * reference.degree
    cands = [m for m in cands if m.intervals * m.degree < ref_size]

    W = loads.wrenches
    order = continuation_order(W)
    picks = set(order[np.unique(np.linspace(0, len(W) - 1, min(sample, len(W))).round().astype(int))].tolist())
    picks |= {int(np.argmax(np.hypot(W[:, 0], W[:, 1]))), int(np.argmax(np.abs(W[:, 2])))}
    subset = loads.subset(np.array(sorted(picks)))
    S = beam.length
    s = np.linspace(0.0, S, points)

    ref = solve_beams(beam, subset, mesh=reference)
    if not ref.success.all():
        raise ValueError(f"{ref.n_failed} of {len(subset)} sampled loads fail on the reference mesh "
                         f"Mesh({reference.intervals}, {reference.degree}) (statuses: "
                         f"{sorted(set(map(str, ref.status)))}); no mesh can be checked against it")
    ref_shape = ref.shape(s)
    report = {"met": False, "tol": float(tol), "n_loads": len(loads), "n_sampled": len(subset),
              "reference": f"Mesh({reference.intervals}, {reference.degree})", "tried": []}
    for mesh in cands:
        try:
            mesh.check_member(beam)
        except ValueError:
            continue  # it cannot resolve the unloaded shape at all
        sol = solve_beams(beam, subset, mesh=mesh)
        entry = {"mesh": f"Mesh({mesh.intervals}, {mesh.degree})", "failed": int(sol.n_failed),
                 "max_deviation": None, "passed": False}
        if sol.success.all():
            d = np.abs(sol.shape(s) - ref_shape)
            entry["max_deviation"] = float(max(d[..., :2].max() / S, d[..., 2].max()))
            entry["passed"] = entry["max_deviation"] <= tol
        report["tried"].append(entry)
        if entry["passed"]:
            report["met"] = True
            return mesh, report
    return reference, report
