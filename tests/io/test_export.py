"""Export of PRB models: .casadi files, generated C (compiled and called from C), JSON model files.

References: the chain's tip pose and Jacobian written out by hand from Eq. (5)-(6) in NumPy
(independent of CasADi), and the in-memory PRBModel. C results are compared with Python to 1e-12.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from prbcas import PRBModel
from prbcas.io.export import FUNCTION_NAMES, dumps, export_model, exported_functions, read_model, write_model

TOL = 1e-12


def _model(n=4, base_length=1.5):
    """A chain with unequal lengths, non-zero no-load angles, tip offset and rigid base."""
    rng = np.random.default_rng(n)
    lengths = rng.uniform(2.0, 8.0, n)
    stiffness = rng.uniform(5.0, 30.0, n)
    phi0 = rng.uniform(-0.3, 0.4, n)
    return PRBModel(lengths, stiffness, phi0, tip_offset=0.0731, base_length=base_length,
                    info={"method": "test"})


def _fk_reference(model, phi):
    theta = np.cumsum(phi)
    x = model.base_length + np.sum(model.lengths * np.cos(theta))
    y = np.sum(model.lengths * np.sin(theta))
    return np.array([x, y, theta[-1] + model.tip_offset])


def _jacobian_reference(model, phi):
    """∂x/∂φ_i = −Σ_{j>=i} l_j sin θ_j, ∂y/∂φ_i = Σ_{j>=i} l_j cos θ_j, ∂θ/∂φ_i = 1 (Eq. 5-6)."""
    theta = np.cumsum(phi)
    ls, lc = model.lengths * np.sin(theta), model.lengths * np.cos(theta)
    tail_s, tail_c = np.cumsum(ls[::-1])[::-1], np.cumsum(lc[::-1])[::-1]
    return np.vstack([-tail_s, tail_c, np.ones(model.dof)])


def _samples(model, count=5):
    rng = np.random.default_rng(42)
    return [model.phi0 + rng.uniform(-0.8, 0.8, model.dof) for _ in range(count)]


def test_exported_functions_match_model_and_hand_written_chain():
    model = _model(4)
    fns = exported_functions(model)
    assert list(fns) == list(FUNCTION_NAMES)
    w = np.array([0.003, -0.002, 0.05])
    for phi in _samples(model):
        tip = np.asarray(fns["prb_fk"](phi)).ravel()
        J = np.asarray(fns["prb_jacobian"](phi))
        assert J.shape == (3, model.dof)
        np.testing.assert_allclose(tip, _fk_reference(model, phi), rtol=0, atol=TOL)
        np.testing.assert_allclose(J, _jacobian_reference(model, phi), rtol=0, atol=TOL)
        r = np.asarray(fns["prb_equilibrium_residual"](phi, w)).ravel()
        r_ref = model.stiffness * (phi - model.phi0) - _jacobian_reference(model, phi).T @ w
        np.testing.assert_allclose(r, r_ref, rtol=0, atol=TOL)
        Kc = np.asarray(fns["prb_cartesian_stiffness"](phi))
        np.testing.assert_allclose(Kc, model.cartesian_stiffness(phi), rtol=1e-10,
                                   atol=1e-10 * np.abs(Kc).max())


def test_outputs_are_dense():
    fns = exported_functions(_model(5))
    for f in fns.values():
        for i in range(f.n_out()):
            assert f.sparsity_out(i).is_dense()


def test_fewer_than_three_joints_leave_out_the_stiffness(tmp_path):
    model = _model(2, base_length=0.0)
    written = export_model(model, tmp_path)
    assert "prb_cartesian_stiffness" not in written
    assert not (tmp_path / "prb_cartesian_stiffness.casadi").exists()
    assert (tmp_path / "prb_jacobian.casadi").exists()


def test_casadi_files_load_back(tmp_path):
    model = _model(4)
    written = export_model(model, tmp_path / "new" / "dir")
    assert sorted(p.name for p in written.values()) == sorted(
        [f"{n}.casadi" for n in FUNCTION_NAMES] + ["prb_model.c", "prb_model.h"])
    loaded = {n: ca.Function.load(str(written[n])) for n in FUNCTION_NAMES}
    w = np.array([-0.001, 0.004, -0.1])
    for phi in _samples(model):
        np.testing.assert_allclose(np.asarray(loaded["prb_fk"](phi)).ravel(), model.tip(phi), rtol=0, atol=TOL)
        np.testing.assert_allclose(np.asarray(loaded["prb_jacobian"](phi)), model.jacobian(phi), rtol=0, atol=TOL)
        r = model.stiffness * (phi - model.phi0) - model.torques(phi, w)
        np.testing.assert_allclose(np.asarray(loaded["prb_equilibrium_residual"](phi, w)).ravel(), r,
                                   rtol=0, atol=TOL)
        Kc = model.cartesian_stiffness(phi)
        np.testing.assert_allclose(np.asarray(loaded["prb_cartesian_stiffness"](phi)), Kc, rtol=1e-10,
                                   atol=1e-10 * np.abs(Kc).max())
    # no temporary files left behind
    assert not [p for p in (tmp_path / "new" / "dir").iterdir() if p.name.startswith(".")]


def test_export_is_deterministic(tmp_path):
    model = _model(3)
    export_model(model, tmp_path / "a")
    export_model(model, tmp_path / "b")
    for name in ["prb_model.c", "prb_model.h"] + [f"{n}.casadi" for n in FUNCTION_NAMES]:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_export_refuses_an_unwritable_destination(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        export_model(_model(3), blocker)
    with pytest.raises(ValueError, match="not writable"):
        export_model(_model(3), blocker / "sub")


def test_json_round_trip_is_exact(tmp_path):
    model = _model(6)
    path = write_model(model, tmp_path / "m.json", errors={"e_x": 0.1}, note="test")
    data = json.loads(path.read_text())
    assert data["note"] == "test" and data["errors"] == {"e_x": 0.1}
    back = PRBModel.from_dict(data)
    assert np.array_equal(back.parameters, model.parameters)
    again = read_model(path)
    for phi in _samples(model, 3):
        assert np.array_equal(back.tip(phi), model.tip(phi))
        assert np.array_equal(again.jacobian(phi), model.jacobian(phi))
    # canonical text: sorted keys, newline-terminated, no NaN tokens
    assert path.read_text() == dumps(data)


def test_json_drops_wall_times_and_non_finite_values(tmp_path):
    model = PRBModel([1.0, 2.0], [3.0, 4.0], [0.0, 0.1], info={"fit_time": 1.23, "n_loads": 5})
    text = write_model(model, tmp_path / "m.json", errors={"e_x": float("inf")}).read_text()
    data = json.loads(text)
    assert "fit_time" not in data["info"] and data["info"]["n_loads"] == 5
    assert data["errors"]["e_x"] is None
    with pytest.raises(ValueError, match="overwrite"):
        write_model(model, tmp_path / "x.json", stiffness=[1, 2])


@pytest.mark.parametrize("content, match", [("{not json", "not valid JSON"), ('{"lengths": [1]}', "not a PRB model"),
                                            ('[1, 2]', "not a PRB model")])
def test_read_model_errors_name_the_file(tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ValueError, match=match) as info:
        read_model(path)
    assert "bad.json" in str(info.value)


def _compiler():
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


C_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "prb_model.h"

#define N_DOF %(n)d

/* Call a generated function with CasADi's calling convention: work sizes from f_work, then
   f(arg, res, iw, w, mem) between checkout and release. */
static void call(int (*f)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int),
                 int (*work)(casadi_int*, casadi_int*, casadi_int*, casadi_int*),
                 int (*checkout)(void), void (*release)(int),
                 const casadi_real** arg_in, int n_in, casadi_real* out) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > n_in ? sz_arg : n_in));
  casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 1 ? sz_res : 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  for (int i = 0; i < n_in; ++i) arg[i] = arg_in[i];
  res[0] = out;
  int mem = checkout();
  if (f(arg, res, iw, w, mem)) { fprintf(stderr, "evaluation failed\n"); exit(3); }
  release(mem);
  free(arg); free(res); free(iw); free(w);
}

static void print(const char* name, const casadi_real* v, int count) {
  printf("%%s", name);
  for (int i = 0; i < count; ++i) printf(" %%.17g", v[i]);
  printf("\n");
}

int main(int argc, char** argv) {
  if (argc != N_DOF + 4) { fprintf(stderr, "usage: prog phi[n] fx fy m\n"); return 2; }
  casadi_real phi[N_DOF], wr[3], tip[3], J[3 * N_DOF], r[N_DOF], K[9];
  for (int i = 0; i < N_DOF; ++i) phi[i] = strtod(argv[1 + i], NULL);
  for (int i = 0; i < 3; ++i) wr[i] = strtod(argv[1 + N_DOF + i], NULL);
  const casadi_real* a1[1] = {phi};
  const casadi_real* a2[2] = {phi, wr};
  call(prb_fk, prb_fk_work, prb_fk_checkout, prb_fk_release, a1, 1, tip);
  call(prb_jacobian, prb_jacobian_work, prb_jacobian_checkout, prb_jacobian_release, a1, 1, J);
  call(prb_equilibrium_residual, prb_equilibrium_residual_work, prb_equilibrium_residual_checkout,
       prb_equilibrium_residual_release, a2, 2, r);
  call(prb_cartesian_stiffness, prb_cartesian_stiffness_work, prb_cartesian_stiffness_checkout,
       prb_cartesian_stiffness_release, a1, 1, K);
  print("tip", tip, 3);
  print("J", J, 3 * N_DOF);
  print("r", r, N_DOF);
  print("K", K, 9);
  return 0;
}
"""


