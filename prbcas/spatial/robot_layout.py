"""A spatial PRB model as a rigid multibody chain, and the rotation maps its exports rest on.

The spatial sibling of :mod:`prbcas.planar.robot_layout` (units, mass and options as in
:mod:`prbcas.io.robot_layout`), for :class:`prbcas.spatial.SpatialPRBModel`
(n spherical spring joints, coordinates φ_i ∈ R³, relative rotation exp(φ̂_i), spring
τ_i = diag(k_i1, k_i2, k_i3)(φ_i − φ0_i): bending about d1, bending about d2, twist about d3).

The tree
--------
* ``base``: the clamp at the origin; its frame is the world's, and the chain starts in the clamp's
  material frame F_0 = [d1 d2 d3] = [y z x] (:data:`BASE_ROTATION`).
* ``link_i`` (i = 1..n): segment i, whose body frame **is** the PRB's segment frame
  F_i = F_{i−1} exp(φ̂_i) (columns d1, d2, d3); the segment runs l_i along its local **+z** (= d3, the
  chord). This differs from the planar layout (segments along local x) on purpose: the body axes are
  the material axes, so the stiffness axes (d1, d2, d3) are body axes and the tip frame's columns are
  the model's ``tip_rotation`` directly. link_1's origin is the clamp; link_{i+1}'s is l_i along
  link_i's z.
* ``tip``: l_n along link_n's z, turned by exp(φ̂_{n+1}) (the tip offset): its pose is
  :meth:`SpatialPRBModel.tip`.

Mass (as in the planar layout): a static PRB model has none, so by default each segment gets a
regularising inertia: the isotropic moment max_j k_ij·τ_r² about its centre of mass (mid-segment),
mass 3·max_j k_ij·τ_r²/l_i²; at rest and without gravity it leaves the statics exact. With ``linear_density`` each
segment is a uniform rod.

Rotation maps (NumPy, independent of the CasADi chain so that the engine tests compare two
implementations): the unit quaternion of exp(φ̂) and its inverse, the right Jacobian J_r(φ)
(exp(φ̂)ᵀ d exp(φ̂) = (J_r(φ) dφ)^, so a body angular velocity is ω = J_r(φ) φ̇), and the Cardan
angles (a, b, c) with exp(φ̂) = Rx(a) Ry(b) Rz(c) used by the URDF (:mod:`prbcas.spatial.urdf`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.robot_layout import (
    REGULARISING_FLOOR,
    REGULARISING_TIME,
    ChainLayout,
    SegmentSpec,
    per_joint,
    physical_options,
    rod_inertia,
    units_scale,
)
from .chain import SpatialPRBModel

#: F_0, the clamp's material frame in the base frame: columns d1 = +y, d2 = +z, d3 = +x.
BASE_ROTATION = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


# -- rotation maps -----------------------------------------------------------------------------------
def hat(v) -> np.ndarray:
    """v̂ with v̂ a = v × a."""
    v = np.asarray(v, dtype=float)
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_matrix(phi) -> np.ndarray:
    """exp(φ̂) by Rodrigues' formula (series below |φ| = 1e-4, where the closed form loses digits)."""
    phi = np.asarray(phi, dtype=float)
    t2 = float(phi @ phi)
    t = math.sqrt(t2)
    a, b = (1 - t2 / 6, 0.5 - t2 / 24) if t < 1e-4 else (math.sin(t) / t, (1 - math.cos(t)) / t2)
    P = hat(phi)
    return np.eye(3) + a * P + b * P @ P


def quaternion(phi) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of exp(φ̂), MuJoCo's order."""
    phi = np.asarray(phi, dtype=float)
    t = float(np.linalg.norm(phi))
    s = 0.5 - t * t / 48 if t < 1e-4 else math.sin(0.5 * t) / t
    return np.array([math.cos(0.5 * t), *(s * phi)])


