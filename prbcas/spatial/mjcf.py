"""A spatial PRB model as MJCF: one MuJoCo ball joint per spherical joint, springs exact by a callback.

Kinematics: exact
-----------------
The chain of :mod:`prbcas.spatial.robot_layout` becomes nested bodies whose frames are the PRB's segment
frames F_i (segment along local +z = d3), each with a ``<joint type="ball">``. MuJoCo composes a ball
joint on the right, xquat_i = xquat_{i−1} ⊗ qpos_i, so with ``qpos_i`` = the unit quaternion of
exp(φ̂_i) (:func:`qpos_of`) the body frames are F_i = F_{i−1} exp(φ̂_i) exactly and the ``tip`` site
is the PRB tip pose (``site_xpos``, ``site_xmat`` = columns d1 d2 d3). A hinge triplet would
represent exp(φ̂) only to first order in φ (a rotation vector is not three elementary angles).
``<key name="unloaded">`` holds qpos of φ0; ``qpos0`` (``mj_resetData``) is the straight chain.

Springs: exact with :class:`SpatialSprings`, exact natively only in a special case
------------------------------------------------------------------------------------
MuJoCo's ball-joint spring is one scalar: qfrc_spring = −k·v with v the rotation vector of
qpos_spring⁻¹ ⊗ qpos (``mju_subQuat``) in the child frame, and qpos_spring is the identity
quaternion for every ball joint (``springref`` is ignored for balls; measured in MuJoCo 4.0.1). The
PRB spring is the anisotropic generalised force −K(φ − φ0) on φ. The ball's degrees of freedom are
the body angular velocity ω = J_r(φ) φ̇ (J_r the right Jacobian of SO(3)), so by virtual power the
PRB spring, expressed on MuJoCo's dofs, is

    τ_ω = −J_r(φ)⁻ᵀ K (φ − φ0).                                                        (*)

For K = k·I and φ0 = 0 this is −kφ (J_r(φ)ᵀφ = φ): MuJoCo's own ball spring, exactly. Such joints
get ``stiffness = k`` in the file. Every other joint gets ``stiffness = 0`` (a scalar spring toward
the straight chain would be wrong at first order for a precurved member, whose φ0 ≠ 0, and a
member's twist stiffness GJ differs from its bending EI), and its spring is (*), supplied by
:class:`SpatialSprings` from the file's ``<custom>`` numerics ``prbcas_stiffness`` (n × 3, model
units) and ``prbcas_phi0`` (n × 3, rad), either

* each step into ``qfrc_applied`` (``d.qfrc_applied[:] = springs.correction(d.qpos)`` before adding
  loads with ``mj_applyFT``), or
* as MuJoCo's passive-force callback, ``mujoco.set_mjcb_passive(springs)``, which adds it to
  ``qfrc_passive`` inside ``mj_passive`` (process-global in MuJoCo: reset with
  ``mujoco.set_mjcb_passive(None)``).

The correction is (*) minus whatever MuJoCo's native ball spring gives (it reads ``jnt_stiffness``),
so qfrc_passive + correction is the PRB spring whatever stiffness the file carries. A quaternion fixes
φ_i only up to its branch (θ + 2πk)a; the springs continue φ_i from their previous evaluation
(:meth:`SpatialSprings.reset`), so a joint turned past π keeps the spring of its continued angle. Without it, a
model loaded in the plain MuJoCo viewer has the exact kinematics but only the native springs (none,
unless K is isotropic and φ0 = 0): that is stated in the file's ``prbcas_spring`` text.

Hinge triplets (``spatial_joints="hinge"``): the alternative
------------------------------------------------------------
Each spherical joint as hinges ``joint_i_1..3`` about the body's x, y, z (d1, d2, d3) in one body;
MuJoCo composes them in the order written, so qpos_i are Cardan angles with
exp(φ̂_i) = Rx(a) Ry(b) Rz(c): the same exact kinematics through the coordinate map of the URDF
(:mod:`prbcas.spatial.urdf`; a rotation vector is not three hinge angles, so qpos ≠ φ). Each
hinge carries MuJoCo's native spring k_ij(q_j − q0_j), q0 = Cardan(φ0): the unloaded shape is exact,
but the PRB spring's stiffness on q is (∂φ/∂q)ᵀK(∂φ/∂q), diagonal only at φ = 0. So the native
springs agree with the PRB to first order (tip error O(ε²) under ε·w) only for a straight member
(φ0 = 0); for a precurved one the tangent stiffness is already wrong, and the error is first order
(measured in MuJoCo under the out-of-plane 10 mN force of ``studies/mujoco_spatial.py``: 8% of
the tip deflection at 4 DoF and 3.8% at 10 DoF for the CTR models, φ0 ≈ (0, 0.25, 0) rad per joint,
at every load scale from 0.1 to 10 mN; ``studies/results/mujoco_spatial_hinge_native.md``).
:class:`SpatialSprings` corrects it to the exact −(∂φ/∂q)ᵀK(φ − φ0). Use it when the plain file must
carry per-axis springs (viewers, tools that ignore callbacks); otherwise the ball chain, whose
coordinates have no gimbal lock (Cardan angles lock at b = ±90°).

Simulation, units, mass: as for the planar MJCF (:mod:`prbcas.planar.mjcf`, :mod:`prbcas.io.robot_layout`):
massless by default with the regularising inertia; the default damping (isotropic per ball, MuJoCo
treats it implicitly with ``implicitfast``) is d_i = τ_d·max_j k_ij, so the chain relaxes as an
overdamped flow; the correction (*) is an explicit force, stable for time steps below about
2·d_i/max_j k_ij = 2τ_d.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from ..io.robot_layout import REGULARISING_TIME
from ..io.robot_xml import mjcf_capsule, mjcf_head, mjcf_inertial, mjcf_tip, mjcf_world, num, vec
from .chain import SpatialPRBModel
from .robot_layout import (
    SpatialRigidChain,
    cardan_configuration,
    matrix_quaternion,
    phi_cardan_derivative,
    phi_of_cardan,
    quaternion,
    right_jacobian,
    rotation_vector,
    spatial_rigid_chain,
)
from .rotations import unwrap_rotation_vector

#: Names of the ``<custom>`` numerics that carry the anisotropic springs.
STIFFNESS_NUMERIC, PHI0_NUMERIC = "prbcas_stiffness", "prbcas_phi0"
#: ``spatial_joints`` choices: one ball joint, or a Cardan hinge triplet, per spherical joint.
SPATIAL_JOINTS = ("ball", "hinge")


def qpos_of(phi, joints: str = "ball") -> np.ndarray:
    """MuJoCo qpos of joint rotation vectors φ (n, 3): the unit quaternions of exp(φ̂_i) (4n, ball
    joints) or the Cardan angles with exp(φ̂_i) = Rx Ry Rz (3n, hinge triplets)."""
    phi = np.asarray(phi, dtype=float).reshape(-1, 3)
    if joints == "hinge":
        return cardan_configuration(phi)
    return np.concatenate([quaternion(p) for p in phi])


def phi_of(qpos, joints: str = "ball", reference=None) -> np.ndarray:
    """Joint rotation vectors (n, 3) of a spatial PRB model's MuJoCo qpos (inverse of :func:`qpos_of`):
    |φ_i| ≤ π, or with ``reference`` (n, 3) the rotation vectors nearest it, past π if need be
    (:func:`prbcas.spatial.rotations.unwrap_rotation_vector`)."""
    if joints == "hinge":
        phi = phi_of_cardan(qpos)
    else:
        phi = np.array([rotation_vector(qi) for qi in np.asarray(qpos, dtype=float).reshape(-1, 4)])
    return phi if reference is None else unwrap_rotation_vector(phi, np.reshape(reference, phi.shape))


def natively_exact(stiffness, phi0) -> bool:
    """True when MuJoCo's scalar ball spring is the PRB spring exactly: k1 = k2 = k3 and φ0 = 0."""
    k = np.asarray(stiffness, dtype=float)
    return bool(np.all(k == k[0]) and not np.any(np.asarray(phi0, dtype=float)))


