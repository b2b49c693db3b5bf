"""First use: the development tools the README names install from an extra; the CLI's first-use options."""

import tomllib

from paths import REPO


def test_the_dev_extra_installs_the_readme_development_tools():
    """README.md's Development section runs ``python -m pytest`` and ``ruff check .``: both from ``.[dev]``."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = project["optional-dependencies"]
    dev = extras["dev"]
    assert any(req.split(">")[0].split("=")[0].strip() == "ruff" for req in dev), dev
    assert "prbcas[test]" in dev  # pytest, scipy, hypothesis of the test extra
    assert "ruff check ." in (REPO / "README.md").read_text(encoding="utf-8")


def test_every_fit_records_status_and_iterations_in_the_same_shape():
    """Algorithm 2's provenance has Algorithm 1's ``status`` (a Status value), ``converged``,
    ``iterations`` (0: the closed form of Eq. 14) and ``n_unknowns`` (the n stiffnesses)."""
    import prbcas

    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0.0, 0.0075, 2), psi=(0.0, 3.0, 3), m=0.0)
    sol = prbcas.solve_beams(beam, loads)
    alg1 = prbcas.fit_prb_coupled(beam, loads, dof=3, solution=sol)
    alg2 = prbcas.fit_prb(beam, loads, dof=3, solution=sol)
    shared = ("method", "status", "converged", "iterations", "n_unknowns", "n_loads", "n_failed", "E_f",
              "joint_arc_lengths")
    for model in (alg1, alg2):
        assert set(shared) <= set(model.info), sorted(set(shared) - set(model.info))
        assert prbcas.Status(model.info["status"]).ok
        assert isinstance(model.info["iterations"], int) and isinstance(model.info["converged"], bool)
    assert alg2.info["status"] == prbcas.Status.SUCCESS and alg2.info["iterations"] == 0
    assert alg2.info["converged"] is True and alg2.info["n_unknowns"] == 3
    assert alg1.info["iterations"] > 0
