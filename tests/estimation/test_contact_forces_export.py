"""The frozen PRB contact-force estimator (prbcas.estimation.contact_export): .casadi and C against Python.

The reference is ``estimate_contact_forces(method="prb")`` (Levenberg-Marquardt to a step of 1e-9 natural
scales, the maximum-likelihood estimate at these data: ``prior`` None) on the Hencky chain of the catheter,
from noise-free points of the independent scipy shooting and from the same points with σ = 0.02 mm noise.
Both are the same stationary point of the same residual; the tolerance is the Python fit's own stopping
rule scaled up: arcs within 1e-7·S and forces within 1e-7·k̄/L² (measured: arcs 7e-13·S and 6e-11·S,
forces 2e-11 and 6e-9 k̄/L², noise-free and noisy). The C is
compiled with gcc -Wall -Wextra -Werror and driven by a small main.
"""

from __future__ import annotations

import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
from test_contact_forces_prb import CATHETER, CHAIN, S25
from test_contact_forces_reference import shoot

from prbcas import estimate_contact_forces
from prbcas.estimation.contact_export import contact_function, export_contact_estimator
from prbcas.estimation.prb import wrench_scales_of_chain

S = CHAIN.total_length
FORCE = wrench_scales_of_chain(CHAIN)[0]
F_TRUE = np.array([-0.005, 0.02])

_C_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "est.h"
int main(int argc, char** argv) {
  casadi_real y[256], arcs[4], forces[8], tip[3], step, conv, cost;
  int i;
  for (i = 1; i < argc && i <= 256; ++i) y[i - 1] = strtod(argv[i], NULL);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  est_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = calloc(sz_arg > 1 ? sz_arg : 1, sizeof(casadi_real*));
  casadi_real** res = calloc(sz_res > 6 ? sz_res : 6, sizeof(casadi_real*));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  arg[0] = y; res[0] = arcs; res[1] = forces; res[2] = tip; res[3] = &step; res[4] = &conv; res[5] = &cost;
  int mem = est_checkout();
  if (est(arg, res, iw, w, mem)) return 3;
  est_release(mem);
  printf("%.17g %.17g %.17g %.17g %.17g\n", arcs[0], forces[0], forces[1], step, conv);
  free(arg); free(res); free(iw); free(w);
  return 0;
}
"""


def _data(noise: float):
    pts = shoot(S, CATHETER.EI(np.array([0.0]))[0], [30.0], [F_TRUE])(S25)[:, :2]
    pts = pts + noise * np.random.default_rng(7).standard_normal(pts.shape)
    return pts, np.r_[pts[:, 0], pts[:, 1]]


def _reference(pts):
    ref = estimate_contact_forces(CATHETER, pts, S25, 0.02, method="prb", model=CHAIN)
    assert ref.success and ref.prior is None, ref.message  # the ML estimate: what the frozen function computes
    return ref


def _close(arc, forces, ref):
    assert abs(arc - ref.arc[0]) <= 1e-7 * S, (arc, ref.arc)
    assert np.abs(np.asarray(forces).ravel() - ref.forces.ravel()).max() <= 1e-7 * FORCE, (forces, ref.forces)


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_frozen_function_and_its_c_reproduce_the_python_prb_estimate(tmp_path, noise):
    pts, y = _data(noise)
    ref = _reference(pts)
    paths = export_contact_estimator(CHAIN, S25, tmp_path, contacts=1, sigma=0.02, name="est")
    f = ca.Function.load(paths["casadi"])
    arcs, forces, tip, step, conv, cost = (np.asarray(v).ravel() for v in f(y))
    _close(arcs[0], forces, ref)
    assert conv[0] == 1.0 and step[0] <= 1e-6 and np.all(tip == 0.0)
    np.testing.assert_allclose(cost[0], ref.chi2, rtol=1e-9)
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no gcc")
    (tmp_path / "main.c").write_text(_C_MAIN)
    exe = tmp_path / "prog"
    proc = subprocess.run([cc, "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(exe), "main.c",
                           paths["c"], "-lm"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe), *[repr(float(v)) for v in y]], capture_output=True, text=True, check=True)
    got = np.array([float(v) for v in out.stdout.split()])
    _close(got[0], got[1:3], ref)
    assert got[4] == 1.0


def test_unresolved_fit_says_it_did_not_converge():
    """A free tip with one contact from camera points: the contact force and the tip force nearly cancel (the
    Python fit stops at max_iter too); the frozen function must flag it (converged 0, a large step left)."""
    pts, y = _data(0.0)
    f = contact_function(CHAIN, S25, 0.02, 1, tip="free")
    out = [np.asarray(v).ravel() for v in f(y)]
    assert out[2].shape == (3,) and out[4][0] == 0.0 and out[3][0] > 1e3 * 1e-6


@pytest.mark.parametrize("kwargs, match", [
    ({"model": "chain.json"}, "fitted prbcas.PRBModel"),
    ({"contacts": 0}, "contacts"),
    ({"point_s": [10.0, 80.0]}, "point_s"),
    ({"point_s": [10.0], "contacts": 1}, "fewer than"),
    ({"sigma": -1.0}, "sigma"),
    ({"name": "not an identifier"}, "identifier"),
])
def test_export_refuses_bad_input(tmp_path, kwargs, match):
    args = {"model": CHAIN, "point_s": S25, "out_dir": tmp_path}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        export_contact_estimator(**args)