class SpatialSprings:
    """The exact anisotropic PRB springs of a spatial prbcas MJCF model, on MuJoCo's dofs.

    Ball joints: (*) of the module notes. Hinge triplets (Cardan angles q_i): by virtual work
    τ_q = −(∂φ/∂q)ᵀ K (φ − φ0) with ∂φ/∂q = J_r(φ)⁻¹ E(q).

    Parameters
    ----------
    mj_model : mujoco.MjModel
        Compiled from :func:`to_mjcf` of a :class:`SpatialPRBModel` (it reads the ``<custom>``
        numerics ``prbcas_stiffness`` and ``prbcas_phi0`` and the joints ``joint_i`` (ball) or
        ``joint_i_1..3`` (hinges)).
    """

    def __init__(self, mj_model):
        try:
            k = np.array(mj_model.numeric(STIFFNESS_NUMERIC).data, dtype=float).reshape(-1, 3)
            phi0 = np.array(mj_model.numeric(PHI0_NUMERIC).data, dtype=float).reshape(-1, 3)
        except KeyError:
            raise ValueError("not a prbcas spatial MJCF model: it lacks the <custom> numerics "
                             f"{STIFFNESS_NUMERIC} and {PHI0_NUMERIC}") from None
        try:
            mj_model.joint("joint_1")
            self.joints = "ball"
        except KeyError:
            self.joints = "hinge"
        self.stiffness, self.phi0, self.nv = k, phi0, int(mj_model.nv)
        names = [f"joint_{i + 1}" if self.joints == "ball" else f"joint_{i + 1}_1" for i in range(k.shape[0])]
        try:
            first = [mj_model.joint(name) for name in names]
        except KeyError as exc:
            raise ValueError(f"not a prbcas spatial MJCF model: joint {exc} is missing") from None
        self.qposadr = np.array([int(j.qposadr[0]) for j in first])
        self.dofadr = np.array([int(j.dofadr[0]) for j in first])
        width = 1 if self.joints == "ball" else 3  # MuJoCo's spring parameters per spherical joint
        self.native_stiffness = np.array([mj_model.jnt_stiffness[j.id:j.id + width] for j in first])
        self.native_reference = np.array([mj_model.qpos_spring[a:a + width] for a in self.qposadr])
        self.reset()

    def reset(self, phi=None) -> None:
        """Restart the continuation of the joint rotation vectors at φ (n, 3) (default φ0).

        A quaternion (or a Cardan triplet) fixes φ_i only up to the branch (θ + 2πk)a; the springs take
        the branch nearest the φ of their previous evaluation, so a joint turned past π along a
        simulation or a load path keeps its continued angle and the spring K(φ − φ0) of the PRB model
        (the chain's coordinates are continuous, :mod:`prbcas.spatial.chain`). Call this after setting
        qpos to a configuration not reached continuously from the last one evaluated.
        """
        phi = self.phi0 if phi is None else np.asarray(phi, dtype=float).reshape(self.phi0.shape)
        if not np.isfinite(phi).all():
            raise ValueError("phi must be finite joint rotation vectors")
        self.phi = phi.copy()

    def rotation_vectors(self, qpos) -> np.ndarray:
        """The joint rotation vectors (n, 3) of qpos continued from the last evaluation (:meth:`reset`)."""
        q = np.asarray(qpos, dtype=float)
        if self.joints == "ball":
            phi = np.array([rotation_vector(q[a:a + 4]) for a in self.qposadr])
        else:
            phi = np.concatenate([phi_of_cardan(q[a:a + 3]) for a in self.qposadr])
        self.phi = unwrap_rotation_vector(phi, self.phi)
        return self.phi.copy()

    def torque(self, qpos) -> np.ndarray:
        """The PRB spring force on MuJoCo's dofs (nv,): −J_r⁻ᵀK(φ − φ0) (ball) or −(∂φ/∂q)ᵀK(φ − φ0) (hinges),
        φ continued past π from the last evaluation (:meth:`reset`)."""
        out = np.zeros(self.nv)
        continued = self.rotation_vectors(qpos)
        for i, (qa, va) in enumerate(zip(self.qposadr, self.dofadr)):
            phi = continued[i]
            if self.joints == "ball":
                out[va:va + 3] = -np.linalg.solve(right_jacobian(phi).T, self.stiffness[i] * (phi - self.phi0[i]))
            else:
                q = np.asarray(qpos[qa:qa + 3], dtype=float)
                out[va:va + 3] = -phi_cardan_derivative(q, phi).T @ (self.stiffness[i] * (phi - self.phi0[i]))
        return out

    def native(self, qpos) -> np.ndarray:
        """MuJoCo's own joint springs (``qfrc_spring``) at qpos.

        −k·log(qpos_i) per ball, −k_j(q_j − springref_j) per hinge.
        """
        out = np.zeros(self.nv)
        for i, (qa, va) in enumerate(zip(self.qposadr, self.dofadr)):
            if self.joints == "ball":
                out[va:va + 3] = -self.native_stiffness[i][0] * rotation_vector(qpos[qa:qa + 4])
            else:
                out[va:va + 3] = -self.native_stiffness[i] * (np.asarray(qpos[qa:qa + 3]) - self.native_reference[i])
        return out

    def correction(self, qpos) -> np.ndarray:
        """The PRB spring minus MuJoCo's native one: what to add to ``qfrc_passive`` (or ``qfrc_applied``)."""
        return self.torque(qpos) - self.native(qpos)

    def __call__(self, mj_model, mj_data) -> None:
        """MuJoCo passive-force callback (``mujoco.set_mjcb_passive(springs)``): add the correction."""
        mj_data.qfrc_passive[:] += self.correction(mj_data.qpos)


