"""Contact study: the V-A catheter pushed against a curved vessel wall, continuum against PRB chains.

Member: the V-A catheter (S = 50 mm, EI = 17.2 N·mm²), clamped at the origin along x. Vessel: a
lumen (``prbcas.Circle(center=(25, -10), radius=30, inside=True)``: the unloaded catheter lies inside
it, 3.1 mm from the wall at its base and tip) with a plaque, a round post of radius 1 mm at
(25, −1.5) (``prbcas.Point``) 0.5 mm below the unloaded catheter. Load: a lateral tip force fy = 0.01 … 0.5 N (12 loads,
quick 4) pushes the catheter up into the wall; past the first touch (fy ≈ 0.014 N) the tip is held
by the wall and slides along it, the member compressed by the wall's reaction; from fy ≈ 0.1 N the
compressed catheter bows down onto the plaque (a second contact, in the span).

* Continuum: ``prbcas.solve_beam(beam, [0, fy, 0], obstacles=[vessel])`` (:mod:`prbcas.planar.contact`):
  the contact arc and force found with the shape.
* PRB chains of 3, 5 and 10 DoF, fitted by Algorithm 2 on a polar load set covering the study's tip
  forces (|f| ≤ 0.5 N, all directions), solved against the same lumen by
  :func:`prbcas.planar.chain.contact.chain_contact_equilibrium` (links as segments).
* Base insertion: the catheter cut to inserted lengths S = 40 … 52 mm under fy = 0.02 N (continuum;
  the straight unloaded catheter leaves the vessel beyond S = 53.3 mm, which the contact solve refuses).

* Convex obstacles and MuJoCo: a flat wall y = 8 mm (``prbcas.Wall``, normal −y) and a post of radius
  1 mm at (25, 3) (its bottom 2 mm above the unloaded catheter) under the tip force (fy/2, fy), fy =
  0.02 … 0.2 N (4 loads, quick 2): the tip is held by the wall, the post pushes the span down. The
  continuum, the 10-DoF chain, and the chain's MJCF with the obstacles as geoms
  (:func:`prbcas.planar.contact_mjcf.mjcf_with_obstacles`, its defaults) settled in MuJoCo
  (:func:`~prbcas.planar.contact_mjcf.settle_contacts`; skipped with a notice without mujoco): contact
  points, forces and tips. A lumen is concave, so the vessel case has no MuJoCo counterpart.

Tables: ``contact_loads`` (per load and model: tip, contact arc and force), ``contact_errors`` (per
DoF: the largest tip error /S and contact force error /|f| over the loads), ``contact_insertion``,
``contact_convex`` (per load and model: tip, contact point and force per obstacle).
Figures ``contact_vessel.png``: shapes in the vessel, and the PRB errors against DoF;
``contact_convex.png``: the three models against the wall and the post.

Run ``python -m studies.contact [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np

import prbcas
from prbcas import plotting
from prbcas.planar.chain.contact import chain_contact_equilibrium
from studies import _common as C
from studies import _tables as T

NAME = "contact"
DOFS = (3, 5, 10)
VESSEL = dict(center=(25.0, -10.0), radius=30.0)
PLAQUE = dict(center=(25.0, -1.5), radius=1.0)


def vessel() -> prbcas.Circle:
    """The lumen of the module notes."""
    return prbcas.Circle(VESSEL["center"], VESSEL["radius"], inside=True)


def obstacles() -> list:
    """The vessel wall and the plaque."""
    return [vessel(), prbcas.Point(PLAQUE["center"], PLAQUE["radius"])]


def tip_forces(quick: bool) -> np.ndarray:
    """The lateral tip forces fy (N)."""
    return np.array([0.01, 0.05, 0.15, 0.5]) if quick else np.geomspace(0.01, 0.5, 12)


def fit_loads(quick: bool) -> prbcas.LoadSet:
    """The chains' fitting loads: tip forces up to 0.5 N in all directions."""
    n = (4, 9) if quick else (8, 25)
    return prbcas.LoadSet.polar(f=(0.0, 0.5, n[0]), psi=(0.0, 2 * np.pi, n[1]), m=(0.0, 0.0, 1))


