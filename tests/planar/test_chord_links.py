"""Algorithm 2 with chord links (issue 18): fit_prb(..., links="chord"), its records, JSON, config and CLI."""

import json

import numpy as np
import pytest
from paths import STUDIES

import prbcas
from prbcas import cli
from prbcas.io.config import ConfigError, parse_config


def _small_loads(f_max, m_lo, m_hi):
    """3 magnitudes × 4 distinct directions × 2 moments = 24 loads (fast, every direction once)."""
    return prbcas.LoadSet.polar(f=(0, f_max, 3), psi=(0, 2 * np.pi, 4), m=(m_lo, m_hi, 2), endpoint=False)


def test_straight_member_chord_and_arc_links_give_the_same_model():
    """On a straight member every chord is its arc: lengths and the refitted stiffness agree to round-off.

    The pure-moment case also has a closed form (k1 = 2EI/l, k_i = EI/l, Eq. 14 on arcs), met by both.
    """
    beam = prbcas.Beam(40.0, 25.0)
    loads = prbcas.LoadSet.grid(fx=(-0.02, 0.02, 3), fy=(-0.02, 0.02, 3), m=(-0.3, 0.3, 3))
    sol = prbcas.solve_beams(beam, loads)
    for n in (3, 7):
        arc = prbcas.fit_prb(beam, dof=n, solution=sol)
        chord = prbcas.fit_prb(beam, dof=n, solution=sol, links="chord")
        assert arc.info["links"] == "arc" and chord.info["links"] == "chord"
        assert np.abs(chord.lengths - arc.lengths).max() < 1e-13 * beam.length
        assert np.abs(chord.stiffness / arc.stiffness - 1).max() < 1e-12
        assert np.array_equal(chord.phi0, arc.phi0)
    moments = prbcas.LoadSet.grid(m=(0.1, 0.5, 3))
    msol = prbcas.solve_beams(beam, moments)
    n, EI = 4, 25.0
    l = beam.length / n
    expected = np.full(n, EI / l)
    expected[0] = 2 * EI / l
    for links in ("arc", "chord"):
        k = prbcas.fit_prb(beam, dof=n, solution=msol, links=links).stiffness
        assert np.abs(k / expected - 1).max() < 1e-6


@pytest.mark.parametrize("n", [3, 4, 10])
def test_circular_arc_chord_links_put_the_unloaded_chain_on_the_centreline(n):
    """The CTR tube is an arc of radius r = S = 27 mm: r0(s) = (r sin(s/r), r(1 − cos(s/r))) in closed form."""
    beam = prbcas.Beam.ctr_inner_tube()
    r = S = beam.length
    loads = _small_loads(0.0075, 0.0, 0.2)
    sol = prbcas.solve_beams(beam, loads)
    chord = prbcas.fit_prb(beam, dof=n, solution=sol, links="chord")
    s = np.asarray(chord.info["joint_arc_lengths"])
    assert np.allclose(s, np.linspace(0, S, n + 1), rtol=0, atol=1e-12 * S)
    circle = np.column_stack([r * np.sin(s / r), r * (1 - np.cos(s / r))])
    pts = chord.joints(chord.phi0)[1:]  # joints 1..n and the tip (row 0 duplicates the base: no rigid base)
    assert np.abs(pts - circle).max() < 1e-12 * S
    assert abs(chord.tip(chord.phi0)[2] - S / r) < 1e-12  # the tip tangent too
    # each chord is 2 r sin(l/2r); the arc-link chain overshoots the tip by far more than round-off
    assert np.abs(chord.lengths - 2 * r * np.sin(np.diff(s) / (2 * r))).max() < 1e-12 * S
    arc = prbcas.fit_prb(beam, dof=n, solution=sol)
    assert np.linalg.norm(arc.joints(arc.phi0)[-1] - circle[-1]) > 1e-4 * S
    # refit, not copied: the chord-link Jacobian gives a different (here slightly smaller) stiffness
    assert np.abs(chord.stiffness / arc.stiffness - 1).max() > 1e-5


MEMBERS = {
    "V-A catheter (straight)": (prbcas.Beam.catheter(), _small_loads(0.004, -0.25, 0.25)),
    "V-B CTR tube": (prbcas.Beam.ctr_inner_tube(), _small_loads(0.0075, 0.0, 0.2)),
    "V-C variable curvature": (prbcas.Beam.variable_curvature_tube(), _small_loads(0.0075, 0.0, 0.2)),
    "V-D variable stiffness (straight)": (prbcas.Beam.variable_stiffness_catheter(), _small_loads(0.004, -0.25, 0.25)),
    "V-E tube cut to 40 mm": (prbcas.Beam(40.0, float(prbcas.Beam.ctr_inner_tube().EI(0.0)), 1 / 27.0),
                              _small_loads(0.0075, 0.0, 0.2)),
}


@pytest.mark.parametrize("name", list(MEMBERS))
def test_chord_links_reduce_e_x_on_every_paper_member(name):
    """Below on every pre-curved member; on a straight one (chord = arc) equal to round-off."""
    beam, loads = MEMBERS[name]
    sol = prbcas.solve_beams(beam, loads)
    straight = "straight" in name
    for n in (3, 4):
        e_arc = prbcas.evaluate(prbcas.fit_prb(beam, dof=n, solution=sol), beam, solution=sol)
        e_chord = prbcas.evaluate(prbcas.fit_prb(beam, dof=n, solution=sol, links="chord"), beam, solution=sol)
        assert e_arc["n_used"] == e_chord["n_used"] == len(loads)
        if straight:
            assert abs(e_chord["e_x"] - e_arc["e_x"]) < 1e-9 * e_arc["e_x"]
        else:
            assert e_chord["e_x"] < 0.5 * e_arc["e_x"], (n, e_chord["e_x"], e_arc["e_x"])


