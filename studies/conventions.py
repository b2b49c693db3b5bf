"""The conventions figure of the guide: where the clamp is, which way the tangent points, which way κ0
and m act, the frame of the wrench, and the rod's material frame d1, d2, d3.

Drawn from prbcas's own solutions, so the figure cannot disagree with the code: left, the planar CTR
inner tube (``Beam.ctr_inner_tube()``, κ0 = 1/27 1/mm > 0) unloaded and under a dead tip wrench
[fx, fy, m] = [0, 20 mN, 0.5 N·mm] (base frame; m > 0 counter-clockwise); right, the same member as a
``Rod`` with its material frames (d1, d2, d3) at the clamp and at the tip. Writes
``figures/conventions.png`` (``docs/guide.md#conventions``); ``--quick`` writes the same figure to the
quick folder.

Run ``python -m studies.conventions [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C

NAME = "conventions"
#: The tip wrench of the loaded planar shape: [fx (N), fy (N), m (N·mm)], base frame.
WRENCH = (0.0, 0.02, 0.5)


def _clamp(ax, size: float) -> None:
    """A hatched wall at x <= 0 around the origin: the clamp at s = 0."""
    ax.fill_between([-0.35 * size, 0.0], [-size, -size], [size, size], facecolor="0.85", edgecolor="0.3",
                    hatch="///", linewidth=0.8, zorder=1)
    ax.plot([0, 0], [-size, size], color="0.2", lw=1.5, zorder=2)


def _moment_arrow(ax, centre, radius: float, color: str, label: str) -> None:
    """A counter-clockwise arc with an arrow head: a positive moment m about +z."""
    a = np.linspace(np.deg2rad(-60), np.deg2rad(200), 60)
    x, y = centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)
    ax.plot(x, y, color=color, lw=1.6, label=label)
    ax.annotate("", xy=(x[-1], y[-1]), xytext=(x[-4], y[-4]),
                arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.6, "mutation_scale": 14})


def planar_panel(ax, beam) -> None:
    """The planar conventions on the CTR tube: clamp, tangent, θ, κ0 > 0, the tip wrench."""
    s = np.linspace(0.0, beam.length, 120)
    free = prbcas.solve_beam(beam, [0.0, 0.0, 0.0])
    loaded = prbcas.solve_beam(beam, list(WRENCH))
    p0, p1 = free.shape(s), loaded.shape(s)
    _clamp(ax, 4.0)
    ax.plot(p0[:, 0], p0[:, 1], color="0.45", lw=2, ls="--", label="unloaded, κ0 = 1/27 mm⁻¹ > 0 (curls toward +y)")
    ax.plot(p1[:, 0], p1[:, 1], color=plotting.series_color(0), lw=2.2,
            label=f"under [fx, fy, m] = [{WRENCH[0]:g} N, {WRENCH[1]:g} N, {WRENCH[2]:g} N·mm]")
    ax.annotate("", xy=(6.0, 0.0), xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 2, "mutation_scale": 16})
    ax.plot([], [], color="k", lw=2, label="tangent at s = 0: +x (θ(0) = 0)")
    k = 80  # θ(s) at one arc length, measured from +x counter-clockwise
    x, y, th = p1[k]
    ax.plot([x, x + 5], [y, y], color="0.3", lw=0.8, ls=":")
    a = np.linspace(0, th, 30)
    ax.plot(x + 3.5 * np.cos(a), y + 3.5 * np.sin(a), color="0.3", lw=1)
    ax.annotate("", xy=(x + 5 * np.cos(th), y + 5 * np.sin(th)), xytext=(x, y),
                arrowprops={"arrowstyle": "-|>", "color": "0.3", "lw": 1.2})
    ax.text(x + 4.2, y + 1.2, "θ(s)", fontsize=9, color="0.2")
    tip = p1[-1]
    fcol, mcol = plotting.series_color(1), plotting.series_color(2)
    scale = 5.0 / max(abs(WRENCH[1]), 1e-12)  # arrow length 5 mm for fy
    ax.annotate("", xy=(tip[0], tip[1] + WRENCH[1] * scale), xytext=(tip[0], tip[1]),
                arrowprops={"arrowstyle": "-|>", "color": fcol, "lw": 2, "mutation_scale": 16})
    ax.plot([], [], color=fcol, lw=2, label="tip force fy > 0: along +y of the base frame (dead load)")
    _moment_arrow(ax, tip[:2], 2.2, mcol, "tip moment m > 0: counter-clockwise (about +z)")
    ax.plot(0, 0, "ko", ms=5, zorder=5)
    ax.annotate("clamp, s = 0\n(origin)", (0, 0), xytext=(1.0, -5.0), fontsize=9)
    ax.annotate("tip, s = S", tip[:2], xytext=(tip[0] + 3.2, tip[1] + 0.6), fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlim(-2.5, 30)
    ax.set_ylim(-7, 27)
    plotting.label(ax, "x", "mm", "y", "mm", title="Planar member (Beam): base frame, signs")
    ax.legend(loc="upper left", fontsize=7.5, framealpha=0.95)


def spatial_panel(ax, beam) -> None:
    """The rod's material frames d1, d2, d3 at the clamp and the tip of the unloaded CTR tube."""
    rod = prbcas.spatial.Rod.from_beam(beam, GJ=float(beam.EI(0.0)) / 1.33)
    sol = prbcas.spatial.solve_rod(rod, np.zeros(6))
    s = np.linspace(0.0, rod.length, 100)
    p = sol.shape(s)
    ax.plot(p[:, 0], p[:, 1], p[:, 2], color="0.45", lw=2, ls="--", label="unloaded centreline (z = 0)")
    frames = sol.frames(np.array([0.0, rod.length]))
    colors = [plotting.series_color(i) for i in range(3)]
    names = ["d1 (= +y at s = 0; planar κ0 curls toward it)", "d2 (= +z at s = 0; planar bending axis)",
             "d3 (= +x at s = 0; the tangent)"]
    for where, R in zip((p[0], p[-1]), frames):
        for j in range(3):
            ax.quiver(*where, *(6.0 * R[:, j]), color=colors[j], lw=2, arrow_length_ratio=0.2)
            ax.text(*(where + 7.0 * R[:, j]), f"d{j + 1}", color=colors[j], fontsize=9, fontweight="bold")
    for j in range(3):  # legend entries (3D quivers have none)
        ax.plot([], [], color=colors[j], lw=2, label=names[j])
    ax.text(*(p[0] + [-2, -3, -2]), "clamp, s = 0", fontsize=8)
    ax.text(*(p[-1] + [-10, 1, -2]), "tip, s = S", fontsize=8)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_xlim(-2, 24)
    ax.set_ylim(-2, 24)
    ax.set_zlim(-8, 8)
    ax.set_zticks([-8, 0, 8])
    ax.set_box_aspect((26, 26, 16))
    ax.view_init(elev=38, azim=-78)
    ax.set_title("Spatial member (Rod): material frame R = [d1 d2 d3]", fontsize=10)
    ax.legend(loc="upper left", fontsize=7.5, framealpha=0.95)


def figure(out_path) -> None:
    """Draw both panels and write them to ``out_path``."""
    plt = plotting._pyplot()
    plotting.use_style()
    fig = plt.figure(figsize=(12.5, 5.6))
    planar_panel(fig.add_subplot(1, 2, 1), prbcas.Beam.ctr_inner_tube())
    spatial_panel(fig.add_subplot(1, 2, 2, projection="3d"), prbcas.Beam.ctr_inner_tube())
    fig.suptitle("prbcas conventions: mm, N, N·mm; clamp at the origin, tangent +x at s = 0, κ0 and m > 0 "
                 "counter-clockwise, wrenches in the base frame", fontsize=10)
    fig.tight_layout()
    C.save_figure(fig, out_path, dpi=130)


def main(quick: bool = False, progress: bool = True) -> int:
    """Write ``conventions.png`` to the figures folder (the same figure with ``quick``); return 0."""
    _, fig_dir = C.output_dirs(quick)
    path = fig_dir / f"{NAME}.png"
    figure(path)
    C.say(progress, f"[conventions] wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(C.run(main))
