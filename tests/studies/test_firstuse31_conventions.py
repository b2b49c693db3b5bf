"""The conventions figure (issue 31, first use 5): a registered, reproducible figure script whose
figure has labelled axes with units and a legend in each panel, referenced from the guide and from
the Beam and Rod docstrings; the signs it shows are those of prbcas's own solutions."""

from __future__ import annotations

import importlib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402

import prbcas  # noqa: E402
from prbcas import reproduce  # noqa: E402
from studies import _common  # noqa: E402
from tests.paths import REPO  # noqa: E402


def test_the_figure_script_is_registered_and_writes_only_to_the_redirected_folder(tmp_path, monkeypatch):
    assert reproduce.STUDIES["conventions"] == "conventions.py"
    monkeypatch.setenv(_common.OUT_ENV, str(tmp_path))
    module = importlib.import_module("studies.conventions")
    assert module.main(quick=True, progress=False) == 0
    png = tmp_path / "figures" / "conventions.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 50_000


def test_every_panel_has_axes_with_units_and_a_legend(monkeypatch):
    figs = {}

    def keep(fig, path, **kw):
        fig.canvas.draw()
        figs[Path(path).name] = fig

    monkeypatch.setattr(_common, "save_figure", keep)
    module = importlib.import_module("studies.conventions")
    module.figure(Path("conventions.png"))
    fig = figs["conventions.png"]
    planar, spatial = fig.axes[:2]
    assert planar.get_xlabel() == "x (mm)" and planar.get_ylabel() == "y (mm)"
    assert (spatial.get_xlabel(), spatial.get_ylabel(), spatial.get_zlabel()) == ("x (mm)", "y (mm)", "z (mm)")
    for ax in (planar, spatial):
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert len(texts) >= 4
    spatial_texts = " ".join(t.get_text() for t in spatial.get_legend().get_texts())
    assert all(f"d{j}" in spatial_texts for j in (1, 2, 3))


def test_the_signs_drawn_are_the_solvers():
    """The planar panel's claims, checked on the solutions it draws: the loaded tip turned further
    counter-clockwise than the unloaded one, both above the x axis (κ0 > 0, fy > 0, m > 0)."""
    module = importlib.import_module("studies.conventions")
    beam = prbcas.Beam.ctr_inner_tube()
    free = prbcas.solve_beam(beam, [0.0, 0.0, 0.0]).tip
    loaded = prbcas.solve_beam(beam, list(module.WRENCH)).tip
    assert module.WRENCH[1] > 0 and module.WRENCH[2] > 0
    assert free[1] > 0 and free[2] > 0 and loaded[2] > free[2]
    assert np.isclose(prbcas.solve_beam(beam, [0.0, 0.0, 0.0]).shape([0.0])[0, 2], 0.0)  # tangent +x at s = 0


def test_the_guide_and_the_member_docstrings_point_to_the_figure():
    guide = (REPO / "docs" / "guide.md").read_text(encoding="utf-8")
    assert "](../figures/conventions.png)" in guide
    assert (REPO / "figures" / "conventions.png").is_file()
    for cls in (prbcas.Beam, prbcas.spatial.Rod):
        assert "figures/conventions.png" in cls.__doc__ and "docs/guide.md#conventions" in cls.__doc__
