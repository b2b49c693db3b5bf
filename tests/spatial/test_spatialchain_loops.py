"""The spatial export's Functions built as loops over links (prbcas.spatial.chain_loops).

References: the SX Functions of prbcas.spatial.chain_functions (every link written out, the Jacobian
by CasADi's automatic differentiation), central finite differences of the tip pose, and the sizes of
the generated C code (linear growth in n).
"""

import numpy as np
import pytest

from prbcas.io.export import generated_c
from prbcas.spatial import SpatialPRBModel
from prbcas.spatial.chain_functions import spatial_chain_functions
from prbcas.spatial.chain_loops import spatial_chain_loops
from prbcas.spatial.export import C_NAME, c_preamble, exported_functions


def random_parameters(n, rng):
    return np.concatenate([rng.uniform(1, 5, n), rng.uniform(1, 9, 3 * n), rng.normal(0, 0.3, 3 * n),
                           rng.normal(0, 0.2, 3)])


@pytest.mark.parametrize("n", [1, 2, 5, 12])
def test_loop_functions_equal_the_sx_functions(n):
    """Random φ (up to |φ_i| ≈ 3, past π for some), w and parameters: 1e-12 relative to the largest entry."""
    rng = np.random.default_rng(n)
    loops, sx = spatial_chain_loops(n), spatial_chain_functions(n)
    for spread in (1e-5, 0.3, 1.5):
        phi, w, par = rng.normal(0, spread, 3 * n), rng.normal(size=6), random_parameters(n, rng)
        for name, args in (("fk", (phi, par)), ("jacobian", (phi, par)), ("torque", (phi, w, par)),
                           ("residual", (phi, w, par))):
            a, b = np.asarray(loops[name](*args)), np.asarray(sx[name](*args))
            assert a.shape == b.shape
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), (name, spread)


def test_exported_jacobian_matches_finite_differences_of_the_exported_pose():
    """sprb_jacobian against central differences of sprb_fk (step 1e-6: error ~1e-12·|J''| + 1e-10 round-off)."""
    rng = np.random.default_rng(4)
    n = 6
    model = SpatialPRBModel(rng.uniform(3, 8, n), rng.uniform(5, 20, (n, 3)), rng.normal(0, 0.4, (n, 3)),
                            rng.normal(0, 0.1, 3))
    fns = exported_functions(model)
    q = model.phi0.ravel() + rng.normal(0, 0.5, 3 * n)
    J = np.asarray(fns["sprb_jacobian"](q))
    R = np.asarray(fns["sprb_fk"](q)).ravel()[3:].reshape(3, 3, order="F")
    eps = 1e-6
    fd = np.zeros_like(J)
    for j in range(3 * n):
        dq = np.zeros(3 * n)
        dq[j] = eps
        up, down = np.asarray(fns["sprb_fk"](q + dq)).ravel(), np.asarray(fns["sprb_fk"](q - dq)).ravel()
        fd[:3, j] = (up[:3] - down[:3]) / (2 * eps)
        W = (up[3:] - down[3:]).reshape(3, 3, order="F") / (2 * eps) @ R.T
        fd[3:, j] = [W[2, 1], W[0, 2], W[1, 0]]
    assert np.abs(J - fd).max() <= 1e-7 * np.abs(J).max()
    # the residual and the compliance from the same Jacobian and the model's springs
    w = rng.normal(size=6)
    r = np.asarray(fns["sprb_equilibrium_residual"](q, w)).ravel()
    expect = model.stiffness.ravel() * (q - model.phi0.ravel()) - J.T @ w
    assert np.abs(r - expect).max() <= 1e-12 * np.abs(expect).max()
    C = np.asarray(fns["sprb_cartesian_compliance"](q))
    C_ref = J @ np.diag(1 / model.stiffness.ravel()) @ J.T
    assert np.abs(C - C_ref).max() <= 1e-12 * np.abs(C_ref).max()


def test_exported_functions_equal_the_model():
    """Every exported Function against the model's own SX evaluation (tip, Jacobian, residual), 1e-12 relative."""
    rng = np.random.default_rng(9)
    n = 4
    model = SpatialPRBModel(rng.uniform(3, 8, n), rng.uniform(5, 20, (n, 3)), rng.normal(0, 0.4, (n, 3)),
                            rng.normal(0, 0.1, 3))
    fns = exported_functions(model)
    sx = spatial_chain_functions(n)
    for _ in range(3):
        q, w = model.phi0.ravel() + rng.normal(0, 1.0, 3 * n), rng.normal(size=6)
        p, R = model.tip(q)
        pose = np.asarray(fns["sprb_fk"](q)).ravel()
        assert np.abs(pose - np.concatenate([p, R.ravel(order="F")])).max() <= 1e-12 * np.abs(pose).max()
        J = model.jacobian(q)
        assert np.abs(np.asarray(fns["sprb_jacobian"](q)) - J).max() <= 1e-12 * np.abs(J).max()
        r = np.asarray(sx["residual"](q, w, model.parameters)).ravel()
        got = np.asarray(fns["sprb_equilibrium_residual"](q, w)).ravel()
        assert np.abs(got - r).max() <= 1e-12 * np.abs(r).max()


def test_generated_c_grows_linearly_in_the_number_of_joints():
    """The C code holds each link body once: from 10 to 40 joints it grows by a bounded amount per joint
    (what the per-link calls and the embedded numbers take), far from the SX graph's growth."""
    def size(n):
        model = SpatialPRBModel(np.ones(n), np.ones((n, 3)), np.zeros((n, 3)))
        return len(generated_c(exported_functions(model), C_NAME, c_preamble(model))[0])

    s10, s20, s40 = size(10), size(20), size(40)
    per_joint_a, per_joint_b = (s20 - s10) / 10, (s40 - s20) / 20
    assert s10 < 100_000
    assert per_joint_b <= 1.2 * per_joint_a + 50  # linear: the cost of a joint does not grow with n
    assert per_joint_b < 2_000  # bytes per joint
