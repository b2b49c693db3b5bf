"""First use: the development tools the README names install from an extra; the CLI's first-use options."""

import tomllib

from paths import REPO
from small_configs import SMALL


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


# -- item 10: the MJCF options of `prbcas export` ------------------------------------------------------------
def _model_file(tmp_path, dof=4):
    import json

    import prbcas

    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0.0, 0.0075, 2), psi=(0.0, 6.283185307179586, 4), m=(0.0, 0.2, 2))
    model = prbcas.fit_prb(beam, loads, dof=dof)
    path = tmp_path / "model.json"
    path.write_text(json.dumps(model.to_dict()), encoding="utf-8")
    return model, path


def _timestep(xml_path) -> float:
    import xml.etree.ElementTree as ET

    return float(ET.parse(xml_path).getroot().find("option").get("timestep"))


def _settle(xml_text, w, seconds):
    """Run MuJoCo under the dead tip wrench w = [fx, fy, m] (N, N·mm); qpos after ``seconds``."""
    import mujoco
    import numpy as np

    m = mujoco.MjModel.from_xml_string(xml_text)
    d = mujoco.MjData(m)
    tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    peak = 0.0
    for _ in range(int(round(seconds / m.opt.timestep))):
        mujoco.mj_step1(m, d)
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(m, d, np.r_[w[:2], 0.0], np.r_[0.0, 0.0, w[2]], d.site_xpos[tip], m.site_bodyid[tip],
                          d.qfrc_applied)
        mujoco.mj_step2(m, d)
        peak = max(peak, float(np.abs(d.qpos).max()))
    return d.qpos.copy(), peak


def test_export_mjcf_defaults_to_a_1_ms_step_that_settles_at_the_chain_equilibrium(tmp_path):
    import numpy as np
    import pytest

    from prbcas import cli

    mujoco = pytest.importorskip("mujoco")
    model, path = _model_file(tmp_path)
    assert cli.main(["export", str(path), "--out", str(tmp_path / "x"), "--format", "mjcf", "-q"]) == 0
    xml = tmp_path / "x" / "prb_model.xml"
    assert _timestep(xml) == 1e-3  # the library's 0.1 ms would be 10 000 steps per simulated second
    assert mujoco.MjModel.from_xml_path(str(xml)).opt.timestep == 1e-3
    w = np.array([0.004, -0.003, 0.05])
    phi, _ = _settle(xml.read_text(encoding="utf-8"), w, seconds=0.5)  # 50 relaxation times of 10 ms
    np.testing.assert_allclose(phi, model.equilibrium(w).phi, atol=1e-9)


def test_export_mjcf_passes_timestep_damping_density_and_gravity_to_to_mjcf(tmp_path):
    import prbcas
    from prbcas import cli

    model, path = _model_file(tmp_path)
    args = ["--timestep", "2e-5", "--damping", "0.05", "--density", "6.26e-4", "--gravity", "0", "-9.81", "0"]
    assert cli.main(["export", str(path), "--out", str(tmp_path / "x"), "--format", "mjcf", "--units", "si",
                     *args, "-q"]) == 0
    expected = prbcas.to_mjcf(model, "si", timestep=2e-5, damping=0.05, linear_density=6.26e-4,
                              gravity=[0.0, -9.81, 0.0])
    assert (tmp_path / "x" / "prb_model.xml").read_text(encoding="utf-8") == expected


def test_export_mjcf_with_density_defaults_to_a_twentieth_of_the_shortest_segment_period(tmp_path):
    """Undamped, with mass: the springs are explicit, so the step must resolve the segments' periods
    2π√(I/k), I = ρl³/3 (a uniform rod about its end), by hand here; MuJoCo stays bounded at it."""
    import math

    import numpy as np
    import pytest

    from prbcas import cli

    pytest.importorskip("mujoco")
    model, path = _model_file(tmp_path, dof=6)
    rho = 6.26e-4  # kg/m: nitinol's 6450 kg/m³ times the CTR tube's section
    assert cli.main(["export", str(path), "--out", str(tmp_path / "x"), "--format", "mjcf", "--density", str(rho),
                     "-q"]) == 0
    periods = [2 * math.pi * math.sqrt(rho * (l * 1e-3) ** 3 / 3 / (k * 1e-3))
               for l, k in zip(model.lengths, model.stiffness)]
    xml = tmp_path / "x" / "prb_model.xml"
    assert _timestep(xml) == pytest.approx(min(periods) / 20, rel=1e-12)
    w = np.array([0.004, -0.003, 0.05])
    phi, peak = _settle(xml.read_text(encoding="utf-8"), w, seconds=0.01)
    assert np.isfinite(phi).all() and peak < 2 * np.abs(model.equilibrium(w).phi).max() + 1.0


def test_export_mjcf_options_are_refused_where_they_do_not_apply(tmp_path, capsys):
    from prbcas import cli

    _, path = _model_file(tmp_path, dof=3)
    out = str(tmp_path / "x")
    assert cli.main(["export", str(path), "--out", out, "--format", "mjcf", "--gravity", "0", "0", "-9.81"]) == 2
    assert "--gravity needs --density" in capsys.readouterr().err
    assert cli.main(["export", str(path), "--out", out, "--format", "urdf", "--timestep", "1e-3"]) == 2
    assert "--timestep: options of the MJCF file, for --format mjcf or all" in capsys.readouterr().err
    assert cli.main(["export", str(path), "--out", out, "--format", "mjcf", "--damping", "-1"]) == 2
    assert ">= 0" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


# -- item 9: `prbcas fit --plot` ------------------------------------------------------------------------------
def test_fit_plot_writes_one_png_per_dof_beside_the_models(tmp_path, capsys):
    from prbcas import cli

    config = tmp_path / "small.toml"
    config.write_text(SMALL, encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["fit", str(config), "--out", str(out), "--plot"]) == 0
    err = capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["prb_n3.json", "prb_n3.png", "prb_n4.json", "prb_n4.png"]
    for n in (3, 4):
        assert (out / f"prb_n{n}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"prb_n{n}.png" in err
    assert cli.main(["fit", str(config), "--out", str(tmp_path / "plain"), "-q"]) == 0  # no --plot, no figure
    assert sorted(p.name for p in (tmp_path / "plain").iterdir()) == ["prb_n3.json", "prb_n4.json"]
