"""prbcas.coarsest_mesh: the mesh it returns must hold its tolerance on loads and arc lengths it did
not check, against an independent, finer reference (Mesh(64, 8), not the search's Mesh(96, 6))."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar.collocation import Mesh

FINE = Mesh(64, 8)


def _deviation(beam, loads, mesh, points=41):
    """Largest difference from FINE over every load: x, y relative to S, θ in rad."""
    s = np.linspace(0.0, beam.length, points)
    a = prbcas.solve_beams(beam, loads, mesh=mesh)
    b = prbcas.solve_beams(beam, loads, mesh=FINE)
    assert a.success.all() and b.success.all()
    d = np.abs(a.shape(s) - b.shape(s))
    return max(d[..., :2].max() / beam.length, d[..., 2].max())


@pytest.mark.parametrize("member, tol", [("ctr", 1e-10), ("catheter", 1e-8)])
def test_the_chosen_mesh_holds_on_every_load(member, tol):
    if member == "ctr":
        beam = prbcas.Beam.ctr_inner_tube()
        grid = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    else:
        beam = prbcas.Beam.catheter()
        grid = prbcas.LoadSet.polar(f=(0, 0.004, 11), psi=(0, 2 * np.pi, 31), m=(-0.25, 0.25, 10))
    loads = grid.subset(np.arange(0, len(grid), 10))
    mesh, report = prbcas.coarsest_mesh(beam, loads, tol=tol, sample=32)
    assert report["met"] and report["tried"][-1]["passed"]
    assert report["n_sampled"] < len(loads)
    assert mesh.intervals * mesh.degree < Mesh().intervals * Mesh().degree or member == "catheter"
    # every load (not only the sample), at twice the arc lengths, against another reference; the
    # 1e-13 allows for the references' own difference (both are converged far below tol)
    assert _deviation(beam, loads, mesh) <= tol + 1e-13
    # and the candidate tried just before it did not meet tol on the sample
    if len(report["tried"]) > 1:
        before = report["tried"][-2]
        assert not before["passed"]


def test_no_candidate_meets_an_unreachable_tolerance():
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 4), m=(0, 0.2, 2))
    mesh, report = prbcas.coarsest_mesh(beam, loads, tol=1e-17, candidates=[Mesh(2, 4), Mesh(3, 4)])
    assert not report["met"] and mesh == prbcas.coarsest_mesh.__globals__["REFERENCE"]
    assert [t["mesh"] for t in report["tried"]] == ["Mesh(2, 4)", "Mesh(3, 4)"]
    assert all(t["max_deviation"] > 1e-17 for t in report["tried"])


@pytest.mark.parametrize("kwargs, match", [
    (dict(tol=0.0), "tol must be"), (dict(tol=-1e-9), "tol must be"), (dict(tol=float("nan")), "tol must be"),
    (dict(tol="1e-9"), "tol must be"), (dict(tol=True), "tol must be"), (dict(tol=0.1), "tol must be"),
    (dict(sample=1), "sample must be"), (dict(sample=2.5), "sample must be"), (dict(points=1), "points must be"),
    (dict(reference=(16, 5)), "reference must be"),
])
def test_bad_arguments_are_refused(kwargs, match):
    beam = prbcas.Beam.ctr_inner_tube()
    with pytest.raises(ValueError, match=match):
        prbcas.coarsest_mesh(beam, [[0.001, 0.0, 0.0]], **kwargs)


def test_a_beam_that_is_not_a_beam_is_refused():
    with pytest.raises(ValueError, match="beam must be a prbcas.Beam"):
        prbcas.coarsest_mesh("ctr", [[0.001, 0.0, 0.0]])
