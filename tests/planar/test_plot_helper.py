"""prbcas.plotting.plot_model: a user's PRB model drawn at its equilibria over its member's continuum shapes.

References: the continuum of a straight uniform member under a pure tip moment m is a circular arc of
curvature m/EI (x = sin(κs)/κ, y = (1 − cos κs)/κ), and an n-joint chain under it turns each joint by
m/k_i, so its links follow the angles Σ_j≤i (φ0_j + m/k_j).
"""

import numpy as np
import pytest

import prbcas
from prbcas import plotting


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_plot_model_draws_the_arc_and_the_chain_of_a_pure_moment():
    beam = prbcas.Beam.catheter()  # straight, EI uniform
    EI, S, m = beam.EI(0.0).item(), beam.length, 0.3
    model = prbcas.PRBModel([10.0, 20.0, 20.0], [40.0, 30.0, 25.0], [0.0, 0.0, 0.0])
    ax = plotting.plot_model(model, beam, [[0.0, 0.0, m]], samples=51)
    assert ax.get_xlabel() == "x (mm)" and ax.get_ylabel() == "y (mm)"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["continuum, unloaded", "3-DoF PRB chain, unloaded", "continuum", "3-DoF PRB chain"]
    lines = _lines(ax)
    kappa = m / EI
    s = np.linspace(0.0, S, 51)
    arc = lines["continuum"].get_xydata()
    np.testing.assert_allclose(arc, np.c_[np.sin(kappa * s) / kappa, (1 - np.cos(kappa * s)) / kappa], atol=1e-8)
    np.testing.assert_allclose(lines["continuum, unloaded"].get_xydata(), np.c_[s, 0 * s], atol=1e-12)
    angles = np.cumsum(m / np.array([40.0, 30.0, 25.0]))
    # the chain's points: base, end of the (here zero-length) rigid base, joints 2..n, tip
    links = np.c_[np.cos(angles), np.sin(angles)] * [[10.0], [20.0], [20.0]]
    joints = np.vstack([[0.0, 0.0], [0.0, 0.0], np.cumsum(links, axis=0)])
    np.testing.assert_allclose(lines["3-DoF PRB chain"].get_xydata(), joints, atol=1e-9)
    import matplotlib.pyplot as plt

    plt.close(ax.figure)


def test_plot_model_reuses_a_solution_draws_at_most_max_loads_and_saves(tmp_path):
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0.0, 0.0075, 3), psi=(0.0, 6.283185307179586, 5), m=0.0)
    sol = prbcas.solve_beams(beam, loads)
    model = prbcas.fit_prb(beam, dof=3, solution=sol)
    fig, ax = plotting.figure()
    assert plotting.plot_model(model, ax=ax, solution=sol, max_loads=4) is ax
    chains = [line for line in ax.get_lines() if line.get_marker() == "o"]
    assert len(chains) == 1 + 4  # the unloaded chain and four loads
    tips = [line.get_xydata()[-1] for line in ax.get_lines() if line.get_marker() != "o"][1:]
    # the four drawn span the set: the least and the most turned continuum tips are among them
    theta = sol.tips[:, 2]
    for q in (int(np.argmin(theta)), int(np.argmax(theta))):
        assert min(np.abs(np.asarray(tips) - sol.tips[q, :2]).max(axis=1)) < 1e-6
    path = plotting.save(fig, tmp_path / "model.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("call, words", [
    (lambda: plotting.plot_model("model.json", prbcas.Beam.catheter(), [[0, 0, 0.1]]), "planar prbcas.PRBModel"),
    (lambda: plotting.plot_model(prbcas.PRBModel([1.0], [1.0], [0.0])), "needs the beam and the wrenches"),
    (lambda: plotting.plot_model(prbcas.PRBModel([1.0], [1.0], [0.0]), solution=[1]), "BatchSolution"),
])
def test_plot_model_refuses_what_it_cannot_draw(call, words):
    with pytest.raises(ValueError, match=words):
        call()