def _spring_note(chain: SpatialRigidChain, joints: str, native) -> str:
    if joints == "hinge":
        return ("hinge triplets: native per-axis springs diag(k)(q - q0) on the Cardan angles, q0 = Cardan(phi0): "
                "first order only; exact with prbcas.spatial.mjcf.SpatialSprings (anisotropic K on phi)")
    return ("native ball springs exact for joints " + (",".join(str(i + 1) for i, ok in enumerate(native) if ok)
                                                       or "none")
            + "; the others need prbcas.spatial.mjcf.SpatialSprings (anisotropic K, phi0)")


def _joint_attributes(spec, joints: str, native: bool) -> list:
    """The ``<joint>`` attributes of one spherical joint: one ball, or three Cardan hinges."""
    if joints == "ball":
        attrs = [{"name": spec.name, "type": "ball", "stiffness": num(spec.stiffness[0] if native else 0.0)}]
    else:  # MuJoCo composes a body's joints in the order written: Rx(a) Ry(b) Rz(c)
        q0 = cardan_configuration(spec.reference)
        attrs = [{"name": f"{spec.name}_{j + 1}", "type": "hinge", "axis": vec(np.eye(3)[j]),
                  "stiffness": num(spec.stiffness[j]), "springref": num(q0[j])} for j in range(3)]
    for ja in attrs:
        if spec.damping > 0:
            ja["damping"] = num(spec.damping)
    return attrs


