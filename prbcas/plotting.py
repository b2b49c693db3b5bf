"""Figure helpers: one consistent style for the case-study figures and anyone else's.

Everything uses Matplotlib's non-interactive Agg backend (selected on first use unless another
backend is already active), so figures can be produced on headless machines and in CI. Sizes are
chosen to stay readable when a PNG is shown about 600 px wide (a README column): 6.4 in at 150 dpi
with 10-11 pt text.

Typical use::

    from prbcas import plotting
    fig, ax = plotting.figure()
    ax.plot(x, y, color=plotting.dof_color(3), label="3 DoF")
    plotting.label(ax, "x", "mm", "y", "mm")
    plotting.save(fig, "figures/example.png")

:func:`plot_model` draws a planar PRB model against its member's continuum shapes.
"""

from __future__ import annotations

import io
from pathlib import Path

from .io.files import atomic_write_bytes

#: Default figure width (in) and resolution (dpi): 6.4 in × 150 dpi = 960 px, shown at ~600 px.
WIDTH_IN = 6.4
DPI = 150

#: The style applied by :func:`use_style` (Matplotlib rcParams).
STYLE = {
    "font.size": 10.5,
    "axes.titlesize": 11,
    "axes.labelsize": 10.5,
    "legend.fontsize": 9,
    "xtick.labelsize": 9.5,
    "ytick.labelsize": 9.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.6,
    "lines.markersize": 4.5,
    "legend.frameon": True,
    "legend.framealpha": 0.9,
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "figure.dpi": DPI,
}

#: Colours for the continuum model and the PRB DoF (colour-blind-safe Okabe-Ito palette).
CONTINUUM_COLOR = "#000000"
_PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#999999"]
_DOF_ORDER = [3, 4, 10, 15, 20, 30, 5, 2]


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg", force=False)
        except Exception:  # pragma: no cover - an interactive session keeps its backend
            pass
    import matplotlib.pyplot as plt

    return plt


def use_style() -> None:
    """Apply :data:`STYLE` to Matplotlib's rcParams (idempotent)."""
    plt = _pyplot()
    plt.rcParams.update(STYLE)


def figure(nrows: int = 1, ncols: int = 1, width: float = WIDTH_IN, aspect: float = 0.62, **kwargs):
    """A styled figure and its axes (``plt.subplots``), ``width`` inches wide, height = aspect·width.

    Returns
    -------
    (matplotlib.figure.Figure, Axes or ndarray of Axes)
    """
    if nrows < 1 or ncols < 1:
        raise ValueError(f"nrows and ncols must be >= 1, got {nrows} and {ncols}")
    if not width > 0 or not aspect > 0:
        raise ValueError(f"width and aspect must be positive, got {width} and {aspect}")
    use_style()
    plt = _pyplot()
    kwargs.setdefault("constrained_layout", True)
    return plt.subplots(nrows, ncols, figsize=(width, width * aspect), **kwargs)


def dof_color(n: int) -> str:
    """A fixed colour per PRB DoF, so that 3 DoF looks the same in every figure."""
    try:
        i = _DOF_ORDER.index(int(n))
    except ValueError:
        i = int(n) % len(_PALETTE)
    return _PALETTE[i % len(_PALETTE)]


def series_color(i: int) -> str:
    """The i-th colour of the palette (for series that are not DoF)."""
    return _PALETTE[int(i) % len(_PALETTE)]


def label(ax, xname: str, xunit: str | None, yname: str, yunit: str | None, title: str | None = None) -> None:
    """Axis labels written as ``name (unit)``; a unit of None or "" prints the name alone."""
    ax.set_xlabel(f"{xname} ({xunit})" if xunit else xname)
    ax.set_ylabel(f"{yname} ({yunit})" if yunit else yname)
    if title:
        ax.set_title(title)


def save(fig, path) -> Path:
    """Write ``fig`` to ``path`` (PNG by extension) atomically, with the mode the user's umask gives a
    new file, and close it.

    The image is rendered in memory and written by :func:`prbcas.io.files.atomic_write_bytes`
    (a temporary file in the same directory, then a rename), so a reader never sees a half-written
    figure.
    """
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return atomic_write_bytes(path, buffer.getvalue())


