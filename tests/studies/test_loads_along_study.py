"""The loads-along-the-member study (``prbcas reproduce loads``) in quick mode: it writes what it promises,
its means say what they leave out, and its numbers agree with independent references (the section's
mass, the small-deflection cantilever under its own weight, q L⁴/(8 EI))."""

from __future__ import annotations

import csv
import importlib
import json
import math

import pytest

from prbcas.reproduce import STUDIES


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("loads_along_out")
    mp = pytest.MonkeyPatch()
    mp.setenv("PRBCAS_STUDIES_OUT", str(root))
    try:
        study = importlib.import_module("studies.loads_along")
        summary = study.main(quick=True, progress=False)
    finally:
        mp.undo()
    return root, study, summary


def rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_registered_and_writes_its_tables_figures_and_summary(run):
    root, _, summary = run
    assert STUDIES["loads"] == "loads_along.py"
    for stem in ("loads_along", "loads_along_weight"):
        assert (root / "results" / f"{stem}.csv").is_file() and (root / "results" / f"{stem}.md").is_file()
    for fig in ("loads_along_shapes.png", "loads_along_errors.png"):
        assert (root / "figures" / fig).stat().st_size > 10_000
    stored = json.loads((root / "results" / "loads_along.json").read_text())
    assert "timing_s" not in stored and stored["quick"] is True
    assert len(stored["errors"]) == len(summary["errors"]) == 2 * len(summary["factors"]) * len(summary["dofs"])


def test_the_error_table_counts_the_loads_its_means_leave_out(run):
    root, _, _ = run
    table = rows(root / "results" / "loads_along.csv")
    assert table and all(int(r["n_loads"]) > 0 and int(r["n_left_out_continuum"]) >= 0 for r in table)
    md = (root / "results" / "loads_along.md").read_text()
    assert "Loads left out of the means:" in md


def test_the_members_weight_matches_the_section_and_the_small_deflection_cantilever(run):
    root, study, _ = run
    beam = study.catheter()
    # the paper's I = 4.91e-2 mm⁴ is a 1 mm solid rod: ρ π D²/4
    assert beam.linear_density == pytest.approx(1010.0 * math.pi / 4 * 1e-6, rel=1e-3)
    assert beam.EI(0.0) == pytest.approx(350.0 * 4.91e-2, rel=1e-12)
    side = next(r for r in rows(root / "results" / "loads_along_weight.csv")
                if r["member"] == "catheter" and r["gravity"] == "sideways" and float(r["weight factor"]) == 1.0)
    q = float(side["q (N/mm)"])
    assert q == pytest.approx(beam.linear_density * 9.80665e-3, rel=1e-12)
    linear = q * 50.0**4 / (8 * beam.EI(0.0))
    # deflection 0.7 % of S: the large-deflection correction is O((δ/S)²) ≈ 1e-4 relative
    assert float(side["tip deflection (mm)"]) == pytest.approx(linear, rel=1e-3)