def rotation_vector(quat) -> np.ndarray:
    """φ with exp(φ̂) the rotation of a quaternion (w, x, y, z), |φ| ≤ π (any norm; q and −q agree)."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    s = float(np.linalg.norm(q[1:]))
    angle = 2.0 * math.atan2(s, q[0])
    return q[1:] * (angle / s if s > 1e-12 else 2.0 / q[0])


def matrix_quaternion(R) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (largest-pivot branch, well conditioned)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    pivots = [1 + tr, 1 + 2 * R[0, 0] - tr, 1 + 2 * R[1, 1] - tr, 1 + 2 * R[2, 2] - tr]
    cand = [[1 + tr, R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]],
            [R[2, 1] - R[1, 2], pivots[1], R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]],
            [R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], pivots[2], R[1, 2] + R[2, 1]],
            [R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], pivots[3]]]
    q = np.array(cand[int(np.argmax(pivots))])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def right_jacobian(phi) -> np.ndarray:
    """J_r(φ) = I − (1 − cos t)/t² φ̂ + (t − sin t)/t³ φ̂², t = |φ| (body angular velocity ω = J_r φ̇)."""
    phi = np.asarray(phi, dtype=float)
    t2 = float(phi @ phi)
    t = math.sqrt(t2)
    if t < 1e-4:
        a, b = 0.5 - t2 / 24, 1 / 6 - t2 / 120
    else:
        a, b = (1 - math.cos(t)) / t2, (t - math.sin(t)) / (t2 * t)
    P = hat(phi)
    return np.eye(3) - a * P + b * P @ P


def elementary(axis: int, angle: float) -> np.ndarray:
    """The rotation by ``angle`` about the body axis e_axis (0 = x, 1 = y, 2 = z)."""
    e = np.zeros(3)
    e[axis] = angle
    return rotation_matrix(e)


def cardan_xyz(R) -> np.ndarray:
    """(a, b, c) with R = Rx(a) Ry(b) Rz(c), b ∈ (−π/2, π/2); singular (refused) at |b| = π/2."""
    R = np.asarray(R, dtype=float)
    sb = float(np.clip(R[0, 2], -1.0, 1.0))
    if abs(sb) > 1 - 1e-12:
        raise ValueError("a joint rotation bends 90° about its d2 axis: its Cardan angles are singular")
    return np.array([math.atan2(-R[1, 2], R[2, 2]), math.asin(sb), math.atan2(-R[0, 1], R[0, 0])])


def cardan_rate_matrix(q) -> np.ndarray:
    """E(q): the body angular velocity of Rx(a) Ry(b) Rz(c) is ω = E(q) q̇ (columns: the three axes in
    the final body frame)."""
    a, b, c = q
    Rz, Ry = elementary(2, c), elementary(1, b)
    return np.column_stack([Rz.T @ Ry.T @ np.array([1.0, 0, 0]), Rz.T @ np.array([0, 1.0, 0]), [0, 0, 1.0]])


def cardan_configuration(phi) -> np.ndarray:
    """Cardan angles (3n: a, b, c per joint, exp(φ̂_i) = Rx(a) Ry(b) Rz(c)) of rotation vectors φ (n, 3)."""
    phi = np.asarray(phi, dtype=float).reshape(-1, 3)
    return np.concatenate([cardan_xyz(rotation_matrix(p)) for p in phi])


def phi_of_cardan(q) -> np.ndarray:
    """Rotation vectors (n, 3) of Cardan angles (3n): φ_i = log(Rx(a) Ry(b) Rz(c))."""
    q = np.asarray(q, dtype=float).reshape(-1, 3)
    return np.array([rotation_vector(matrix_quaternion(elementary(0, a) @ elementary(1, b) @ elementary(2, c)))
                     for a, b, c in q])


def phi_cardan_derivative(q, phi) -> np.ndarray:
    """∂φ/∂q = J_r(φ)⁻¹ E(q) of one joint (3 × 3), for its Cardan angles q and rotation vector φ."""
    return np.linalg.solve(right_jacobian(phi), cardan_rate_matrix(q))


def roll_pitch_yaw(R) -> np.ndarray:
    """URDF's ``rpy`` of a rotation matrix: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    R = np.asarray(R, dtype=float)
    sp = float(np.clip(-R[2, 0], -1.0, 1.0))
    if abs(sp) > 1 - 1e-12:  # gimbal lock: put the whole turn about z into yaw
        return np.array([0.0, math.copysign(0.5 * math.pi, sp), math.atan2(-R[0, 1], R[1, 1])])
    return np.array([math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0])])


# -- the layout ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SphericalJointSpec:
    """One spherical joint with its diagonal spring, in model units.

    Attributes
    ----------
    name : str
    stiffness : tuple of 3 float
        (k1, k2, k3) about the child frame's d1, d2, d3 (force·length/rad), on the coordinates φ.
    reference : tuple of 3 float
        φ0 (rad), the rotation vector of the unloaded joint.
    damping : float
        Isotropic viscous damping on the body angular velocity (force·length·s/rad), 0 if none.
    """

    name: str
    stiffness: tuple
    reference: tuple
    damping: float


