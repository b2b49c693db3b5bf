"""The exported C code is enough for a control loop (issue 31, first use 8): size macros in the header,
a Newton solve of the equilibrium wrench → φ in C, and ``gcc -Wall -Wextra -Werror`` clean.

The reference of the C solve is the Python chain's own equilibrium (PRBModel.equilibrium,
SpatialPRBModel.equilibrium: CasADi Newton with continuation), which shares none of the C code.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from prbcas import PRBModel
from prbcas.io.export import export_model
from prbcas.spatial import SpatialPRBModel
from prbcas.spatial.export import export_spatial_model

CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")
FLAGS = ["-Wall", "-Wextra", "-Werror"]

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "@H@"
int main(int argc, char** argv) {
  casadi_real w[@M@_N_WRENCH], q[@M@_N_Q] = @M@_Q0, work[@M@_SOLVE_SZ_W];
  int i, it = -1, status;
  if (argc != 1 + @M@_N_WRENCH) return 9;
  for (i = 0; i < @M@_N_WRENCH; ++i) w[i] = atof(argv[i + 1]);
  status = @P@_equilibrium_solve(w, q, work, &it);
  printf("%d %d %d %d", @M@_DOF, @M@_N_Q, status, it);
  for (i = 0; i < @M@_N_Q; ++i) printf(" %.17g", q[i]);
  printf("\n");
  return 0;
}
"""


def build(folder, c_name, prefix, macro):
    """Compile the export in ``folder`` with a driver calling the C solve; the executable's path."""
    src = DRIVER.replace("@H@", f"{c_name}.h").replace("@M@", macro).replace("@P@", prefix)
    (folder / "driver.c").write_text(src)
    exe = folder / "driver"
    run = subprocess.run([CC, *FLAGS, "-o", str(exe), str(folder / "driver.c"), str(folder / f"{c_name}.c"), "-lm"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "warning" not in run.stderr
    return exe


def solve_in_c(exe, wrench):
    out = subprocess.run([str(exe), *[repr(float(x)) for x in wrench]], capture_output=True, text=True, check=True)
    dof, nq, status, iterations, *q = out.stdout.split()
    return int(dof), int(nq), int(status), int(iterations), np.array([float(x) for x in q])


def macros(header_text):
    return dict(re.findall(r"^#define ((?:S?PRB)_MODEL_\w+) (.+)$", header_text, re.M))


def planar_model(n):
    rng = np.random.default_rng(n)
    return PRBModel(np.full(n, 27.0 / n), rng.uniform(50, 150, n), rng.uniform(0.05, 0.3, n), 0.07)


@pytest.mark.parametrize("n", [3, 10])
def test_the_c_newton_solve_gives_the_python_equilibrium(tmp_path, n):
    model = planar_model(n)
    export_model(model, tmp_path)
    exe = build(tmp_path, "prb_model", "prb", "PRB_MODEL")
    for w in ([0.005, 0.003, 0.05], [1.0, 2.0, 10.0], [-2.0, 0.5, -5.0], [0.0, 0.0, 0.0]):
        ref = model.equilibrium(w)
        assert ref.success
        dof, nq, status, iterations, phi = solve_in_c(exe, w)
        assert (dof, nq, status) == (n, n, 0)
        assert 0 <= iterations <= 50
        np.testing.assert_allclose(phi, ref.phi, rtol=0, atol=1e-10)


def test_the_spatial_c_newton_solve_gives_the_python_equilibrium(tmp_path):
    model = SpatialPRBModel([9.0, 9.0, 9.0], [[100, 100, 80], [90, 90, 70], [80, 80, 60]],
                            [[0, 0.3, 0], [0.1, 0.3, 0], [0, 0.3, 0.05]])
    export_spatial_model(model, tmp_path)
    exe = build(tmp_path, "spatial_prb_model", "sprb", "SPRB_MODEL")
    for w in ([0.5, 0.3, -0.2, 1.0, 2.0, 0.5], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]):
        ref = model.equilibrium(w)
        assert ref.success
        dof, nq, status, _, q = solve_in_c(exe, w)
        assert (dof, nq, status) == (3, 9, 0)
        np.testing.assert_allclose(q, np.ravel(ref.phi), rtol=0, atol=1e-10)


def test_the_header_macros_hold_the_models_sizes(tmp_path):
    model = planar_model(4)
    export_model(model, tmp_path / "p")
    m = macros((tmp_path / "p" / "prb_model.h").read_text())
    assert {k: int(m[f"PRB_MODEL_{k}"]) for k in ("DOF", "N_Q", "N_WRENCH", "N_TIP", "N_PARAMETERS")} == \
        {"DOF": 4, "N_Q": 4, "N_WRENCH": 3, "N_TIP": 3, "N_PARAMETERS": model.parameters.size}
    np.testing.assert_array_equal(np.array(m["PRB_MODEL_Q0"].strip("{}").split(","), float), model.phi0)
    assert float(m["PRB_MODEL_NEWTON_TOL"]) == pytest.approx(1e-12 * model.stiffness.max())
    spatial = SpatialPRBModel([5.0, 5.0], [[10, 10, 8]] * 2, [[0, 0.2, 0]] * 2)
    export_spatial_model(spatial, tmp_path / "s")
    s = macros((tmp_path / "s" / "spatial_prb_model.h").read_text())
    assert {k: int(s[f"SPRB_MODEL_{k}"]) for k in ("DOF", "N_Q", "N_WRENCH", "N_POSE", "N_PARAMETERS")} == \
        {"DOF": 2, "N_Q": 6, "N_WRENCH": 6, "N_POSE": 12, "N_PARAMETERS": spatial.parameters.size}


@pytest.mark.parametrize("n", [1, 2, 5])
def test_every_export_compiles_without_a_warning(tmp_path, n):
    export_model(planar_model(n), tmp_path)
    run = subprocess.run([CC, *FLAGS, "-c", "prb_model.c"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    spatial = SpatialPRBModel(np.full(n, 3.0), np.full((n, 3), 20.0), np.zeros((n, 3)))
    export_spatial_model(spatial, tmp_path / "s")
    run = subprocess.run([CC, *FLAGS, "-c", "spatial_prb_model.c"], cwd=tmp_path / "s", capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr


def test_the_solves_status_is_honest(tmp_path):
    """Status 0 only at an equilibrium (the residual K(φ − φ0) − Jᵀw recomputed in Python, Eq. 9), and
    a load beyond Newton's reach from φ0 within the budget ends with status 1 or 2, not a wrong 0."""
    model = planar_model(3)
    export_model(model, tmp_path)
    exe = build(tmp_path, "prb_model", "prb", "PRB_MODEL")
    statuses = set()
    for w in ([0.0, 1e9, 0.0], [5.0, -30.0, 200.0], [1e6, 1e6, 1e7], [3.0, 3.0, 0.0]):
        _, _, status, _, phi = solve_in_c(exe, w)
        statuses.add(status)
        r = model.stiffness * (phi - model.phi0) - model.torques(phi, w)
        if status == 0:
            assert np.abs(r).max() <= 1e-12 * model.stiffness.max() * (1 + np.abs(phi).max())
        else:
            assert status in (1, 2)
    assert 0 in statuses
