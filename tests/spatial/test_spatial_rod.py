"""The spatial Kirchhoff rod against independent references (planar model, closed forms, SciPy shooting)."""

import numpy as np
import pytest
from spatial_references import shoot

import prbcas
from prbcas import Status
from prbcas.spatial import Rod, SpatialLoadSet, solve_rod, solve_rods

CTR = Rod.ctr_inner_tube()
S = CTR.length
EI = float(CTR.stiffness(0.0)[0, 0])
GJ = float(CTR.stiffness(0.0)[0, 2])
STRAIGHT = Rod(S, EI, GJ)  # one straight rod for the closed forms (its Functions are built once)


def embed(w):
    """Planar [fx, fy, m] → spatial [fx, fy, 0, 0, 0, m]."""
    return np.array([w[0], w[1], 0.0, 0.0, 0.0, w[2]])


@pytest.mark.parametrize("w", [[2e-3, 5e-3, 0.1], [-7.5e-3, 7.5e-3, -0.2], [7.5e-3, -7.5e-3, 0.2]])
def test_in_plane_loads_reproduce_the_planar_model(w):
    """Both discretisations converge with order 2d at the nodes; on Mesh(16, 5) each is within ~1e-12·S
    of the exact elastica, so they must agree to 1e-9·S (tip, and shape at the nodes and between
    them, where both interpolate their polynomials, of order d + 1 in h·|u| ≈ 0.06 here)."""
    beam = prbcas.Beam.ctr_inner_tube()
    b = prbcas.solve_beam(beam, w)
    r = solve_rod(CTR, embed(w))
    assert b.success and r.success
    assert np.abs(r.tip_position - [b.tip[0], b.tip[1], 0.0]).max() <= 1e-9 * S
    d3 = r.tip_rotation[:, 2]
    assert abs(np.arctan2(d3[1], d3[0]) - b.tip[2]) <= 1e-9
    assert np.allclose(r.tip_rotation[:, 1], [0, 0, 1], atol=1e-12)  # d2 stays normal to the plane
    s_nodes = np.linspace(0, S, 17)
    assert np.abs(r.shape(s_nodes)[:, :2] - b.shape(s_nodes)[:, :2]).max() <= 1e-9 * S
    s_any = np.sort(np.random.default_rng(0).uniform(0, S, 25))  # between nodes: interpolated polynomials
    assert np.abs(r.shape(s_any)[:, :2] - b.shape(s_any)[:, :2]).max() <= 1e-9 * S


def test_out_of_plane_cantilever_small_load():
    """Straight rod, tip force along z: δz = F L³/(3EI) to O(α²) with α = F L²/EI = 1e-3. The first
    large-deflection term of the elastica is δ/L = α/3 − 4α³/105, i.e. −(4/35)α² ≈ −1.1e-7 relative
    here; the tolerance 1e-6 relative bounds it with margin, while a wrong stiffness or axis fails."""
    rod = STRAIGHT
    F = 1e-3 * EI / S**2
    r = solve_rod(rod, [0, 0, F, 0, 0, 0])
    assert r.success
    delta = F * S**3 / (3 * EI)
    assert abs(r.tip_position[2] - delta) <= 1e-6 * delta
    assert abs(r.tip_position[1]) <= 1e-12 * S


def test_pure_torsion_twist_ML_over_GJ():
    """Straight rod, axial moment M: uniform twist, tip frame rotated about x by M L/GJ (exact)."""
    rod = STRAIGHT
    M = 0.2
    r = solve_rod(rod, [0, 0, 0, M, 0, 0])
    assert r.success
    angle = M * S / GJ
    d1 = r.tip_rotation[:, 0]
    assert abs(np.arctan2(d1[2], d1[1]) - angle) <= 1e-12
    assert np.abs(r.tip_position - [S, 0, 0]).max() <= 1e-12 * S


