"""A planar PRB model and its obstacles as MJCF: MuJoCo's contact against the same walls and posts.

:func:`mjcf_with_obstacles` writes :func:`prbcas.to_mjcf` (mm units) with the links' capsules made
collision geoms (``contype`` 1, ``conaffinity`` 0: the links do not touch each other) and the
obstacles added to the world body (``contype`` 0, ``conaffinity`` 1, ``condim`` 1: frictionless, as
prbcas's contact; MuJoCo's default has friction):

* a :class:`~prbcas.obstacles.Wall` as a ``plane`` geom whose z axis is the wall's normal, moved
  by the capsule radius r against the normal: the capsule's surface touches it when its centreline
  is on the wall, as prbcas's gap is that of the centreline;
* a :class:`~prbcas.obstacles.Point` of radius R > r as a ``cylinder`` of radius R − r along z (the
  same offset).

A lumen (:class:`~prbcas.obstacles.Circle` kept inside) is concave, which no MuJoCo geom is: it is
refused. MuJoCo's contacts are soft (``solref``, ``solimp``): the equilibrium it settles at matches
:func:`prbcas.planar.chain.contact.chain_contact_equilibrium` up to the penetration its contact
model allows. That penetration is about f·(1 − d)/d·τ²/M_eff (d = ``solimp``'s impedance, τ the
``solref`` time constant, M_eff the effective mass at the contact): with a massless model's
regularising inertia (:mod:`prbcas.io.robot_layout`) it is millimetres, so by default the links get
a mass of ``linear_density`` = 1 kg/m (no gravity: the statics are unchanged) and the joints the
damping 0.01 s·k_i, and τ is two time steps: a few µm for the forces of a catheter.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from ..io.mjcf import to_mjcf
from ..obstacles import Circle, Point, Wall, check_obstacles

__all__ = ["mjcf_with_obstacles", "settle", "settle_contacts"]


def _num(v: float) -> str:
    return repr(float(v))


def mjcf_with_obstacles(model, obstacles, *, radius: float | None = None, solref=None,
                        solimp=(0.9999, 0.9999, 0.001, 0.5, 2.0), linear_density=1.0, damping=None,
                        timestep: float = 1e-4, **kwargs) -> str:
    """MJCF text of ``model`` with ``obstacles`` as collision geoms (module notes).

    Parameters
    ----------
    model : PRBModel
    obstacles : sequence of Wall / Point (radius > capsule radius)
    radius : float, optional
        The links' capsule radius (mm); default the smaller of 1% of the chain's length and half the
        smallest post radius.
    solref, solimp : sequences
        MuJoCo's contact parameters for the obstacle geoms (default ``solref`` (2·timestep, 1)).
    linear_density, damping, timestep
        As for :func:`prbcas.to_mjcf`; defaults 1 kg/m, 0.01 s·k_i and 0.1 ms (module notes).
    **kwargs
        Passed to :func:`prbcas.to_mjcf` (``timestep``, ``damping``, ...); the units are mm.
    """
    obstacles = check_obstacles(obstacles)
    if kwargs.get("units", "mm") != "mm":
        raise ValueError("mjcf_with_obstacles writes mm units only")
    kwargs.pop("units", None)
    posts = [o.radius for o in obstacles if isinstance(o, Point)]
    for o in obstacles:
        if isinstance(o, Circle):
            raise ValueError(f"{o!r}: a lumen is concave and MuJoCo's geoms are convex; it is not exported")
        if isinstance(o, Point) and o.radius == 0.0:
            raise ValueError(f"{o!r}: a zero-radius pin has no MuJoCo geom; give it a radius")
    r = float(radius) if radius is not None else min([0.01 * model.total_length, *(0.5 * p for p in posts)])
    if not r > 0 or any(p <= r for p in posts):
        raise ValueError(f"the capsule radius ({r:g} mm) must be positive and below every post's radius {posts}")
    solref = (2.0 * timestep, 1.0) if solref is None else solref
    damping = 0.01 * model.stiffness if damping is None else damping
    root = ET.fromstring(to_mjcf(model, "mm", radius=r, linear_density=linear_density, damping=damping,
                                 timestep=timestep, **kwargs))
    for geom in root.iter("geom"):
        if geom.get("name", "").startswith("segment_") or geom.get("name", "") == "base_segment":
            geom.set("contype", "1")
            geom.set("conaffinity", "0")
    world = root.find("worldbody")
    ref, imp = " ".join(_num(v) for v in solref), " ".join(_num(v) for v in solimp)
    for i, o in enumerate(obstacles):
        attrs = {"name": f"obstacle_{i}", "contype": "0", "conaffinity": "1", "condim": "1", "solref": ref,
                 "solimp": imp, "rgba": "0.6 0.6 0.6 0.5"}  # condim 1: frictionless, as prbcas's contact
        if isinstance(o, Wall):
            n = o.unit_normal
            p = o.point - r * n
            attrs.update(type="plane", size="0 0 1", pos=f"{_num(p[0])} {_num(p[1])} 0",
                         zaxis=f"{_num(n[0])} {_num(n[1])} 0")
        else:
            attrs.update(type="cylinder", size=f"{_num(o.radius - r)} {_num(10.0 * r)}",
                         pos=f"{_num(o.center[0])} {_num(o.center[1])} 0")
        ET.SubElement(world, "geom", attrs)
    return ET.tostring(root, encoding="unicode")


def _run(mjcf: str, wrench, steps: int):
    """(model, data, tip site id) after ``steps`` steps from the unloaded pose under the tip ``wrench``."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(mjcf)
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    f, mz = np.array([wrench[0], wrench[1], 0.0]), np.array([0.0, 0.0, wrench[2]])
    for _ in range(int(steps)):
        mujoco.mj_step1(m, d)
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(m, d, f, mz, d.site_xpos[sid].copy(), int(m.site_bodyid[sid]), d.qfrc_applied)
        mujoco.mj_step2(m, d)
    mujoco.mj_forward(m, d)
    return m, d, sid


