"""The spatial member on the command line (prbcas.cli.spatial, the spatial halves of the prbcas subcommands)."""

import argparse
import json

import casadi as ca
import numpy as np
import pytest

import prbcas
from prbcas.cli import spatial as command
from prbcas.io.config import ConfigError
from prbcas.spatial import Rod, solve_rod
from prbcas.spatial.export import read_spatial_model

CONFIG = """
[member]
kind = "spatial"
length = 27.0
EI = 88.0
GJ = 66.0
curvature = "1/27"
[loads]
kind = "grid"
fy = [-0.005, 0.005, 3]
fz = [0.0, 0.005, 2]
mx = [0.0, 0.1, 2]
[prb]
dof = [2, 3]
[mesh]
intervals = 8
degree = 4
"""


def args(**kw):
    base = {"quiet": True, "solver": None, "dof": None, "format": "casadi", "units": "mm"}
    return argparse.Namespace(**{**base, **kw})


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "rod.toml"
    path.write_text(CONFIG)
    return path


def test_spatial_files_are_recognised(config, tmp_path):
    planar = tmp_path / "beam.toml"
    planar.write_text('[beam]\nlength = 10\nEI = 1\n[loads]\nkind = "grid"\nfx = 0\n')
    assert command.is_spatial_config(config) and not command.is_spatial_config(planar)
    assert not command.is_spatial_config(tmp_path / "missing.toml")  # the planar loader reports it
    assert not command.is_spatial_model(config)


def test_solve_prints_the_tip_of_solve_rod(config, capsys):
    """The JSON is solve_rod's answer for the config's rod and mesh (same numbers, not re-derived)."""
    w = [0.0, 0.004, -0.003, 0.05, 0.0, 0.02]
    assert command.solve(args(config=config, wrench=w)) == command.EXIT_OK
    out = json.loads(capsys.readouterr().out)
    ref = solve_rod(Rod(27.0, 88.0, 66.0, curvature=1 / 27), w, mesh=prbcas.Mesh(8, 4), solver="newton")
    assert out["success"] and out["status"] == "success"
    assert np.abs(np.array(out["tip_position"]) - ref.tip_position).max() <= 1e-12 * 27
    with pytest.raises(ConfigError, match="six numbers"):
        command.solve(args(config=config, wrench=[0, 0, 0]))


def test_fit_writes_one_model_per_dof_and_export_writes_loadable_functions(config, tmp_path, capsys):
    out = tmp_path / "out"
    assert command.fit(args(config=config, out=out)) == command.EXIT_OK
    table = capsys.readouterr().out
    assert "prb_n2.json" in table and "prb_n3.json" in table
    model_file = out / "prb_n3.json"
    doc = json.loads(model_file.read_text())
    assert doc["counts"]["n_loads"] == 12 and doc["counts"]["n_failed_continuum"] == 0
    model = read_spatial_model(model_file)
    assert model.dof == 3 and command.is_spatial_model(model_file)
    exported = tmp_path / "exported"
    assert command.export(args(model=model_file, out=exported)) == command.EXIT_OK
    fk = ca.Function.load(str(exported / "sprb_fk.casadi"))
    q = model.phi0 + 0.1
    p, _ = model.tip(q)
    assert np.abs(np.asarray(fk(q.ravel())).ravel()[:3] - p).max() <= 1e-12 * 27
    with pytest.raises(ValueError, match="--units applies to"):
        command.export(args(model=model_file, out=exported, units="si"))
    robots = tmp_path / "robots"  # the rigid-robot files of a spatial model (prbcas.spatial.mjcf, prbcas.spatial.urdf)
    assert command.export(args(model=model_file, out=robots, format="all")) == command.EXIT_OK
    assert {"prb_model.xml", "prb_model.urdf", "prb_model.json", "sprb_fk.casadi"} <= {p.name for p in robots.iterdir()}
    assert "<mujoco" in (robots / "prb_model.xml").read_text() and "<robot" in (robots / "prb_model.urdf").read_text()
    with pytest.raises(ConfigError, match="prb.lengths|does not match"):
        bad = tmp_path / "bad.toml"
        bad.write_text(CONFIG.replace("dof = [2, 3]", "dof = 2\nlengths = [13.5, 13.5]"))
        command.fit(args(config=bad, out=out, dof=[3]))


def test_the_prbcas_command_dispatches_spatial_configs_and_models(config, tmp_path, capsys):
    """`prbcas solve/fit/export` on a [member] kind = "spatial" config and its model files, through main()."""
    from prbcas.cli import main

    assert main(["solve", str(config), "--wrench", "0.001", "0.002", "0.001", "0", "0", "0.05"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["success"] is True and len(doc["tip_position"]) == 3
    assert main(["solve", str(config), "--wrench", "0.001", "0.002", "0.001"]) == 2  # 3 numbers: a planar wrench
    assert "six numbers" in capsys.readouterr().err
    out = tmp_path / "fit"
    assert main(["fit", str(config), "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    assert main(["export", str(out / "prb_n2.json"), "--out", str(tmp_path / "x"), "--format", "mjcf", "-q"]) == 0
    assert (tmp_path / "x" / "prb_model.xml").exists()


IN_PLANE = CONFIG.replace("fz = [0.0, 0.005, 2]\nmx = [0.0, 0.1, 2]\n", "").replace("dof = [2, 3]", "dof = 2")


def test_a_spatial_fit_without_an_answer_exits_1_with_the_libraries_reason(tmp_path, capsys):
    """In-plane loads deflect no joint about d1 nor in twist: Eq. (14) has no stiffness for those axes.

    The reference is the library's own refusal for the same rod and loads; the command reports it as a
    failed fit (exit 1, like a failed solve), without the API-only ``undetermined=`` hint, and writes nothing.
    """
    config = tmp_path / "in_plane.toml"
    config.write_text(IN_PLANE)
    loads = prbcas.spatial.SpatialLoadSet.grid(fy=(-0.005, 0.005, 3))
    with pytest.raises(ValueError, match="no load deflects joint 1 bend_d1, joint 1 twist"):
        prbcas.spatial.fit_prb(Rod(27.0, 88.0, 66.0, curvature=1 / 27), loads, dof=2, mesh=prbcas.Mesh(8, 4))
    from prbcas.cli import main

    assert main(["fit", str(config), "--out", str(tmp_path / "out"), "-q"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prbcas: the fit failed: no load deflects joint 1 bend_d1"), err
    assert err[0].endswith("; nothing written") and "undetermined" in err[0] and "undetermined=" not in err[0]
    assert not (tmp_path / "out").exists()


def test_chord_links_are_refused_for_a_spatial_member(config, tmp_path, capsys):
    from prbcas.cli import main

    assert main(["fit", str(config), "--links", "chord", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prbcas: error: --links chord applies to planar members only"), err
    assert "rod.toml" in err[0] and "solving" not in err[0]
    assert not (tmp_path / "out").exists()