@pytest.mark.parametrize("beta", [0.4, 2.3])
def test_oblique_force_on_straight_rod_is_planar_in_the_force_plane(beta):
    """Straight isotropic rod, force and moment in/normal to a plane through x turned by β about x:
    the planar elastica of that plane (tip to 1e-9·S)."""
    rod = STRAIGHT  # any GJ: the force plane holds no twist
    beam = prbcas.Beam(S, EI)
    fx, fy, m = -3e-3, 1.2e-2, 0.15
    e = np.array([0.0, np.cos(beta), np.sin(beta)])  # in-plane transverse axis
    nrm = np.array([0.0, -np.sin(beta), np.cos(beta)])  # plane normal (the planar z)
    w = np.concatenate([fx * np.array([1.0, 0, 0]) + fy * e, m * nrm])
    r = solve_rod(rod, w)
    b = prbcas.solve_beam(beam, [fx, fy, m])
    assert r.success and b.success
    expected = np.array([b.tip[0], 0, 0]) + b.tip[1] * e
    assert np.abs(r.tip_position - expected).max() <= 1e-9 * S


def precurved_rod():
    """Anisotropic, variable-stiffness, precurved and pretwisted: every term of the equations active."""
    return Rod(S, ("90*(1 - 0.3*s/27)", "60*(1 - 0.3*s/27)"), 70.0, curvature=(0.01, "1/27 + s/1000", 0.02))


def test_precurved_rod_general_wrench_against_scipy_shooting():
    rod = precurved_rod()
    w = np.array([5e-3, -3e-3, 4e-3, 0.05, -0.1, 0.08])
    r = solve_rod(rod, w)
    assert r.success
    p, R, sol = shoot(S, lambda s: rod.stiffness(s)[0], lambda s: rod.curvature(s)[0], w)
    assert np.abs(sol.fun).max() < 1e-12  # the root solve met m(S) = M (N·mm)
    assert np.abs(r.tip_position - p).max() <= 1e-8 * S
    assert np.abs(r.tip_rotation - R).max() <= 1e-8
    # Gauss collocation keeps the quadratic invariant |q|² of q′ = ½ q ⊗ (0, u) at every interval end
    d = r.collocation.mesh.degree
    q_ends = r.collocation.states(r.z)[0, d::d + 1, 0:4]
    assert np.abs(np.linalg.norm(q_ends, axis=1) - 1).max() <= 1e-12


def test_newton_sweep_matches_ipopt_per_load():
    rod = precurved_rod()
    loads = SpatialLoadSet.spherical(f=(0, 7.5e-3, 2), directions=6, m=(0, 0.2, 2))
    batch = solve_rods(rod, loads)
    assert batch.success.all()
    assert set(batch.solver) == {"newton"}
    for q in range(0, len(loads), 8):
        ref = solve_rod(rod, loads[q], solver="ipopt")
        assert ref.success and ref.solver == "ipopt"
        assert np.abs(batch[q].tip_position - ref.tip_position).max() <= 1e-10 * S


def test_unloaded_shape_is_the_precurved_arc():
    """CTR tube, no load: a circular arc of radius 27 mm curling toward +y, |q| = 1 at the nodes."""
    r = solve_rod(CTR, np.zeros(6))
    s = np.linspace(0, S, 9)
    x, y = 27 * np.sin(s / 27), 27 * (1 - np.cos(s / 27))
    assert np.abs(r.shape(s) - np.column_stack([x, y, 0 * s])).max() <= 1e-11 * S
    R = r.frames(s)
    assert np.abs(np.einsum("nij,nik->njk", R, R) - np.eye(3)).max() <= 1e-12


@pytest.mark.parametrize("bad, match", [
    ([1, 2, 3], "six numbers"), ([0, 0, 0, 0, 0, np.nan], "finite"), ("abc", "six numbers"),
])
def test_bad_wrench_is_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        solve_rod(CTR, bad)


@pytest.mark.parametrize("kwargs, match", [
    ({"length": -1, "EI": 1, "GJ": 1}, "length"),
    ({"length": 10, "EI": 0, "GJ": 1}, "EI must be strictly positive"),
    ({"length": 10, "EI": 1, "GJ": "1 - s"}, "GJ must be strictly positive"),
    ({"length": 10, "EI": (1, 2, 3), "GJ": 1}, "pair"),
    ({"length": 10, "EI": 1, "GJ": 1, "curvature": (0, 1)}, "three profiles"),
    ({"length": 10, "EI": 1, "GJ": 1, "curvature": (0, "1/(s-5)", 0)}, "curvature u2"),
])
def test_bad_rod_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Rod(**kwargs)


