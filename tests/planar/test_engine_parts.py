"""The parts the planar Newton engine is built from, each against an independent reference: the
Lagrange basis against polynomials, the envelope LDLᵀ against NumPy's solve, the structured
equations against CasADi's automatic derivatives, and the compiled recipe against the engine's
import graph (every module whose code shapes the Functions is digested)."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import prbcas
from prbcas.planar import newton
from prbcas.planar.collocation import discretise
from prbcas.planar.envelope_ldl import envelope_ldl
from prbcas.planar.lagrange import lagrange_basis, lobatto_nodes
from prbcas.planar.newton_system import components, newton_system


@pytest.mark.parametrize("d", [1, 2, 4, 7])
def test_lagrange_basis_reproduces_polynomials_and_their_derivatives(d):
    nodes = lobatto_nodes(d)
    assert nodes[0] == 0.0 and nodes[-1] == 1.0 and np.all(np.diff(nodes) > 0)
    t = np.linspace(-0.2, 1.3, 17)
    L, dL = lagrange_basis(nodes, t)
    coef = np.random.default_rng(d).standard_normal(d + 1)  # a polynomial of degree d
    p = np.polynomial.Polynomial(coef)
    assert np.abs(L @ p(nodes) - p(t)).max() <= 1e-11 * np.abs(coef).sum()
    assert np.abs(dL @ p(nodes) - p.deriv()(t)).max() <= 1e-9 * np.abs(coef).sum() * (d + 1) ** 2


def test_envelope_ldl_solves_like_numpy():
    n, rng = 12, np.random.default_rng(4)
    first = np.array([0, 0, 0, 1, 1, 3, 3, 3, 6, 6, 9, 9])  # an envelope: non-decreasing first column
    A = np.zeros((n, n))
    for i in range(n):
        A[i, first[i]:i + 1] = rng.standard_normal(i + 1 - first[i])
    H = A @ A.T + n * np.eye(n)  # symmetric positive definite
    H[np.abs(H) < 1e-300] = 0.0
    sp = ca.DM(H).sparsity()
    factor, solve = envelope_ldl(sp)
    g = rng.standard_normal(n)
    x = np.asarray(solve(factor(ca.DM(H)), g)).ravel()
    assert np.abs(x - np.linalg.solve(H, g)).max() <= 1e-12 * np.abs(np.linalg.solve(H, g)).max()


@pytest.mark.parametrize("inner", [ca.MX, ca.SX])
def test_structured_components_equal_the_collocations_derivatives(inner):
    col = discretise(prbcas.Beam.ctr_inner_tube(), prbcas.Mesh(6, 4))
    system = newton_system(col, col.EI_scale / col.beam.length)
    assert system.structured
    parts = components(system, col.n_unknowns, inner)
    rng = np.random.default_rng(11)
    z = col.z_unloaded + 0.2 * rng.standard_normal(col.n_unknowns)
    w = np.array([0.004, -0.006, 0.1])
    g_ref = np.asarray(col.gradient(z, w)).ravel()
    H_ref = np.asarray(ca.densify(col.hessian(z, w)))
    g, h = parts["gradient_curv"](z, w)
    assert np.abs(np.asarray(g).ravel() - g_ref).max() <= 1e-12 * np.abs(g_ref).max()
    step = np.asarray(parts["solve"](parts["factor"](h), g_ref)).ravel()
    assert np.abs(step - np.linalg.solve(H_ref, g_ref)).max() <= 1e-10 * np.abs(step).max()
    _, compression, gap = parts["final"](z, w)
    assert float(compression) == pytest.approx(float(col.compression(z, w)[0]), rel=1e-12, abs=1e-18)
    assert float(gap) == pytest.approx(float(col.resolution_gap(z)[0]), rel=1e-9, abs=1e-15)


def _planar_imports(module: types.ModuleType, seen: set) -> set:
    """The prbcas.planar modules (not the chain or fit subpackages) ``module`` imports, transitively."""
    for value in vars(module).values():
        target = value if isinstance(value, types.ModuleType) else getattr(value, "__module__", None)
        if isinstance(target, str):
            target = sys.modules.get(target)
        if (isinstance(target, types.ModuleType) and target.__name__.startswith("prbcas.planar.")
                and target.__name__.count(".") == 2 and target not in seen):
            seen.add(target)
            _planar_imports(target, seen)
    return seen


def test_recipe_digests_every_module_the_engine_is_built_from(monkeypatch):
    read = []
    original = Path.read_bytes

    def recording(self):
        read.append(Path(self).resolve())
        return original(self)

    monkeypatch.setattr(Path, "read_bytes", recording)
    newton.NewtonEngine(discretise(prbcas.Beam.ctr_inner_tube(), prbcas.Mesh(4, 3)))._digest()
    built_from = _planar_imports(newton, {newton}) - {prbcas.planar.member}  # Beam's data is digested as values
    missing = {m.__name__ for m in built_from if Path(m.__file__).resolve() not in read}
    assert not missing, f"not in the compiled recipe: {sorted(missing)}"