def per_obstacle(contacts, o: int):
    """(force-weighted arc (mm), total force (2,)) of the contacts on obstacle ``o``, or (NaN, NaN·2)."""
    cs = [c for c in contacts if c.obstacle == o]
    if not cs:
        return np.nan, np.full(2, np.nan)
    mags = np.array([c.magnitude for c in cs])
    return float(np.average([c.s for c in cs], weights=mags + 1e-300)), sum(c.force for c in cs)


def _contact_row(label, fy, tip, contacts, ok):
    row = [label, fy, bool(ok), tip[0], tip[1], len(contacts)]
    for o in range(2):
        s, f = per_obstacle(contacts, o)
        row += [s, f[0], f[1]]
    return row


def chain_pose(model, sol) -> np.ndarray:
    """The chain's joint angles with its joints on the continuum shape ``sol`` (its chords' angles)."""
    s = np.concatenate([[0.0], np.cumsum(model.lengths)]) + model.base_length
    xy = sol.shape(np.minimum(s, sol.beam.length))[:, :2]
    absolute = np.arctan2(*np.diff(xy, axis=0).T[::-1])
    return np.diff(np.concatenate([[0.0], np.unwrap(absolute)]))


def solve_all(beam, F, models, progress):
    """Continuum and chain solutions per load, the loads in increasing order, each solve from the previous
    load's solution (the first chain from its joints on the continuum shape): both follow the load path.
    Returns (continuum list, {dof: chain list})."""
    obst = obstacles()
    cont, chains = [], {n: [] for n in models}
    for fy in C.progress_iter(F, progress, "contact loads", total=len(F)):
        prev = cont[-1] if cont and cont[-1].success else None
        cont.append(prbcas.solve_beam(beam, [0.0, float(fy), 0.0], obstacles=obst, guess=prev))
        for n, m in models.items():
            done = chains[n]
            start = done[-1].phi if done and done[-1].success else chain_pose(m, cont[-1]) if cont[-1].success else None
            chains[n].append(chain_contact_equilibrium(m, [0.0, float(fy), 0.0], obst, guess=start))
    return cont, chains


def errors(beam, cont, chains):
    """Per DoF: largest tip error /S and, per obstacle, contact force error /|f| and arc error /S over
    the loads where both touch it; ``missed``: loads where only one of them does."""
    S, out = beam.length, {}
    for n, eqs in chains.items():
        tip, force, arc, missed, both = [], [], [], 0, 0
        for c, e in zip(cont, eqs):
            if not (c.success and e.success):
                continue
            both += 1
            tip.append(np.linalg.norm(e.tip[:2] - c.tip[:2]) / S)
            for o in range(2):
                (s_c, f_c), (s_e, f_e) = per_obstacle(c.contacts, o), per_obstacle(e.contacts, o)
                if np.isnan(s_c) != np.isnan(s_e):
                    missed += 1
                elif not np.isnan(s_c):
                    force.append(np.linalg.norm(f_e - f_c) / np.linalg.norm(f_c))
                    arc.append(abs(s_e - s_c) / S)
        out[n] = {"tip": max(tip, default=np.nan), "force": max(force, default=np.nan),
                  "arc": max(arc, default=np.nan), "missed": missed, "n_compared": both}
    return out


def insertion(quick: bool, fy: float = 0.02):
    """The catheter inserted to lengths S against the vessel under fy: rows [S, ok, tip x, y, s_c, |f|]."""
    ref = prbcas.Beam.catheter()
    rows = []
    for S in ([40.0, 46.0, 52.0] if quick else np.arange(40.0, 52.0 + 1e-9, 1.5)):
        beam = prbcas.Beam(float(S), float(ref.EI(0.0)), 0.0, name=f"catheter, {S:g} mm inserted")
        sol = prbcas.solve_beam(beam, [0.0, fy, 0.0], obstacles=obstacles())
        c = sol.contacts[-1] if sol.contacts else None
        rows.append([float(S), bool(sol.success), *sol.tip[:2], c.s if c else np.nan, c.magnitude if c else 0.0])
    return rows


