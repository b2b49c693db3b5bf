"""Every case-study script runs in quick mode (few loads, low DoF) and writes what it promises.

The scripts are modules of the ``studies`` package. They write into a temporary folder
(``PRBCAS_STUDIES_OUT``), never into studies/results or figures/, under a umask of 0o027 that every
file must honour (mode 0o640). Checks compare against independent references: the pure-moment
closed form of Eq. (14) (k1 = 2EI/l, k_i = EI/l for a uniform member, fitted on the studies' own
pure-moment loads), the paper's values as typed in paper_values.py and the studies' returned
results for every CSV cell, and the paper's printed counts. Every study and benchmark takes
``--help`` (``python -m studies.NAME --help`` prints its usage and writes nothing), ``--out`` and
``--quick``; ``prbcas reproduce`` imports them as modules of the checkout's ``studies`` package.
"""

from __future__ import annotations

import csv
import importlib
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from studies import paper_values as P

STUDIES = Path(__file__).resolve().parents[2] / "studies"
SCRIPTS = ["v_a_catheter", "v_b_ctr", "v_c_variable_curvature", "v_d_variable_stiffness", "v_e_variable_length"]
#: The umask of the quick runs, and the mode every file they write must have.
UMASK, MODE = 0o027, 0o640


def load(name):
    return importlib.import_module(f"studies.{name}")


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    root = tmp_path_factory.mktemp("studies_out")
    mp = pytest.MonkeyPatch()
    mp.setenv("PRBCAS_STUDIES_OUT", str(root))
    old = os.umask(UMASK)
    yield root
    os.umask(old)
    mp.undo()


@pytest.fixture(scope="module")
def runs(out):
    return {name: load(name).main(quick=True, progress=False) for name in SCRIPTS}


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_every_registered_study_exposes_main_with_the_cli_contract():
    import inspect

    from prbcas import reproduce

    for script in reproduce.STUDIES.values():
        sig = inspect.signature(load(Path(script).stem).main)
        assert list(sig.parameters) == ["quick", "progress"], script
        assert sig.parameters["quick"].default is False and sig.parameters["progress"].default is True


def test_quick_runs_write_tables_and_figures_only_to_the_redirected_folder(runs, out):
    res, fig = out / "results", out / "figures"
    for stem in ("table_I", "table_II", "table_IV", "table_V", "table_VI", "table_VII", "table_VIII", "table_IX",
                 "v_a_length_combinations", "v_b_force_error_readings", "v_e_power_law"):
        assert (res / f"{stem}.csv").is_file() and (res / f"{stem}.md").is_file(), stem
    for png in ("fig3_ctr_shapes.png", "fig4_catheter_length_combinations.png", "fig8_variable_length_stiffness.png",
                "v_b_stiffness.png", "v_b_errors.png"):
        assert (fig / png).stat().st_size > 10_000, png
    assert not [p for p in (*res.iterdir(), *fig.iterdir()) if p.name.startswith(".")]  # no temporary file left


def test_every_file_of_the_quick_runs_has_the_umasks_mode(runs, out):
    """Written through a temporary file, every table, JSON summary and figure still gets the mode a
    new file gets under the umask (0o666 & ~0o027 = 0o640), not mkstemp's 0o600."""
    files = [p for p in out.rglob("*") if p.is_file()]
    assert len(files) > 40
    assert {p.name: oct(p.stat().st_mode & 0o777) for p in files if p.stat().st_mode & 0o777 != MODE} == {}


def _range(label):
    """'k1' → (1, 1), 'k5-10' → (5, 10): the joints a stiffness row of the paper covers."""
    a, _, b = label[1:].partition("-")
    return int(a), int(b or a)