def _compile(tmp_path, model):
    cc = _compiler()
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    out = tmp_path / "export"
    export_model(model, out)
    (out / "main.c").write_text(C_MAIN % {"n": model.dof})
    exe = out / "prog"
    proc = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-o", str(exe), "main.c", "prb_model.c", "-lm"],
                          cwd=out, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def _run_c(exe, phi, w):
    proc = subprocess.run([str(exe), *[repr(float(v)) for v in phi], *[repr(float(v)) for v in w]],
                          capture_output=True, text=True, check=True)
    return {line.split()[0]: np.array([float(v) for v in line.split()[1:]]) for line in proc.stdout.splitlines()}


@pytest.mark.parametrize("n", [3, 7])
def test_generated_c_matches_python(tmp_path, n):
    model = _model(n)
    exe = _compile(tmp_path, model)
    w = np.array([0.002, -0.003, 0.07])
    for phi in _samples(model, 3):
        got = _run_c(exe, phi, w)
        np.testing.assert_allclose(got["tip"], model.tip(phi), rtol=0, atol=TOL)
        # column-major 3×n, as CasADi stores it
        np.testing.assert_allclose(got["J"].reshape(n, 3).T, model.jacobian(phi), rtol=0, atol=TOL)
        np.testing.assert_allclose(got["J"].reshape(n, 3).T, _jacobian_reference(model, phi), rtol=0, atol=TOL)
        r = model.stiffness * (phi - model.phi0) - model.torques(phi, w)
        np.testing.assert_allclose(got["r"], r, rtol=0, atol=TOL)
        Kc = model.cartesian_stiffness(phi)
        np.testing.assert_allclose(got["K"].reshape(3, 3).T, Kc, rtol=1e-10, atol=1e-10 * np.abs(Kc).max())


