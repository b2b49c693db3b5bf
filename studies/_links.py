"""Shared pieces of the chord-link extension (issue 18) in the case-study scripts.

Algorithm 2 with ``links="chord"`` (:func:`prbcas.fit_prb`) is not the paper's method: its numbers
are written in tables of their own, *beside* the paper's and the arc-link reproduction, never in
place of them. The models come from :func:`studies._common.fit_and_evaluate` with ``links="chord"``;
:func:`links_table` writes such a table; :func:`fig_e_x_links` draws e_x against DoF for arc links,
chord links and the paper, with room for further series (e.g. Algorithm 1's).
"""

from __future__ import annotations

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C
from studies import _tables as T

QUANTITIES = ("k1", "k2", *prbcas.planar.metrics.ERROR_KEYS)


def _paper(table_k, table_e, key, n):
    table = table_k if key in ("k1", "k2") else table_e
    row = table["rows"].get(key)
    return row[table["dofs"].index(n)] if row is not None and n in table["dofs"] else None


def _value(models, errors, key, n):
    if key in ("k1", "k2"):
        j = int(key[1]) - 1
        return float(models[n].stiffness[j]) / 1000.0 if models[n].dof > j else None  # N·m/rad, as the tables
    return float(errors[n][key])


def links_table(res_dir, stem: str, label: str, table_k: dict, table_e: dict, arc: tuple, chord: tuple,
                dofs, note: str = ""):
    """Write ``stem.csv``/``.md``: paper | arc links (paper's method) | chord links (extension) per DoF.

    ``arc`` and ``chord`` are (models, errors) pairs keyed by DoF. Stiffness in N·m/rad (the
    paper's unit), errors in percent (Eq. 16, :func:`prbcas.evaluate` defaults).
    """
    columns = ["quantity", "dof", "paper", "prbcas arc links (paper's method)", "prbcas chord links (extension)",
               "chord / arc"]
    rows = []
    for n in dofs:
        for key in QUANTITIES:
            a, c = _value(*arc, key, n), _value(*chord, key, n)
            if a is None:
                continue
            rows.append([key, n, _paper(table_k, table_e, key, n), a, c, c / a if a else None])
    units = "k1, k2 in N·m/rad (Table " + table_k["number"] + "); errors in % (Eq. 16, Table " + table_e["number"] + ")"
    notes = (f"{units}. Chord links (prbcas.fit_prb(..., links='chord')) are an extension, not the paper's "
             "method: link i is the unloaded chord between the joints' arc positions, the joints still come "
             "from Eq. (10) on the deformed shape and the stiffness is refitted by Eq. (14) with the chord-link "
             "Jacobian. Same loads and continuum solutions for both columns." + (" " + note if note else ""))
    return T.write_table(res_dir, stem, columns, rows, f"{label}: Algorithm 2 with arc links and with chord links",
                         notes)


def fig_e_x_links(dofs, paper, arc, chord, out_path, title: str, extra: dict | None = None,
                  paper_label: str = "paper"):
    """e_x (%) against DoF, log-log: arc links, chord links, the paper, and optional ``extra`` series.

    Parameters
    ----------
    dofs : sequence of int
    paper, arc, chord : sequence of float
        e_x per DoF (paper: None where the paper gives none).
    extra : dict, optional
        label → (dofs, e_x values), e.g. ``{"Algorithm 1": ([3, 4], [0.1, 0.05])}``, drawn as further
        marked lines.
    """
    fig, ax = plotting.figure(aspect=0.6)
    ax.loglog(dofs, arc, color=plotting.series_color(0), marker="o", label="Algorithm 2, arc links (prbcas)")
    ax.loglog(dofs, chord, color=plotting.series_color(1), marker="D", label="Algorithm 2, chord links (prbcas)")
    pd = [(d, p) for d, p in zip(dofs, paper) if p is not None]
    if pd:
        ax.loglog(*zip(*pd), color="0.25", marker="s", ls=":", mfc="none", markersize=8, label=paper_label)
    for i, (lab, (d, v)) in enumerate((extra or {}).items()):
        ax.loglog(d, v, color=plotting.series_color(2 + i), marker="^", ls="--", label=lab)
    plotting.label(ax, "PRB degrees of freedom n", None, "tip position error e_x", "% of S", title=title)
    ax.set_xticks(list(dofs))
    ax.set_xticklabels([str(d) for d in dofs])
    ax.minorticks_off()
    ax.legend(fontsize=8.5)
    C.save_figure(fig, out_path)


def ratio_summary(arc_errors: dict, chord_errors: dict, key: str = "e_x") -> dict:
    """DoF → arc/chord ratio of an error (how many times smaller chord links make it)."""
    return {n: float(arc_errors[n][key] / chord_errors[n][key]) if chord_errors[n][key] > 0 else float("inf")
            for n in arc_errors if n in chord_errors and np.isfinite(arc_errors[n][key])}