def test_links_are_validated_and_carried_by_json(tmp_path):
    beam = prbcas.Beam.ctr_inner_tube()
    loads = _small_loads(0.0075, 0.0, 0.2)
    with pytest.raises(ValueError, match="links must be one of 'arc', 'chord'"):
        prbcas.fit_prb(beam, loads, 3, links="chords")
    model = prbcas.fit_prb(beam, loads, 3, links="chord")
    path = prbcas.write_model(model, tmp_path / "m.json")
    back = prbcas.read_model(path)
    assert back.info["links"] == "chord"
    assert back.info["joint_arc_lengths"] == model.info["joint_arc_lengths"]
    assert np.array_equal(back.lengths, model.lengths)
    e1, e2 = (prbcas.evaluate(m, beam, loads) for m in (model, back))
    assert e1["e_x"] == e2["e_x"]
    # a chord-link model without its joint arc lengths cannot be evaluated: refused when read
    doc = json.loads(path.read_text())
    del doc["info"]["joint_arc_lengths"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="joint_arc_lengths"):
        prbcas.read_model(bad)
    doc["info"]["links"] = "spline"
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="info.links must be 'arc' or 'chord'"):
        prbcas.read_model(bad)


CONFIG = {
    "beam": {"length": 27.0, "EI": "71000*pi*(0.406**4 - 0.203**4)/64", "curvature": "1/27"},
    "loads": {"kind": "polar", "f": [0.0, 0.0075, 2], "psi": [0.0, 3.0, 2], "m": [0.0, 0.2, 2]},
    "mesh": {"intervals": 8, "degree": 4},
}


def test_config_links_key():
    assert parse_config(CONFIG).links == "arc"
    assert parse_config({**CONFIG, "prb": {"dof": 3, "links": "chord"}}).links == "chord"
    with pytest.raises(ConfigError, match="prb.links"):
        parse_config({**CONFIG, "prb": {"links": "straight"}})


TOML = """\
[beam]
length = 27.0
EI = "71000*pi*(0.406**4 - 0.203**4)/64"
curvature = "1/27"
[loads]
kind = "polar"
f = [0.0, 0.0075, 2]
psi = [0.0, 3.0, 2]
m = [0.0, 0.2, 2]
[mesh]
intervals = 8
degree = 4
"""


def test_cli_fit_links(tmp_path):
    config = tmp_path / "tube.toml"
    config.write_text(TOML)
    for extra, expected in (([], "arc"), (["--links", "chord"], "chord")):
        out = tmp_path / expected
        assert cli.main(["fit", str(config), "--dof", "3", "--out", str(out), "-q", *extra]) == 0
        doc = json.loads((out / "prb_n3.json").read_text())
        assert doc["info"]["links"] == expected
        assert (sum(doc["lengths"]) < 27.0 - 1e-3) == (expected == "chord")
    config.write_text(TOML + '[prb]\ndof = 3\nlinks = "chord"\n')
    assert cli.main(["fit", str(config), "--out", str(tmp_path / "cfg"), "-q"]) == 0
    assert json.loads((tmp_path / "cfg" / "prb_n3.json").read_text())["info"]["links"] == "chord"


def test_chord_links_study_quick(tmp_path, monkeypatch):
    """studies/chord_links.py (run by ``prbcas reproduce chord-links``) in quick mode writes its tables."""
    import importlib.util

    monkeypatch.setenv("PRBCAS_STUDIES_OUT", str(tmp_path))
    path = STUDIES / "chord_links.py"
    spec = importlib.util.spec_from_file_location("study_chord_links", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    summary = mod.main(quick=True, progress=False)
    for stem in ("chord_links", "chord_links_tip_angle"):
        assert (tmp_path / "results" / f"{stem}.csv").is_file() and (tmp_path / "results" / f"{stem}.md").is_file()
    ctr = summary["members"]["CTR tube (V-B)"]
    for n in (3, 4):
        assert ctr["errors"]["chord"][n]["e_x"] < ctr["errors"]["arc"][n]["e_x"]
    # a straight member: the tangent-aimed last link is its chord, so it misses nothing
    cath = summary["members"]["catheter (V-A)"]["tip_angle_corrections"][3]
    assert cath["tangent_link_tip_miss_percent_S"] < 1e-9
    # pure moments bend a straight wire into circular arcs: the tip tangent lies beyond the last chord by
    # exactly half the last joint's turning, so c = 1/2 and both corrections remove e_θ (closed form)
    beam = prbcas.Beam(50.0, 300.0)
    sol = prbcas.solve_beams(beam, prbcas.LoadSet.grid(m=(0.0, 30.0, 5)))
    model = prbcas.fit_prb(beam, dof=3, solution=sol, links="chord")
    t = mod.tip_angle_corrections(model, beam, sol)
    assert abs(t["c_fit"] - 0.5) < 1e-9 and t["e_theta"] > 1.0
    assert t["e_theta_output_fit"] < 1e-7 and t["consistent_e_theta"] < 1e-7
    assert abs(t["consistent_k_n_over_k_n"] - 1.5) < 1e-9  # τ_n = m + m/2 for the same Δφ_n