def test_cli_export_end_to_end(tmp_path):
    """prbcas export in a subprocess: files written, .casadi loaded back equal the in-memory model."""
    model = _model(5)
    path = write_model(model, tmp_path / "prb_n5.json")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "prbcas.cli", "export", str(path), "--out", str(out), "-q"],
                          capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr
    assert sorted(Path(p).name for p in proc.stdout.split()) == sorted(
        [f"{n}.casadi" for n in FUNCTION_NAMES] + ["prb_model.c", "prb_model.h"])
    J = ca.Function.load(str(out / "prb_jacobian.casadi"))
    for phi in _samples(model, 3):
        np.testing.assert_allclose(np.asarray(J(phi)), model.jacobian(phi), rtol=0, atol=TOL)


def test_cli_export_bad_model_file_exits_2(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"lengths": [1, 2], "stiffness": [1]}')
    proc = subprocess.run([sys.executable, "-m", "prbcas.cli", "export", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "bad.json" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_export_into_a_directory_whose_name_contains_the_c_file_name(tmp_path):
    # CasADi's CodeGenerator.generate rejects prefixes containing "prb_model.c"; export must not care.
    out = tmp_path / "prb_model.c.d"
    written = export_model(_model(3), out)
    assert (out / "prb_model.c").read_text().startswith("/* prbcas PRB model export")
    assert written["prb_model.h"].exists()


# -- the same entry points for a spatial model ------------------------------------------------------------
def _spatial_tip_reference(model, q):
    """Tip pose of a spatial chain from SciPy's rotation vectors: F_i = F_{i-1} exp(φ̂_i) from the clamp
    frame F_0 = [d1 d2 d3] = [y z x], segment i l_i along d3 of F_i, the tip turned by exp(φ̂_{n+1})."""
    from scipy.spatial.transform import Rotation

    R, p = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), np.zeros(3)
    for length, phi in zip(model.lengths, np.reshape(q, (-1, 3))):
        R = R @ Rotation.from_rotvec(phi).as_matrix()
        p = p + length * R[:, 2]
    return p, R @ Rotation.from_rotvec(model.tip_offset).as_matrix()


def test_export_write_and_read_dispatch_on_a_spatial_model(tmp_path):
    """prbcas.export_model / write_model / read_model take a SpatialPRBModel (and its model file) too:
    the sprb_* Functions, whose fk agrees with SciPy's rotations to 1e-13·S, and a model file that reads
    back as the same SpatialPRBModel; a broken spatial file is refused naming the file."""
    from prbcas.spatial import SpatialPRBModel

    rng = np.random.default_rng(3)
    model = SpatialPRBModel(rng.uniform(4, 9, 3), rng.uniform(5, 20, (3, 3)), rng.normal(0, 0.2, (3, 3)),
                            rng.normal(0, 0.1, 3))
    written = export_model(model, tmp_path / "gen")
    assert sorted(written) == sorted(["sprb_fk", "sprb_jacobian", "sprb_equilibrium_residual",
                                      "sprb_cartesian_compliance", "spatial_prb_model.c", "spatial_prb_model.h"])
    fk = ca.Function.load(str(written["sprb_fk"]))
    S = model.lengths.sum()
    for q in (model.phi0.ravel() + rng.normal(0, 0.4, 9) for _ in range(3)):
        p, R = _spatial_tip_reference(model, q)
        out = np.asarray(fk(q)).ravel()
        assert np.abs(out[:3] - p).max() <= 1e-13 * S
        assert np.abs(out[3:] - R.T.ravel()).max() <= 1e-13  # vec(R), column-major
    path = write_model(model, tmp_path / "m.json", note="spatial")
    assert json.loads(path.read_text())["note"] == "spatial"
    back = read_model(path)
    assert isinstance(back, SpatialPRBModel)
    for name in ("lengths", "stiffness", "phi0", "tip_offset"):
        assert np.array_equal(getattr(back, name), getattr(model, name))
    bad = tmp_path / "bad.json"
    bad.write_text('{"kind": "spatial-prb", "lengths": [1.0]}')
    with pytest.raises(ValueError, match="bad.json: spatial PRB model data lacks stiffness"):
        read_model(bad)