@dataclass(frozen=True, kw_only=True)
class SpatialBodySpec(SegmentSpec):
    """One rigid segment along its local +z (:class:`~prbcas.io.robot_layout.SegmentSpec`); its frame is
    the PRB's segment frame F_i (module notes), its offset (0, 0, l_{i−1}) (0 for link_1), its principal
    axes x, y, z = d1, d2, d3.

    Attributes
    ----------
    joint : SphericalJointSpec
    """

    joint: SphericalJointSpec


@dataclass(frozen=True, kw_only=True)
class SpatialRigidChain(ChainLayout):
    """A spatial PRB model laid out as a serial rigid chain (module notes; the common fields are
    :class:`~prbcas.io.robot_layout.ChainLayout`'s).

    Attributes
    ----------
    bodies : tuple of SpatialBodySpec
    base_rotation : ndarray (3, 3)
        F_0, link_1's frame at zero joint rotation (:data:`BASE_ROTATION`).
    tip_position : tuple of 3 float
        The tip frame's origin in link_n's frame, (0, 0, l_n).
    tip_rotation : ndarray (3, 3)
        exp(φ̂_{n+1}), the tip frame in link_n's frame.
    """

    bodies: tuple
    base_rotation: np.ndarray
    tip_position: tuple
    tip_rotation: np.ndarray


def spatial_rigid_chain(model: SpatialPRBModel, units: str = "mm", *, linear_density=None, gravity=None,
                        damping=0.0, radius=None, regularising_time=REGULARISING_TIME) -> SpatialRigidChain:
    """Lay out a spatial PRB model as a rigid chain in the requested units (module notes).

    Parameters
    ----------
    model : SpatialPRBModel
    units : {"mm", "si"}
    linear_density : float or array_like (n,), optional
        Segment mass per length (kg/m). Default: massless (regularising inertia).
    gravity : array_like (3,), optional
        Gravity in the base frame (m/s²); needs ``linear_density``.
    damping : float or array_like (n,)
        Isotropic joint damping in prbcas units (N·mm·s/rad), converted to ``units``.
    radius : float, optional
        Visual radius (mm). Default 1% of the total length.
    regularising_time : float
        τ_r (s) of the regularising inertia.
    """
    if not isinstance(model, SpatialPRBModel):
        raise ValueError(f"model must be a prbcas SpatialPRBModel, got {type(model).__name__}")
    units, scale = units_scale(units)
    n = model.dof
    damping = per_joint(damping, n, "damping") * scale
    opts = physical_options(units, scale, model.lengths, float(model.lengths.sum()), linear_density=linear_density,
                            gravity=gravity, radius=radius, regularising_time=regularising_time)
    lengths = model.lengths * scale
    k = model.stiffness * scale
    bodies = []
    for i in range(n):
        if opts.masses is None:  # isotropic k·τ_r² (a rod's axial moment would break A + B >= C)
            transverse = axial = k[i].max() * regularising_time**2
            m_i = 3.0 * transverse / lengths[i] ** 2
            # raised to the floor MuJoCo can hold (REGULARISING_FLOOR), the statics unchanged
            raise_by = max(1.0, REGULARISING_FLOOR / m_i, REGULARISING_FLOOR / transverse)
            m_i, transverse = m_i * raise_by, transverse * raise_by
            axial = transverse
        else:
            m_i = opts.masses[i]
            transverse, axial = rod_inertia(m_i, lengths[i], opts.radius)
        joint = SphericalJointSpec(f"joint_{i + 1}", tuple(float(v) for v in k[i]),
                                   tuple(float(v) for v in model.phi0[i]), float(damping[i]))
        offset = (0.0, 0.0, 0.0 if i == 0 else float(lengths[i - 1]))
        bodies.append(SpatialBodySpec(name=f"link_{i + 1}", offset=offset, length=float(lengths[i]), joint=joint,
                                      mass=float(m_i), com=(0.0, 0.0, 0.5 * float(lengths[i])),
                                      inertia=(float(transverse), float(transverse), float(axial))))
    return SpatialRigidChain(bodies=tuple(bodies), base_rotation=BASE_ROTATION.copy(),
                             tip_position=(0.0, 0.0, float(lengths[-1])),
                             tip_rotation=rotation_matrix(model.tip_offset), units=units, gravity=opts.gravity,
                             radius=float(opts.radius), massless=opts.masses is None,
                             regularising_time=float(regularising_time))