def test_comparison_cells_hold_the_paper_values_and_the_study_results(runs, out):
    """Each CSV cell links two independent sources: the paper column must be the value typed in
    studies/paper_values.py, the prbcas column the study's own result (its returned summary, not the
    CSV), and the relative difference (prbcas − paper)/|paper| of those two."""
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
    1e-8·S (tests/test_continuum.py), hence the 1e-6 relative tolerance."""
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


# -- the command line, the writers and the package ----------------------------------------------------
ROOT = STUDIES.parent


def _scripts() -> list[str]:
    """Every module of studies/ and studies/benchmarks/ that runs as a script (has a __main__ block)."""
    files = sorted([*STUDIES.glob("*.py"), *STUDIES.glob("benchmarks/*.py")])
    return [".".join(p.relative_to(ROOT).with_suffix("").parts) for p in files
            if 'if __name__ == "__main__":' in p.read_text(encoding="utf-8")]


def _snapshot() -> tuple[str, dict]:
    """``git status --porcelain`` of the checkout and (size, mtime) of every file under studies/ and
    figures/ (the ignored studies/results/quick/ included, __pycache__ left out)."""
    status = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True, text=True, check=True)
    files = {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for top in (STUDIES, ROOT / "figures")
             for p in top.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    return status.stdout, files


def test_every_study_and_benchmark_prints_its_usage_and_writes_nothing():
    """``python -m studies.NAME --help`` exits 0 with its usage (the shared --out and --quick where it
    writes anything) before anything runs: the checkout is left as it was."""
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs the git checkout")
    names = _scripts()
    assert len(names) >= 25 and "studies.v_b_ctr" in names and "studies.benchmarks.round_two" in names
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               PYTHONDONTWRITEBYTECODE="1", MPLBACKEND="Agg")
    before = _snapshot()

    def run(name):
        return subprocess.run([sys.executable, "-m", name, "--help"], cwd=ROOT, env=env, capture_output=True,
                              text=True, timeout=300)

    with ThreadPoolExecutor(max_workers=4) as pool:
        procs = dict(zip(names, pool.map(run, names)))
    for name, proc in procs.items():
        assert proc.returncode == 0, (name, proc.stderr[-2000:])
        assert proc.stdout.startswith(f"usage: python -m {name} "), (name, proc.stdout[:200])
        if name not in ("studies.compare_tables", "studies.benchmarks._round_two_workers"):
            assert "--out DIR" in proc.stdout and "--quick" in proc.stdout, name
    assert _snapshot() == before


def test_the_shared_command_line_passes_quick_and_out_and_returns_the_status(tmp_path, monkeypatch, capsys):
    from studies import _common as C

    monkeypatch.delenv("PRBCAS_STUDIES_OUT", raising=False)
    seen = []

    def main(quick=False, progress=True):
        seen.append((quick, progress, C.output_dirs(quick)))
        return seen[-1][0] and 3

    assert C.run(main, ["--quick", "--out", str(tmp_path / "o")]) == 3
    assert seen[-1] == (True, True, (tmp_path / "o" / "results", tmp_path / "o" / "figures"))
    assert "PRBCAS_STUDIES_OUT" not in os.environ  # restored after the run
    monkeypatch.setenv("PRBCAS_STUDIES_OUT", str(tmp_path / "env"))
    assert C.run(lambda quick, progress: {"rows": 1}, []) == 0  # a dict or None returned: status 0
    assert C.output_dirs(False)[0] == tmp_path / "env" / "results"
    assert C.output_dirs(False, tmp_path / "arg")[1] == tmp_path / "arg" / "figures"  # --out before the variable
    with pytest.raises(SystemExit) as exc:
        C.run(main, ["--help"])
    assert exc.value.code == 0 and "--out DIR" in capsys.readouterr().out and len(seen) == 1
    with pytest.raises(SystemExit) as exc:
        C.run(main, ["--frobnicate"])
    assert exc.value.code == 2 and len(seen) == 1


@pytest.mark.parametrize("umask", [0o002, 0o077])
def test_the_writers_give_new_files_the_umasks_mode(tmp_path, umask):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from studies import _common as C
    from studies import _tables as T

    old = os.umask(umask)
    try:
        C.atomic_write_text(tmp_path / "a.txt", "θ\n")
        C.write_json(tmp_path / "a.json", {"x": np.float64(1.5), 3: [np.arange(2)]})
        T.write_table(tmp_path, "t", ["a", "b"], [[1, 0.1]], "title")
        C.save_figure(plt.figure(), tmp_path / "f.png", dpi=20)
    finally:
        os.umask(old)
    modes = {p.name: p.stat().st_mode & 0o777 for p in tmp_path.iterdir()}
    assert modes == dict.fromkeys(["a.txt", "a.json", "t.csv", "t.md", "f.png"], 0o666 & ~umask)
    assert (tmp_path / "a.txt").read_bytes() == "θ\n".encode()
    assert (tmp_path / "a.json").read_text() == '{\n  "3": [\n    [\n      0,\n      1\n    ]\n  ],\n  "x": 1.5\n}\n'
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_reproduce_imports_the_studies_as_modules_of_the_checkouts_package(tmp_path):
    """``prbcas reproduce`` runs ``studies.NAME`` of the checkout's folder; another folder's ``studies``
    (here a fake one) is imported only while it runs, and the checkout's package is put back."""
    from prbcas import reproduce

    real = importlib.import_module("studies")
    with reproduce.studies_package(STUDIES):
        module = reproduce.load_study(STUDIES / "v_b_ctr.py")
    assert module.__name__ == "studies.v_b_ctr" and module is importlib.import_module("studies.v_b_ctr")
    fake = tmp_path / "studies"
    fake.mkdir()
    (fake / "v_b_ctr.py").write_text("def main(quick=False, progress=True):\n    return 0\n")
    with reproduce.studies_package(fake):
        other = reproduce.load_study(fake / "v_b_ctr.py")
        assert Path(other.__file__) == fake / "v_b_ctr.py" and "studies._tables" not in sys.modules
    assert sys.modules["studies"] is real and sys.modules["studies.v_b_ctr"] is module
    (fake / "x.py").write_text("y = 1\n")
    with reproduce.studies_package(fake), pytest.raises(ValueError, match="main"):
        reproduce.load_study(fake / "x.py")