def figure(beam, F, cont, chains, models, err, fig_dir):
    fig, (ax, bx) = plotting.figure(1, 2, aspect=0.45)
    t = np.linspace(0, 2 * np.pi, 400)
    v = vessel()
    ax.plot(v.center[0] + v.radius * np.cos(t), v.center[1] + v.radius * np.sin(t), "-", color="0.5", lw=2,
            label="vessel wall (lumen)")
    pq = obstacles()[1]
    ax.add_patch(plotting_circle(pq.center, pq.radius))
    s = np.linspace(0, beam.length, 200)
    picks = [0, len(F) // 2, len(F) - 1]
    for j, q in enumerate(picks):
        col = plotting.series_color(j)
        xy = cont[q].shape(s)
        ax.plot(xy[:, 0], xy[:, 1], "-", color=col, lw=1.6, label=f"continuum, fy = {F[q]:.3g} N")
        for c in cont[q].contacts:
            ax.plot(*c.point, "o", color=col, ms=5)
            ax.arrow(*c.point, *(c.force * 20.0), color=col, width=0.15, length_includes_head=True)
        n_max = max(chains)
        jts = models[n_max].joints(chains[n_max][q].phi)
        ax.plot(jts[:, 0], jts[:, 1], "--", color=col, lw=1.0, marker=".", ms=4,
                label=f"{n_max}-DoF chain" if j == 0 else None)
    ax.set_aspect("equal")
    plotting.label(ax, "x", "mm", "y", "mm")
    ax.set_title("catheter in a vessel with a plaque\n(dots, arrows: contacts and forces, 20 mm/N)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    dofs = sorted(err)
    for key, lab, mk in (("tip", "tip position error / S", "o"), ("force", "contact force error / |f|", "s"),
                         ("arc", "contact arc error / S", "^")):
        vals = np.array([err[n][key] for n in dofs], dtype=float)
        bx.semilogy(dofs, np.where(vals > 0, vals, np.nan), marker=mk, label=lab)  # an exact 0 is not drawn
    bx.set_xticks(dofs)
    plotting.label(bx, "PRB degrees of freedom", None, "largest relative error over the loads", None)
    bx.set_title("PRB chains against the continuum (Algorithm 2 fits)", fontsize=9)
    bx.legend(fontsize=8)
    return C.save_figure(fig, fig_dir / "contact_vessel.png")


def plotting_circle(center, radius):
    """A filled grey disc (the plaque)."""
    from matplotlib.patches import Circle as Disc

    return Disc(tuple(center), radius, color="0.35", label="plaque (round post)")


CONVEX_WALL = dict(point=(0.0, 8.0), normal=(0.0, -1.0))
CONVEX_POST = dict(center=(25.0, 3.0), radius=1.0)


def convex_obstacles() -> list:
    """The wall and the post of the convex case (module notes)."""
    return [prbcas.Wall(CONVEX_WALL["point"], CONVEX_WALL["normal"]),
            prbcas.Point(CONVEX_POST["center"], CONVEX_POST["radius"])]


def convex_loads(quick: bool) -> np.ndarray:
    """The convex case's tip wrenches (fy/2, fy, 0) (N)."""
    fy = np.array([0.02, 0.2]) if quick else np.array([0.02, 0.05, 0.1, 0.2])
    return np.column_stack([fy / 2, fy, np.zeros_like(fy)])


def per_obstacle_point(contacts, o: int):
    """(force-weighted point (2,), total force (2,)) of the ``(obstacle, point, force)`` triples on ``o``."""
    cs = [(p, f) for k, p, f in contacts if k == o]
    if not cs:
        return np.full(2, np.nan), np.full(2, np.nan)
    w = np.array([np.linalg.norm(f) for _, f in cs]) + 1e-300
    return np.average([p for p, _ in cs], axis=0, weights=w), sum(f for _, f in cs)


def convex_case(beam, model, quick: bool, progress: bool):
    """The convex case: per load, {"continuum", "chain", "mujoco"}: (ok, tip (2,), [(o, point, force)], pose)
    (``mujoco`` None without mujoco); pose: the continuum's solution, the chain's joint angles."""
    try:
        import mujoco  # noqa: F401

        from prbcas.planar.contact_mjcf import mjcf_with_obstacles, settle_contacts
        xml = mjcf_with_obstacles(model, convex_obstacles())
    except ImportError:
        C.say(progress, "[contact] mujoco is not installed (the robotics extra): the MuJoCo comparison is skipped")
        xml = None
    obst, out, prev_c, prev_e = convex_obstacles(), [], None, None
    for w in convex_loads(quick):
        c = prbcas.solve_beam(beam, w, obstacles=obst, guess=prev_c)
        start = prev_e.phi if prev_e is not None else chain_pose(model, c) if c.success else None
        e = chain_contact_equilibrium(model, w, obst, guess=start)
        prev_c, prev_e = (c if c.success else prev_c), (e if e.success else prev_e)
        row = {"continuum": (c.success, c.tip[:2], [(k.obstacle, k.point, k.force) for k in c.contacts], c),
               "chain": (e.success, e.tip[:2], [(k.obstacle, k.point, k.force) for k in e.contacts], e.phi),
               "mujoco": None}
        if xml is not None:
            q, tip, cs = settle_contacts(xml, w)
            row["mujoco"] = (True, tip, cs, q)
        out.append(row)
    return out


def convex_tables(res, quick: bool, res_dir):
    """Write ``contact_convex``; return the largest differences (mm, relative force) chain − continuum and
    MuJoCo − chain over the loads."""
    rows, diff = [], {"chain_vs_continuum": [], "mujoco_vs_chain": []}
    for w, row in zip(convex_loads(quick), res):
        for name, r in row.items():
            if r is None:
                continue
            cells = [name, w[1], bool(r[0]), *r[1]]
            for o in range(2):
                pt, f = per_obstacle_point(r[2], o)
                cells += [*pt, *f]
            rows.append(cells)
        for key, (a, b) in (("chain_vs_continuum", ("chain", "continuum")), ("mujoco_vs_chain", ("mujoco", "chain"))):
            if row[a] is None or not (row[a][0] and row[b][0]):
                continue
            pts = [per_obstacle_point(row[a][2], o) + per_obstacle_point(row[b][2], o) for o in range(2)]
            diff[key].append([np.linalg.norm(row[a][1] - row[b][1]),
                              max(np.linalg.norm(p1 - p2) for p1, _, p2, _ in pts),
                              max(np.linalg.norm(f1 - f2) / np.linalg.norm(f2) for _, f1, _, f2 in pts)])
    head = ["model", "fy (N) (fx = fy/2)", "success", "tip x (mm)", "tip y (mm)", "wall: x (mm)", "wall: y (mm)",
            "wall: fx (N)", "wall: fy (N)", "post: x (mm)", "post: y (mm)", "post: fx (N)", "post: fy (N)"]
    T.write_table(res_dir, "contact_convex", head, rows,
                  "Contact: the catheter against a wall and a post: continuum, 10-DoF chain, MuJoCo (the chain's MJCF)")
    return {k: (dict(zip(["tip_mm", "point_mm", "force_rel"], np.max(v, axis=0).tolist())) if v else None)
            for k, v in diff.items()}


def convex_figure(beam, model, res, loads, fig_dir):
    fig, ax = plotting.figure(1, 1, aspect=0.5)
    wall, post = convex_obstacles()
    ax.axhline(wall.point[1], color="0.5", lw=2, label="wall")
    disc = plotting_circle(post.center, post.radius)
    disc.set_label("post")
    ax.add_patch(disc)
    s = np.linspace(0, beam.length, 200)
    for j, q in enumerate(sorted({0, len(res) - 1})):
        col, row = plotting.series_color(j), res[q]
        xy = row["continuum"][3].shape(s)
        ax.plot(xy[:, 0], xy[:, 1], "-", color=col, lw=1.6, label=f"continuum, fy = {loads[q][1]:.3g} N")
        jts = model.joints(row["chain"][3])
        ax.plot(jts[:, 0], jts[:, 1], "--", color=col, lw=1.0, marker=".", ms=4,
                label="10-DoF chain" if j == 0 else None)
        if row["mujoco"] is not None:
            jm = model.joints(row["mujoco"][3])
            ax.plot(jm[:, 0], jm[:, 1], "x", color=col, ms=5, label="MuJoCo (the chain's MJCF)" if j == 0 else None)
        for _, p, f in row["continuum"][2]:
            ax.arrow(*p, *(np.asarray(f) * 40.0), color=col, width=0.12, length_includes_head=True)
    ax.set_aspect("equal")
    ax.set_ylim(-1.5, 9.5)
    plotting.label(ax, "x", "mm", "y", "mm")
    ax.set_title("catheter against a wall and a post (arrows: contact forces, 40 mm/N)", fontsize=9)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(0.0, 0.62))
    return C.save_figure(fig, fig_dir / "contact_convex.png")


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run the contact study; write its tables and figure; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    beam, F = prbcas.Beam.catheter(), tip_forces(quick)
    C.say(progress, f"[contact] {len(F)} tip loads against a lumen; chains of {DOFS} DoF")
    with C.timed(timing, "fit"):
        sol = prbcas.solve_beams(beam, fit_loads(quick))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            models = {n: prbcas.fit_prb(beam, dof=n, solution=sol) for n in DOFS}
    with C.timed(timing, "contact solves"):
        cont, chains = solve_all(beam, F, models, progress)
    err = errors(beam, cont, chains)
    rows = [_contact_row("continuum", fy, c.tip, c.contacts, c.success) for fy, c in zip(F, cont)]
    for n, eqs in chains.items():
        rows += [_contact_row(f"{n}-DoF chain", fy, e.tip, e.contacts, e.success) for fy, e in zip(F, eqs)]
    head = ["model", "fy (N)", "success", "tip x (mm)", "tip y (mm)", "contacts", "wall: arc s (mm)",
            "wall: fx (N)", "wall: fy (N)", "plaque: arc s (mm)", "plaque: fx (N)", "plaque: fy (N)"]
    T.write_table(res_dir, "contact_loads", head, rows, "Contact: the catheter against a lumen, per tip load")
    T.write_table(res_dir, "contact_errors", ["DoF", "max tip error / S", "max contact force error / |f|",
                                              "max contact arc error / S", "contacts missed", "loads compared"],
                  [[n, e["tip"], e["force"], e["arc"], e["missed"], e["n_compared"]] for n, e in err.items()],
                  "Contact: PRB chains against the continuum (largest over the loads)")
    with C.timed(timing, "insertion"):
        ins = insertion(quick)
    T.write_table(res_dir, "contact_insertion", ["inserted S (mm)", "success", "tip x (mm)", "tip y (mm)",
                                                 "contact arc (mm)", "contact force (N)"], ins,
                  "Contact: base insertion into the vessel under fy = 0.02 N (continuum)")
    with C.timed(timing, "convex"):
        conv = convex_case(beam, models[max(DOFS)], quick, progress)
        convex_diff = convex_tables(conv, quick, res_dir)
    with C.timed(timing, "figure"):
        figure(beam, F, cont, chains, models, err, fig_dir)
        convex_figure(beam, models[max(DOFS)], conv, convex_loads(quick), fig_dir)
    summary = {"study": "contact", "quick": quick, "tip_forces_N": F.tolist(), "dofs": list(DOFS),
               "continuum_failed": int(sum(not c.success for c in cont)),
               "chain_failed": {n: int(sum(not e.success for e in eqs)) for n, eqs in chains.items()},
               "errors": {str(n): e for n, e in err.items()}, "insertion": ins, "timing_s": timing,
               "convex": convex_diff,
               "fit_warnings": [str(w.message) for w in caught]}
    C.write_json(res_dir / f"{NAME}.json", summary)
    C.say(progress, f"[contact] done in {sum(timing.values()):.1f} s; tip error "
                    + ", ".join(f"{n} DoF {e['tip']:.2e}" for n, e in err.items()))
    return summary


if __name__ == "__main__":
    sys.exit(C.run(main))