def settle(mjcf: str, wrench, steps: int = 20000):
    """Step the MJCF model from its unloaded pose under the tip ``wrench`` (mm, N, N·mm): (qpos, tip x, y)."""
    _, d, sid = _run(mjcf, wrench, steps)
    return d.qpos.copy(), d.site_xpos[sid][:2].copy()


def settle_contacts(mjcf: str, wrench, steps: int = 20000):
    """:func:`settle`, and MuJoCo's contacts at the end: (qpos, tip x, y, contacts).

    ``contacts`` is one ``(obstacle index, point (2,), force (2,))`` per obstacle touched: the force on the
    member (N, the sum of that obstacle's contacts, from ``mujoco.mj_contactForce``) and its point,
    the force-weighted mean of MuJoCo's contact points moved by the capsule radius onto the centreline.
    """
    import mujoco

    m, d, sid = _run(mjcf, wrench, steps)
    per: dict = {}
    out6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in (g1, g2)]
        k = 0 if names[0].startswith("obstacle_") else 1 if names[1].startswith("obstacle_") else None
        if k is None:
            continue
        mujoco.mj_contactForce(m, d, i, out6)
        frame = np.asarray(c.frame).reshape(3, 3)
        on_geom2 = frame.T @ out6[:3]  # the force of geom1 on geom2, world frame
        force = on_geom2 if k == 0 else -on_geom2  # on the member
        normal = frame[0] if k == 0 else -frame[0]  # from the obstacle towards the member
        r = float(m.geom_size[g2 if k == 0 else g1][0])  # the capsule radius
        point = np.asarray(c.pos) + normal * (r + 0.5 * float(c.dist))
        o = int(names[k].split("_")[1])
        acc = per.setdefault(o, [np.zeros(2), np.zeros(2), 0.0])
        w = float(np.linalg.norm(force[:2]))
        acc[0] += w * point[:2]
        acc[1] += force[:2]
        acc[2] += w
    contacts = [(o, acc[0] / max(acc[2], 1e-300), acc[1]) for o, acc in sorted(per.items())]
    return d.qpos.copy(), d.site_xpos[sid][:2].copy(), contacts