def spatial_chain_mjcf(chain: SpatialRigidChain, name: str, timestep: float, integrator: str,
                       joints: str = "ball") -> ET.Element:
    """The ``<mujoco>`` element of a spatial rigid chain (module notes); ``joints`` in :data:`SPATIAL_JOINTS`."""
    labels = chain.labels
    native = [natively_exact(b.joint.stiffness, b.joint.reference) for b in chain.bodies]
    coordinates = ("Ball joint i: qpos = quaternion of exp(phi_i)" if joints == "ball" else
                   "Hinges joint_i_1..3 about x, y, z: qpos = Cardan angles with exp(phi_i) = Rx Ry Rz")
    root, custom = mjcf_head(name, (
        f" prbcas spatial PRB model: units length {labels['length']}, stiffness {labels['stiffness']}, "
        f"damping {labels['damping']}, mass {labels['mass']}, time {labels['time']}, angles rad. {coordinates} "
        "(phi_i the prbcas rotation vector); body frames = PRB segment frames (segment along local z). "
        "Springs: K and phi0 in <custom> numerics; exact with prbcas.spatial.mjcf.SpatialSprings "
        "(qfrc_applied or mjcb_passive). " + ("Massless PRB: regularising inertia, statics exact. "
                                               if chain.massless else "")), chain, timestep, integrator)
    ET.SubElement(custom, "text", name="prbcas_spring", data=_spring_note(chain, joints, native))
    ET.SubElement(custom, "numeric", name=STIFFNESS_NUMERIC,
                  data=vec(np.concatenate([b.joint.stiffness for b in chain.bodies])))
    ET.SubElement(custom, "numeric", name=PHI0_NUMERIC,
                  data=vec(np.concatenate([b.joint.reference for b in chain.bodies])))
    parent = mjcf_world(root, chain)
    for i, body in enumerate(chain.bodies):
        attrs = {"name": body.name, "pos": vec(body.offset)}
        if i == 0:
            attrs["quat"] = vec(matrix_quaternion(chain.base_rotation))
        el = ET.SubElement(parent, "body", attrs)
        for ja in _joint_attributes(body.joint, joints, native[i]):
            ET.SubElement(el, "joint", ja)
        mjcf_inertial(el, body)
        mjcf_capsule(el, f"segment_{i + 1}", (0, 0, body.length), chain.radius)
        parent = el
    mjcf_tip(parent, chain, vec(matrix_quaternion(chain.tip_rotation)))
    keys = ET.SubElement(root, "keyframe")
    ET.SubElement(keys, "key", name="unloaded", qpos=vec(qpos_of([b.joint.reference for b in chain.bodies], joints)))
    return root


def spatial_mjcf_root(model: SpatialPRBModel, units, *, linear_density, gravity, damping, radius, timestep,
                      integrator, regularising_time=REGULARISING_TIME, name="prbcas_prb",
                      relaxation_time: float, joints: str = "ball") -> ET.Element:
    """Build the spatial model's MJCF tree (:func:`prbcas.io.mjcf.to_mjcf` validates the other options)."""
    if joints not in SPATIAL_JOINTS:
        raise ValueError(f"spatial_joints must be one of {SPATIAL_JOINTS}, got {joints!r}")
    if damping is None:
        damping = relaxation_time * model.stiffness.max(axis=1) if linear_density is None else 0.0
    chain = spatial_rigid_chain(model, units, linear_density=linear_density, gravity=gravity, damping=damping,
                                radius=radius, regularising_time=regularising_time)
    return spatial_chain_mjcf(chain, name, float(timestep), integrator, joints)


__all__ = ["SpatialSprings", "qpos_of", "phi_of", "natively_exact", "spatial_chain_mjcf", "spatial_mjcf_root",
           "STIFFNESS_NUMERIC", "PHI0_NUMERIC", "SPATIAL_JOINTS"]
