"""The study figures show what they claim: no legend over the data, every mark explained, a key.

The plotting functions of studies/v_a_catheter.py and studies/v_b_ctr.py (modules of the ``studies``
package) are run on small synthetic inputs with the studies' figure writer
(``studies._common.save_figure``) captured, so that nothing is written, and the drawn figure is
inspected in display coordinates.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from studies import _common  # noqa: E402


def load(name):
    return importlib.import_module(f"studies.{name}")


def _keeper(figs):
    def keep(fig, path, **savefig_kw):
        fig.canvas.draw()
        figs[Path(path).name] = fig
        return Path(path)

    return keep


@pytest.fixture()
def captured(monkeypatch):
    figs = {}
    monkeypatch.setattr(_common, "save_figure", _keeper(figs))
    return figs


def legend_boxes(fig):
    out = [leg.get_window_extent() for ax in fig.axes if (leg := ax.get_legend()) is not None]
    return out + [leg.get_window_extent() for leg in fig.legends]


def covered_points(fig, ax):
    """Data points of ``ax``'s lines and bar tops that lie inside any legend of the figure."""
    pts = [line.get_xydata() for line in ax.get_lines() if len(line.get_xydata()) > 1]
    pts += [np.array([[r.get_x() + r.get_width() / 2, r.get_y() + r.get_height()]]) for r in ax.patches]
    if not pts:
        return []
    disp = ax.transData.transform(np.vstack(pts))
    return [p for p in disp for box in legend_boxes(fig) if box.contains(*p)]


def combos():
    va = load("v_a_catheter")
    L = va.length_combinations(50.0)
    rng = np.linspace(1.0, 2.0, len(L))
    arr = np.column_stack([np.arange(1, len(L) + 1), L, *(rng * c for c in (0.01, 0.002, 0.001)),
                           *(rng * c for c in (0.3, 1.0, 10.0, 300.0, 30.0, 5.0))])
    return va, arr


@pytest.fixture(scope="module")
def figures_4_to_7(tmp_path_factory):
    """Figs. 4-7 drawn once from synthetic combination data: {file name: (figure, data)}."""
    mp = pytest.MonkeyPatch()
    figs = {}
    mp.setattr(_common, "save_figure", _keeper(figs))
    va, arr = combos()
    folder = tmp_path_factory.mktemp("figs")
    va.figures_4_to_7(arr, folder, 50.0)
    mp.undo()
    assert not list(folder.iterdir())  # captured, not written
    return figs, arr


def test_v_b_errors_legend_hides_no_point(captured, tmp_path):
    vb = load("v_b_ctr")
    dofs = [3, 4, 10, 15, 20]
    errors = {n: {k: v * (3 / n) ** 2 for k, v in
                  dict(e_x=0.42, e_y=0.22, e_theta=0.52, e_fx=25.0, e_fy=14.5, e_m=3.0).items()} for n in dofs}
    vb.fig_errors(errors, dofs, tmp_path / "v_b_errors.png")
    fig = captured["v_b_errors.png"]
    for ax in fig.axes:
        assert covered_points(fig, ax) == []


def test_fig4_legend_leaves_the_bar_tops_visible(figures_4_to_7):
    fig = figures_4_to_7[0]["fig4_catheter_length_combinations.png"]
    assert covered_points(fig, fig.axes[0]) == []


@pytest.mark.parametrize("name", ["fig5_catheter_combination_stiffness.png",
                                  "fig6_catheter_combination_position_errors.png",
                                  "fig7_catheter_combination_force_errors.png"])
def test_figs_5_to_7_carry_their_own_length_key(figures_4_to_7, name):
    figs, arr = figures_4_to_7
    fig = figs[name]
    keys = [ax for ax in fig.axes if len(ax.patches) == 3 * len(arr)]  # l1, l2, l3 bars per index
    assert len(keys) == 1
    heights = np.array([r.get_height() for r in keys[0].patches]).reshape(3, -1).T
    np.testing.assert_allclose(heights, arr[:, 1:4])
    for ax in fig.axes:
        assert covered_points(fig, ax) == []


def test_fig3_explains_the_square_it_draws_at_the_tip(captured, tmp_path):
    import prbcas

    vb = load("v_b_ctr")
    beam = prbcas.Beam.ctr_inner_tube()
    sol = prbcas.solve_beams(beam, prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3)))
    models = dict(zip((3, 4), prbcas.fit_prb(beam, dof=[3, 4], solution=sol)))
    vb.fig3(beam, models, tmp_path / "fig3.png", False, (3, 4))
    fig = captured["fig3.png"]
    marked = [ax for ax in fig.axes if any(type(c).__name__ in ("InsetIndicator", "Rectangle") and c is not ax.patch
                                           for c in ax.get_children())]
    zoom_titles = [ax.get_title() for ax in fig.axes if "magnified" in ax.get_title()]
    assert len(marked) >= 2 and len(zoom_titles) == 2  # a square on each shape panel, two zoom panels
    assert all("grey square" in t for t in zoom_titles)
