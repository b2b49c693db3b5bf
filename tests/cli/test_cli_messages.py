"""What ``prbcas solve`` tells a user: buckling beyond the critical load, and IPOPT's own status.

The buckling load reference is Euler's closed form for a clamped-free uniform column, π²EI/(4S²);
the collocation mesh Mesh(16, 5) converges at order 2d, so the discrete model's critical load must
agree to far better than the 1e-6 relative tolerance used.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from paths import STUDIES

import prbcas
from prbcas import cli
from prbcas.planar.buckling import buckling_load_factor

EI, S = 88.8, 27.0


@pytest.fixture()
def straight_config(tmp_path):
    path = tmp_path / "straight.toml"
    path.write_text(f'[beam]\nlength = {S}\nEI = {EI}\n[loads]\nkind = "grid"\nfx = [-1.0, 1.0, 3]\n')
    return path


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, (json.loads(out.out) if out.out.strip() else None), out.err


def test_compression_past_buckling_says_so_and_names_the_lateral_force(straight_config, capsys):
    code, doc, err = run(capsys, "solve", straight_config, "--wrench", -1, 0, 0)
    assert code == cli.EXIT_FAILED and doc["status"] == prbcas.Status.UNSTABLE.value
    assert "exceeds the buckling load" in doc["hint"] and "small lateral force selects one" in doc["hint"]
    assert "exceeds the buckling load" in err
    euler = np.pi**2 * EI / (4 * S**2)
    p_cr = float(doc["hint"].split("member, ")[1].split(" N")[0])
    assert p_cr == pytest.approx(euler, rel=1e-3)  # 4 digits printed
    lam = buckling_load_factor(prbcas.Beam(S, EI), [-1.0, 0.0, 0.0])
    assert lam == pytest.approx(euler, rel=1e-6)
    # the suggested wrench reaches a stable buckled equilibrium
    suggested = doc["hint"].split("--wrench ")[1].split(" (")[0].split()
    code2, doc2, _ = run(capsys, "solve", straight_config, "--wrench", *suggested)
    assert code2 == cli.EXIT_OK and doc2["success"] and abs(doc2["tip"][1]) > 0.1 * S


def test_below_buckling_and_curved_members_get_no_buckling_hint(straight_config, capsys):
    code, doc, _ = run(capsys, "solve", straight_config, "--wrench", -0.2, 0, 0)
    assert code == cli.EXIT_OK and "hint" not in doc
    assert buckling_load_factor(prbcas.Beam.ctr_inner_tube(), [-1.0, 0.0, 0.0]) is None  # curved: no trivial branch


def test_ipopt_reports_the_status_value_and_its_own_status_apart(straight_config, capsys):
    code, doc, _ = run(capsys, "solve", straight_config, "--wrench", 0.2, 0.1, 0.5, "--solver", "ipopt")
    assert code == cli.EXIT_OK and doc["solver"] == "ipopt"
    assert doc["status"] in {s.value for s in prbcas.Status}
    assert doc["solver_status"] and doc["solver_status"] not in {s.value for s in prbcas.Status}
    assert prbcas.Status.from_ipopt(doc["solver_status"]) is not prbcas.Status.SOLVER_ERROR  # a known IPOPT word
    code, doc, _ = run(capsys, "solve", straight_config, "--wrench", 0.2, 0.1, 0.5)
    assert doc["solver"] == "newton" and doc["solver_status"] is None


FAKE_STUDY = '''
import importlib.util
from pathlib import Path

spec = importlib.util.spec_from_file_location("fake_common", Path(__file__).parent / "_common.py")
C = importlib.util.module_from_spec(spec)
spec.loader.exec_module(C)


def main(quick=False, progress=True):
    res, fig = C.output_dirs(quick)
    C.atomic_write_text(res / "table_fake.md", "| a |\\n")
    C.atomic_write_text(fig / "fake.png", "not a png")
    return {}
'''


@pytest.fixture()
def fake_checkout(tmp_path, monkeypatch):
    """A checkout whose studies/ holds the real _common.py and one tiny study named like v_b_ctr.py."""

    studies = tmp_path / "checkout" / "studies"
    studies.mkdir(parents=True)
    real = STUDIES / "_common.py"
    (studies / "_common.py").write_text(real.read_text())
    (studies / "v_b_ctr.py").write_text(FAKE_STUDY)
    monkeypatch.setattr(cli, "studies_dir", lambda: studies)
    monkeypatch.delenv("PRBCAS_STUDIES_OUT", raising=False)
    return studies


def test_reproduce_says_where_tables_and_figures_went(fake_checkout, capsys, monkeypatch):
    monkeypatch.chdir(fake_checkout.parent)
    assert cli.main(["reproduce", "ctr", "--quick"]) == cli.EXIT_OK
    err = capsys.readouterr().err
    assert "prbcas: ctr: tables in studies/results/quick/, figures in studies/results/quick/figures/" in err
    assert (fake_checkout / "results" / "quick" / "table_fake.md").is_file()


def test_reproduce_out_dir_redirects_and_is_restored(fake_checkout, tmp_path, capsys):
    out = tmp_path / "elsewhere"
    assert cli.main(["reproduce", "ctr", "--quick", "--out", str(out)]) == cli.EXIT_OK
    err = capsys.readouterr().err
    # shown relative to the working directory when inside it (prbcas.reproduce.shown)
    shown = out.resolve().relative_to(Path.cwd().resolve())
    assert f"tables in {shown}/results/, figures in {shown}/figures/" in err
    assert (out / "results" / "table_fake.md").is_file() and (out / "figures" / "fake.png").is_file()
    assert not (fake_checkout / "results").exists()
    import os

    assert "PRBCAS_STUDIES_OUT" not in os.environ


def test_reproduce_from_an_installed_package_says_it_needs_the_source_tree(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "studies_dir", lambda: tmp_path / "site-packages" / "studies")
    assert cli.main(["reproduce", "ctr", "--quick"]) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "source checkout" in err and "installed package" in err


def test_fit_table_counts_the_loads_left_out(tmp_path, capsys):
    """A straight member under fx = -1 N (3.3× its Euler load) and no moment has only the unstable
    straight equilibrium: that load must fail and be counted in the printed table."""
    cfg = tmp_path / "straight_fit.toml"
    cfg.write_text(f'[beam]\nlength = {S}\nEI = {EI}\n[loads]\nkind = "grid"\nfx = [-1.0, 1.0, 3]\nfy = 0.0\n'
                   'm = [0.0, 2.0, 3]\n')
    loads = prbcas.LoadSet.grid(fx=(-1.0, 1.0, 3), fy=0.0, m=(0.0, 2.0, 3))
    sol = prbcas.solve_beams(prbcas.Beam(S, EI), loads)
    expected = [str(s) for s in sol.status if not s.ok]
    assert expected == [prbcas.Status.UNSTABLE.value]  # the reference count, independent of the CLI
    code = cli.main(["fit", str(cfg), "--dof", "3", "--out", str(tmp_path / "out"), "-q"])
    out = capsys.readouterr()
    assert code == cli.EXIT_FAILED
    lines = out.out.splitlines()
    head = lines[0].split()
    row = dict(zip(head, lines[2].split()))
    assert row["left_out"] == f"{len(expected)}+0"
    assert "of 9 loads" in lines[-1]
    doc = json.loads((tmp_path / "out" / "prb_n3.json").read_text())
    assert doc["counts"]["n_failed_continuum"] == len(expected)
    assert "UnobservableWrenchWarning" not in out.err and "prbcas: warning (3-DoF)" in out.err


def test_reproduce_quiet_still_says_where_the_outputs_went(fake_checkout, capsys, monkeypatch):
    monkeypatch.chdir(fake_checkout.parent)
    assert cli.main(["reproduce", "ctr", "--quick", "-q"]) == cli.EXIT_OK
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["prbcas: ctr: tables in studies/results/quick/, figures in studies/results/quick/figures/"]
    assert (fake_checkout / "results" / "quick" / "table_fake.md").is_file()


SPATIAL_CONFIG = '[member]\nkind = "spatial"\nlength = 27.0\nEI = 88.0\nGJ = 66.0\n[loads]\nkind = "grid"\nfy = 0.001\n'


def test_estimate_says_it_is_planar_only_for_a_spatial_config_or_model(straight_config, tmp_path, capsys):
    from prbcas.spatial.chain import SpatialPRBModel
    from prbcas.spatial.export import write_spatial_model

    points = tmp_path / "pts.csv"
    points.write_text("x,y\n10,0\n20,0\n27,0\n")
    rod = tmp_path / "rod.toml"
    rod.write_text(SPATIAL_CONFIG)
    model = write_spatial_model(SpatialPRBModel([13.5, 13.5], np.ones((2, 3)), np.zeros((2, 3))), tmp_path / "m.json")
    for argv, what in ([rod], "rod.toml"), ([straight_config, "--model", model], "m.json"):
        code = cli.main(["estimate", *map(str, argv), "--points", str(points)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == cli.EXIT_USAGE and len(err) == 1, err
        assert err[0].startswith(f"prbcas: error: {tmp_path / what}: estimation from shape") and "planar only" in err[0]
        assert "unknown key" not in err[0]