def test_rod_from_beam_and_dict_round_trip():
    beam = prbcas.Beam.variable_curvature_tube()
    rod = Rod.from_beam(beam, 50.0)
    s = np.linspace(0, beam.length, 7)
    assert np.array_equal(rod.curvature(s)[:, 1], beam.curvature(s))
    assert np.array_equal(rod.stiffness(s)[:, 0], beam.EI(s))
    again = Rod.from_dict(rod.to_dict())
    assert np.array_equal(again.curvature(s), rod.curvature(s))
    assert np.array_equal(again.stiffness(s), rod.stiffness(s))


def test_chunks_on_worker_processes_give_the_serial_results():
    """Chunks start from the unloaded solution wherever they run: identical bytes on processes."""
    loads = SpatialLoadSet.spherical(f=(0, 7.5e-3, 2), directions=4, m=(0, 0.2, 2))
    serial = solve_rods(CTR, loads, chunk_size=12)
    with prbcas.ProcessExecutor(max_workers=2) as ex:
        parallel = solve_rods(CTR, loads, chunk_size=12, executor=ex)
    assert serial.success.all()
    assert np.array_equal(serial.Z, parallel.Z)
    with pytest.raises(ValueError, match="thread"):
        import concurrent.futures as cf
        with cf.ThreadPoolExecutor(1) as pool:
            solve_rods(CTR, loads, executor=pool)


def test_large_rotation_against_scipy_shooting_continued_in_load():
    """The CTR tube curled through more than a full turn and out of plane (tip rotation ~2.4 turns of
    θ): no parametrisation singularity. The shooting reference is continued in load on its own
    (each step from its previous m(0)), independent of the collocation solution."""
    w = np.array([0.05, -0.04, 0.08, 2.0, -3.0, 20.0])
    r = solve_rod(CTR, w)
    assert r.success
    stiff, curv = (lambda s: CTR.stiffness(s)[0]), (lambda s: CTR.curvature(s)[0])
    guess = None
    for lam in (1 / 3, 2 / 3, 1.0):
        p, R, sol = shoot(S, stiff, curv, lam * w, guess=guess)
        guess = sol.x
    assert np.abs(sol.fun).max() < 1e-11
    assert np.abs(r.tip_position - p).max() <= 1e-8 * S
    assert np.abs(r.tip_rotation - R).max() <= 1e-8


@pytest.mark.parametrize("bad, match", [
    (np.zeros((2, 3)), "N×6"), ([[0, 0, 0, 0, 0, np.inf]], "finite"), ("x", "N×6"),
])
def test_bad_spatial_load_sets_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        SpatialLoadSet(bad)


def test_spherical_load_set_counts_and_directions():
    L = SpatialLoadSet.spherical(f=(0, 1.0, 3), directions=26, m=(0, 0.2, 3))
    assert len(L) == (1 + 2 * 26) * (1 + 2 * 6)
    F = L.wrenches[:, :3]
    norms = np.linalg.norm(F, axis=1)
    assert set(np.round(norms, 12)) == {0.0, 0.5, 1.0}
    assert np.abs(F[norms > 0].sum(axis=0)).max() / len(L) < 0.05  # directions spread evenly
    M = L.wrenches[:, 3:]
    assert (np.count_nonzero(M, axis=1) <= 1).all()  # moments about one axis at a time
    with pytest.raises(ValueError, match=">= 0"):
        SpatialLoadSet.spherical(f=(-1, 1, 3), directions=4)


def test_unresolved_load_fails_with_its_status_and_the_sweep_goes_on():
    """Two intervals of degree 2 cannot carry 30 N·mm (θ ≈ 10 rad): that load is failed, with a
    status saying why, its row NaN; its neighbours converge."""
    W = [[0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 30], [0, 0, 0, 0, 0, 2]]
    b = solve_rods(CTR, W, mesh=prbcas.Mesh(2, 2))
    assert b.success.tolist() == [True, False, True]
    assert b.status[1] is Status.MESH_TOO_COARSE
    assert np.isnan(b.tip_positions[1]).all() and np.isfinite(b.tip_positions[[0, 2]]).all()
    assert b.n_failed == 1 and len(b.converged()) == 2