def plot_model(model, beam=None, wrenches=None, ax=None, *, solution=None, max_loads: int | None = None,
               samples: int = 101):
    """Draw a planar PRB model's chain at its equilibria over its member's continuum shapes.

    For each tip wrench w^q: the continuum centreline (Eq. 2-3, black) and the chain's links at
    ``model.equilibrium(w^q)`` (K(φ − φ0) = J(φ)ᵀw, Eq. 7; the DoF's colour, joints marked), and the
    unloaded shapes dashed. With loads along the member (a LoadSet carrying point loads or a distributed
    force), the chain is drawn at its equilibrium under all the loads of w^q. Axes x, y in mm, equal
    scale, with a legend.

    Parameters
    ----------
    model : PRBModel
    beam : Beam, optional
        The member; needed unless ``solution`` is given.
    wrenches : array_like (N, 3) or LoadSet, optional
        Tip wrenches [fx, fy, m] (N, N, N·mm), or a LoadSet (with its loads along the member); solved
        with :func:`prbcas.solve_beams` unless ``solution`` (a :class:`prbcas.BatchSolution` of the member
        under them) is given.
    ax : matplotlib Axes, optional
        Where to draw; default a new :func:`figure`.
    max_loads : int, optional
        Draw at most this many loads (default: all): those of evenly spaced ranks in the continuum's
        tip angle, from the least turned to the most.
    samples : int
        Points along each continuum centreline.

    Returns
    -------
    matplotlib Axes
        Loads whose continuum solve or chain equilibrium failed are left out (the legend says how many).
    """
    import numpy as np

    from .planar import BatchSolution, Beam
    from .planar.chain import PRBModel
    from .planar.loads import LoadSet
    from .planar.solve import solve_beams

    if not isinstance(model, PRBModel):
        raise ValueError(f"plot_model draws a planar prbcas.PRBModel, got {type(model).__name__}")
    if solution is None:
        if not isinstance(beam, Beam) or wrenches is None:
            raise ValueError("plot_model needs the beam and the wrenches, or solution= (a BatchSolution)")
        solution = solve_beams(beam, wrenches if isinstance(wrenches, LoadSet) else LoadSet(wrenches))
    elif not isinstance(solution, BatchSolution):
        raise ValueError(f"solution must be a prbcas.BatchSolution, got {type(solution).__name__}")
    if ax is None:
        _, ax = figure(aspect=0.75)
    colour = dof_color(model.dof)
    s = np.linspace(0.0, solution.beam.length, int(samples))
    index = np.arange(len(solution))
    if max_loads is not None and len(index) > max_loads:  # the spread of tip angles, from the least to the most
        order = index[np.argsort(np.where(solution.success, solution.tips[:, 2], np.inf), kind="stable")]
        order = order[: int(np.sum(solution.success))] if np.any(solution.success) else order
        index = order[np.unique(np.linspace(0, len(order) - 1, int(max_loads)).round().astype(int))]
    loads = solution.loads  # with loads along the member, the chain's equilibrium is under all of them
    eq = model.equilibrium(np.atleast_2d(loads.wrenches[index]) if loads.along.is_empty else loads.subset(index))
    ok = np.asarray(solution.success)[index] & np.atleast_1d(eq.success)
    shapes = [("unloaded", solution.unloaded.shape(s), model.phi0, "--")]
    shapes += [(q, solution[int(q)].shape(s), np.atleast_2d(eq.phi)[i], "-")
               for i, q in enumerate(index) if ok[i]]
    for i, (_, xy, phi, style) in enumerate(shapes):
        joints = model.joints(np.asarray(phi))
        ax.plot(xy[:, 0], xy[:, 1], style, color=CONTINUUM_COLOR, lw=1.2,
                label="continuum" if i == 1 else ("continuum, unloaded" if i == 0 else None))
        ax.plot(joints[:, 0], joints[:, 1], style, color=colour, marker="o", ms=3.5, lw=1.4, alpha=0.85,
                label=f"{model.dof}-DoF PRB chain" if i == 1 else (f"{model.dof}-DoF PRB chain, unloaded"
                                                                   if i == 0 else None))
    left_out = int(len(ok) - ok.sum())
    ax.set_aspect("equal", adjustable="datalim")
    label(ax, "x", "mm", "y", "mm", title=f"{len(shapes) - 1} loads" + (f" ({left_out} failed, left out)"
                                                                       if left_out else ""))
    ax.legend(loc="best")
    return ax


def _copy_lines(src, dst) -> None:
    for line in src.get_lines():
        dst.plot(*line.get_data(), color=line.get_color(), linestyle=line.get_linestyle(),
                 linewidth=line.get_linewidth(), marker=line.get_marker(), markersize=line.get_markersize(),
                 markerfacecolor=line.get_markerfacecolor(), markeredgecolor=line.get_markeredgecolor(),
                 label=line.get_label())


def zoom_panel(ax, ax_zoom, center, half_width: float, connect: bool = True):
    """Show the square ±``half_width`` around ``center`` of ``ax`` magnified in another axes ``ax_zoom``.

    Every line of ``ax`` is re-drawn in ``ax_zoom`` (call it after plotting); the zoomed square is
    outlined on ``ax`` (with connector lines when ``connect``). Returns ``ax_zoom``.
    """
    if not half_width > 0:
        raise ValueError(f"half_width must be positive, got {half_width}")
    _copy_lines(ax, ax_zoom)
    cx, cy = center
    ax_zoom.set_xlim(cx - half_width, cx + half_width)
    ax_zoom.set_ylim(cy - half_width, cy + half_width)
    ax_zoom.set_aspect("equal", adjustable="box")
    rect = (cx - half_width, cy - half_width, 2 * half_width, 2 * half_width)
    ax.indicate_inset(rect, inset_ax=ax_zoom if connect else None, edgecolor="0.35")
    return ax_zoom


def zoom_inset(ax, center, half_width: float, bounds=(0.58, 0.05, 0.4, 0.4), label_text: str | None = None):
    """A magnified inset of ``ax`` around ``center`` (x, y) spanning ±``half_width`` data units.

    The inset re-draws every line of ``ax`` (so call it after plotting), keeps equal aspect, and
    marks the zoomed region on the parent axes.

    Returns
    -------
    matplotlib.axes.Axes
        The inset axes.
    """
    if not half_width > 0:
        raise ValueError(f"half_width must be positive, got {half_width}")
    ins = ax.inset_axes(bounds)
    _copy_lines(ax, ins)
    cx, cy = center
    ins.set_xlim(cx - half_width, cx + half_width)
    ins.set_ylim(cy - half_width, cy + half_width)
    ins.set_aspect("equal", adjustable="box")
    ins.tick_params(labelsize=7)
    ins.grid(True, alpha=0.3)
    for side in ("top", "right"):
        ins.spines[side].set_visible(True)
    if label_text:
        ins.set_title(label_text, fontsize=8)
    ax.indicate_inset_zoom(ins, edgecolor="0.4")
    return ins
