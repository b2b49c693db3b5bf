"""Every case-study script runs in quick mode (few loads, low DoF) and writes what it promises.

The scripts write into a temporary folder (``PRBCAS_STUDIES_OUT``), never into studies/results or
figures/. Checks compare against independent references: the pure-moment closed form of Eq. (14)
(k1 = 2EI/l, k_i = EI/l for a uniform member, fitted on the studies' own pure-moment loads), the
paper's values as typed in paper_values.py and the studies' returned results for every CSV cell,
and the paper's printed counts.
"""

from __future__ import annotations

import csv
import importlib.util

import numpy as np
import pytest
from paths import STUDIES  # noqa: E402

SCRIPTS = ["v_a_catheter", "v_b_ctr", "v_c_variable_curvature", "v_d_variable_stiffness", "v_e_variable_length"]


def load(name):
    spec = importlib.util.spec_from_file_location(f"study_{name}", STUDIES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    root = tmp_path_factory.mktemp("studies_out")
    mp = pytest.MonkeyPatch()
    mp.setenv("PRBCAS_STUDIES_OUT", str(root))
    yield root
    mp.undo()


@pytest.fixture(scope="module")
def runs(out):
    return {name: load(name).main(quick=True, progress=False) for name in SCRIPTS}


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_every_script_exposes_main_with_the_cli_contract():
    import inspect

    for name in SCRIPTS:
        sig = inspect.signature(load(name).main)
        assert list(sig.parameters) == ["quick", "progress"]
        assert sig.parameters["quick"].default is False and sig.parameters["progress"].default is True


def test_quick_runs_write_tables_and_figures_only_to_the_redirected_folder(runs, out):
    res, fig = out / "results", out / "figures"
    for stem in ("table_I", "table_II", "table_IV", "table_V", "table_VI", "table_VII", "table_VIII", "table_IX",
                 "v_a_length_combinations", "v_b_force_error_readings", "v_e_power_law"):
        assert (res / f"{stem}.csv").is_file() and (res / f"{stem}.md").is_file(), stem
    for png in ("fig3_ctr_shapes.png", "fig4_catheter_length_combinations.png", "fig8_variable_length_stiffness.png",
                "v_b_stiffness.png", "v_b_errors.png"):
        assert (fig / png).stat().st_size > 10_000, png
    assert not list(res.glob(".tmp-*")) and not list(fig.glob(".tmp-*"))


def _range(label):
    """'k1' → (1, 1), 'k5-10' → (5, 10): the joints a stiffness row of the paper covers."""
    a, _, b = label[1:].partition("-")
    return int(a), int(b or a)


def test_comparison_cells_hold_the_paper_values_and_the_study_results(runs, out):
    """Each CSV cell links two independent sources: the paper column must be the value typed in
    studies/paper_values.py, the prbcas column the study's own result (its returned summary, not the
    CSV), and the relative difference (prbcas − paper)/|paper| of those two."""
    import sys

    sys.path.insert(0, str(STUDIES))
    import paper_values as P

    for study, stem, table, kind in (("v_a_catheter", "table_I", P.TABLE_I, "k"),
                                     ("v_a_catheter", "table_II", P.TABLE_II, "e"),
                                     ("v_b_ctr", "table_IV", P.TABLE_IV, "k"),
                                     ("v_b_ctr", "table_V", P.TABLE_V, "e")):
        rows = read_csv(out / "results" / f"{stem}.csv")
        assert rows, stem
        for r in rows:
            label, dof = r["quantity"], int(r["dof"])
            paper = float(r[next(k for k in r if k.startswith("paper"))])
            ours = float(r[next(k for k in r if k.startswith("prbcas"))])
            assert paper == table["rows"][label][table["dofs"].index(dof)], (stem, label, dof)
            if kind == "k":
                a, b = _range(label)
                k = np.asarray(runs[study]["stiffness_N_mm_per_rad"][dof])[a - 1:min(b, dof)] / 1000
                expected = float(k.mean())
            else:
                expected = float(runs[study]["errors"][dof][label])
            assert ours == pytest.approx(expected, rel=1e-12), (stem, label, dof)
            assert float(r["rel_diff (%)"]) == pytest.approx(100 * (expected - paper) / abs(paper), rel=1e-9)


def _pure_moments(loads):
    W = loads.wrenches
    import prbcas

    return prbcas.LoadSet(np.unique(W[(W[:, 0] == 0) & (W[:, 1] == 0) & (W[:, 2] != 0)], axis=0))


@pytest.mark.parametrize("study, beam_name", [("v_b_ctr", "ctr_inner_tube"), ("v_a_catheter", "catheter")])
def test_the_studies_pure_moment_loads_give_eq14s_closed_form(study, beam_name):
    """Eq. (14) under pure moments on a uniform member, closed form: the member bends into an arc,
    each chord turns by κl (the first by κl/2) under M = EI κ, so k1 = 2EI/l and k_i = EI/l exactly.
    Fitted on the pure-moment loads of the study's own load set; the continuum tip is converged to
    1e-8·S (tests/planar/test_continuum.py), hence the 1e-6 relative tolerance."""
    import prbcas

    mod = load(study)
    beam = getattr(prbcas.Beam, beam_name)()
    moments = _pure_moments(mod.loads(True))
    assert len(moments) >= 1
    EI = float(beam.EI(0.0))
    for n in (3, 4):
        k = prbcas.fit_prb(beam, moments, dof=n).stiffness
        l = beam.length / n
        assert k[0] == pytest.approx(2 * EI / l, rel=1e-6)
        np.testing.assert_allclose(k[1:], EI / l, rtol=1e-6)


def test_length_combinations_are_the_documented_82():
    va = load("v_a_catheter")
    combos = va.length_combinations(50.0)
    assert len(combos) == 82
    assert np.allclose(combos.sum(axis=1), 50.0)
    assert np.allclose(combos[0], 50.0 / 3)
    steps = combos * 15 / 50
    assert np.allclose(steps, np.round(steps)) and steps.min() >= 1 - 1e-9 and steps.max() <= 11 + 1e-9
    assert len({tuple(np.round(c, 9)) for c in combos}) == 82


def test_v_a_quick_combination_study_and_implied_EI(runs, out):
    s = runs["v_a_catheter"]
    assert s["n_combinations"] == 4
    rows = read_csv(out / "results" / "v_a_length_combinations.csv")
    assert len(rows) == 4
    for r in rows:
        assert float(r["l1 (mm)"]) + float(r["l2 (mm)"]) + float(r["l3 (mm)"]) == pytest.approx(50.0)
    lo, hi = s["implied_EI"]["interval"]
    assert lo > 0 and s["implied_EI"]["estimate"] > 0


def test_v_e_power_law_is_exact_under_the_studys_pure_moments(runs):
    """Eq. (17) with pure moments: k1 = 2nEI/s and k_i = nEI/s exactly (see the test above), so the
    V-E pipeline (its tube(S), lengths and power_fit) must return σ = 1 and κ = 2nEI, nEI to the
    continuum's accuracy. The study's own fit (mixed loads) is reported next to that reference."""
    import prbcas

    ve, vb = load("v_e_variable_length"), load("v_b_ctr")
    s = runs["v_e_variable_length"]
    n, S_all = s["dof"], np.asarray(s["lengths_mm"])
    moments = _pure_moments(vb.loads(True))
    k1, k2 = [], []
    for S in S_all:
        m = prbcas.fit_prb(ve.tube(float(S)), moments, dof=n)
        k1.append(m.stiffness[0])
        k2.append(float(m.stiffness[1:].mean()))
    for key, k in (("k1", k1), ("k2", k2)):
        f = ve.power_fit(S_all, np.array(k))
        assert f["sigma"] == pytest.approx(1.0, abs=1e-6)
        assert f["kappa"] == pytest.approx(s["reference"][key], rel=1e-6)
    assert set(s["fits"]) == {"k1", "k2"} and s["n_failed"] == 0


def test_power_fit_recovers_an_exact_power_law_and_rejects_bad_input():
    ve = load("v_e_variable_length")
    s = np.array([10.0, 20.0, 35.0])
    f = ve.power_fit(s, 3.0 * s**-1.3)
    assert f["kappa"] == pytest.approx(3.0, rel=1e-12) and f["sigma"] == pytest.approx(1.3, rel=1e-12)
    with pytest.raises(ValueError, match="positive"):
        ve.power_fit(s, -s)


def test_force_error_readings_include_the_default_and_the_consistency_check(runs):
    r = runs["v_b_ctr"]["force_error_readings"][3]
    import prbcas

    metrics = prbcas.planar.metrics
    assert set(f"{a}/{b}" for a in metrics.WRENCH_ESTIMATES for b in metrics.FORCE_NORMALISERS) <= set(r)
    assert max(r["equilibrium/max"]) < 1e-6  # the chain's own equilibrium reproduces w
    assert runs["v_b_ctr"]["errors"][3]["e_fx"] == pytest.approx(r["ik/max"][0])


def test_paper_values_are_transcribed_with_consistent_shapes():
    import sys

    sys.path.insert(0, str(STUDIES))
    import paper_values as P

    for t in P.ALL_TABLES.values():
        for label, values in t["rows"].items():
            assert len(values) == len(t["dofs"]), (t["number"], label)
    assert P.joint_range("k5-10") == (5, 10) and P.joint_range("k3") == (3, 3)
    with pytest.raises(ValueError, match="stiffness row"):
        P.joint_range("e_x")
    assert 11 * 31 * 10 == P.LOAD_COUNTS["V-A"] and 11 * 31 * 20 == P.LOAD_COUNTS["V-B"]


def test_evaluate_rejects_unknown_readings():
    import prbcas

    b = prbcas.Beam.ctr_inner_tube()
    L = prbcas.LoadSet.polar(f=(0, 0.0075, 2), psi=(0, 3, 2), m=(0, 0.2, 2))
    sol = prbcas.solve_beams(b, L)
    m = prbcas.fit_prb(b, dof=3, solution=sol)
    with pytest.raises(ValueError, match="wrench_estimate"):
        prbcas.evaluate(m, b, solution=sol, wrench_estimate="nope")
    with pytest.raises(ValueError, match="force_normaliser"):
        prbcas.evaluate(m, b, solution=sol, force_normaliser="nope")


def test_every_error_table_counts_the_loads_its_means_leave_out(runs, out):
    """Each Eq. (16) table carries n_loads and the two left-out counts (CSV columns, one Markdown row),
    equal to the study's own count of continuum failures and to prbcas.evaluate's counts."""
    for study, stems in (("v_a_catheter", ("table_II", "table_II_implied_EI")), ("v_b_ctr", ("table_V",)),
                         ("v_c_variable_curvature", ("table_VII",)), ("v_d_variable_stiffness", ("table_IX",))):
        for stem in stems:
            rows = read_csv(out / "results" / f"{stem}.csv")
            assert rows, stem
            for r in rows:
                assert int(r["n_loads"]) == runs[study]["n_loads"], stem
                if not stem.endswith("implied_EI"):
                    assert int(r["n_left_out_continuum"]) == runs[study]["n_failed"], stem
                assert int(r["n_left_out_equilibrium"]) >= 0
            md = (out / "results" / f"{stem}.md").read_text()
            assert "| loads left out (continuum + chain equilibrium) |" in md, stem


def test_report_checks_quick_run_writes_every_table_the_report_cites(runs, out):
    """studies/REPORT.md cites report_checks_* tables instead of numbers computed outside the scripts;
    each must be written by the study (quick mode here), which `prbcas reproduce` registers."""
    import re

    from prbcas import cli

    assert cli.STUDIES["report-checks"] == "report_checks.py"
    report = (STUDIES / "REPORT.md").read_text(encoding="utf-8")
    assert "not part of the study scripts" not in report and "by the lead" not in report
    cited = set(re.findall(r"`(report_checks_[a-z0-9_]+)`", report))
    assert len(cited) >= 4
    summary = load("report_checks").main(quick=True, progress=False)
    for stem in cited:
        assert (out / "results" / f"{stem}.csv").is_file() and (out / "results" / f"{stem}.md").is_file(), stem
    # its equilibrium rows are evaluate's e_x, e_y, e_theta: the V-B study's, on the same loads and models
    for n, e in summary["ik_pose"].items():
        assert set(e["ik"]) == {"e_x", "e_y", "e_theta"} and all(v > 0 for v in e["ik"].values())
        for key, value in e["equilibrium"].items():
            assert value == pytest.approx(runs["v_b_ctr"]["errors"][n][key], rel=1e-12)
    assert summary["vc_largest_chord_angle_rad"] < np.pi / 2


def test_report_quotes_the_committed_report_checks_values():
    """The IK-pose and equilibrium errors REPORT.md quotes are the committed full-run table's (3 digits)."""
    rows = read_csv(STUDIES / "results" / "report_checks_ik_pose.csv")
    report = " ".join((STUDIES / "REPORT.md").read_text(encoding="utf-8").split())
    for pose in ("ik", "equilibrium"):
        for key in ("e_x (%)", "e_theta (%)"):
            quoted = " / ".join(f"{float(r[key]):#.3g}" for r in rows if r["chain pose"] == pose)
            assert quoted in report, (pose, key, quoted)
