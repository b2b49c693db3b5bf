"""The tables of the case studies: CSV (full precision) and Markdown, and the side-by-side comparison
with the paper (paper / prbcas / relative difference) cell by cell.

Relative differences are (prbcas − paper)/|paper| in percent. A stiffness cell is flagged when it
differs by more than :data:`STIFFNESS_FLAG` percent, an error cell by more than :data:`ERROR_FLAG`.
Every file is written by :func:`studies._common.atomic_write_text` (atomic, umask mode).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from studies import _common as C
from studies.paper_values import decimals, joint_range

#: Flag thresholds (percent) of the report.
STIFFNESS_FLAG = 2.0
ERROR_FLAG = 25.0


# -- tables -----------------------------------------------------------------------------------------
def fmt(value, digits: int = 4) -> str:
    """A number for a Markdown table: ``digits`` significant figures, '—' for None/NaN."""
    if value is None:
        return "—"
    if isinstance(value, str):
        return value
    v = float(value)
    if not math.isfinite(v):
        return "—" if math.isnan(v) else ("∞" if v > 0 else "−∞")
    if v == 0:
        return "0"
    return f"{v:.{digits}g}" if abs(v) < 1e5 and abs(v) >= 1e-4 else f"{v:.{digits - 1}e}"


def markdown_table(columns, rows) -> str:
    """A GitHub Markdown table (first column left-aligned, the others right-aligned)."""
    def cell(v):
        return (v if isinstance(v, str) else fmt(v)).replace("|", "\\|")

    head = "| " + " | ".join(cell(str(c)) for c in columns) + " |"
    sep = "|" + "|".join([":---"] + ["---:"] * (len(columns) - 1)) + "|"
    body = ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def write_table(results_dir, stem: str, columns, rows, title: str, notes: str | None = None,
                md_columns=None, md_rows=None, left_out: dict | None = None) -> tuple[Path, Path]:
    """Write ``stem.csv`` (full precision) and ``stem.md`` (title, table, notes) atomically.

    ``md_columns``/``md_rows`` give a different (e.g. wide, formatted) layout for the Markdown file;
    by default it shows the CSV's rows. ``left_out`` (a :func:`prbcas.evaluate` result, or a dict
    with its ``n_loads``, ``n_failed_continuum``, ``n_failed_equilibrium``) adds the line saying how
    many loads the table's means leave out; a table of error means must pass it.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow(["" if v is None else (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for v in r])
    csv_path = C.atomic_write_text(Path(results_dir) / f"{stem}.csv", buf.getvalue())
    md = f"### {title}\n\n" + markdown_table(md_columns or columns, md_rows if md_rows is not None else rows)
    if left_out is not None:
        c = _left_out_counts(left_out)
        md += (f"\nLoads left out of the means: {c['n_failed_continuum']} continuum failures + "
               f"{c['n_failed_equilibrium']} chain-equilibrium failures, of {c['n_loads']} loads.\n")
    if notes:
        md += "\n" + notes.strip() + "\n"
    md_path = C.atomic_write_text(Path(results_dir) / f"{stem}.md", md)
    return csv_path, md_path


# -- side-by-side comparisons ----------------------------------------------------------------------
def rel_diff(ours, paper) -> float:
    """(ours − paper)/|paper| in percent; NaN when either is missing or the paper's value is 0."""
    if ours is None or paper is None or paper == 0 or not np.isfinite(ours):
        return float("nan")
    return 100.0 * (float(ours) - float(paper)) / abs(float(paper))


def rounding_interval(paper_value: float) -> tuple[float, float]:
    """The interval of true values that print as ``paper_value`` (half a unit of its last decimal)."""
    h = 0.5 * 10.0 ** (-decimals(paper_value))
    return paper_value - h, paper_value + h


def stiffness_cells(table: dict, models: dict) -> list[dict]:
    """Cell-by-cell comparison of a stiffness table with fitted models.

    Parameters
    ----------
    table : dict
        A stiffness table of :mod:`studies.paper_values` (N·m/rad).
    models : dict
        DoF → PRBModel (stiffness in N·mm/rad).

    Returns
    -------
    list of dict
        One per printed cell: ``row, dof, paper, prbcas`` (N·m/rad; the mean over the joints of a
        range row), ``spread`` (max relative deviation within a range row, percent), ``rel_diff``
        (percent), ``within_rounding`` (prbcas rounds to the printed value).
    """
    cells = []
    for label, values in table["rows"].items():
        a, b = joint_range(label)
        for dof, pv in zip(table["dofs"], values):
            if pv is None or dof not in models:
                continue
            k = models[dof].stiffness[a - 1:min(b, dof)] / 1000.0
            ours = float(k.mean())
            spread = float(100 * np.abs(k - ours).max() / ours) if k.size > 1 else 0.0
            lo, hi = rounding_interval(pv)
            cells.append({"row": label, "dof": dof, "paper": pv, "prbcas": ours, "spread": spread,
                          "rel_diff": rel_diff(ours, pv), "within_rounding": bool(lo <= ours <= hi)})
    return cells


def error_cells(table: dict, errors: dict) -> list[dict]:
    """Cell-by-cell comparison of an error table with ``errors``: DoF → :func:`prbcas.evaluate` dict."""
    cells = []
    for label, values in table["rows"].items():
        for dof, pv in zip(table["dofs"], values):
            if pv is None or dof not in errors:
                continue
            ours = float(errors[dof][label])
            cells.append({"row": label, "dof": dof, "paper": pv, "prbcas": ours, "rel_diff": rel_diff(ours, pv),
                          **_left_out_counts(errors[dof])})
    return cells


#: Counts of the loads an error mean leaves out, as :func:`prbcas.evaluate` reports them.
LEFT_OUT_KEYS = ("n_loads", "n_failed_continuum", "n_failed_equilibrium")


def _left_out_counts(errors: dict) -> dict:
    """The load counts of one :func:`prbcas.evaluate` result (missing counts are None)."""
    return {k: (int(errors[k]) if errors.get(k) is not None else None) for k in LEFT_OUT_KEYS}


def combined_left_out(results) -> dict:
    """The load counts of several :func:`prbcas.evaluate` results summed (for a table whose rows come
    from several models): continuum and chain-equilibrium failures, and the loads evaluated."""
    counts = [_left_out_counts(e) for e in results]
    return {k: sum(c[k] or 0 for c in counts) for k in LEFT_OUT_KEYS}


def left_out_row(cells: list[dict], dofs) -> list[str]:
    """A Markdown row "left out (continuum + chain equilibrium) of N loads" per DoF: "a + b of N"."""
    line = ["loads left out (continuum + chain equilibrium)"]
    for d in dofs:
        c = next((c for c in cells if c["dof"] == d and c.get("n_loads") is not None), None)
        line.append("N/A" if c is None
                    else f"{c['n_failed_continuum']} + {c['n_failed_equilibrium']} of {c['n_loads']}")
    return line


def write_comparison(results_dir, stem: str, table: dict, cells: list[dict], kind: str,
                     notes: str | None = None) -> tuple[Path, Path]:
    """Write a side-by-side table: CSV in long form, Markdown wide (rows × DoF, "paper / prbcas (Δ)").

    ``kind`` is ``"stiffness"`` or ``"error"`` (sets the flag threshold: cells beyond it are bold).
    """
    if kind not in ("stiffness", "error"):
        raise ValueError(f"kind must be 'stiffness' or 'error', got {kind!r}")
    limit = STIFFNESS_FLAG if kind == "stiffness" else ERROR_FLAG
    keys = ["row", "dof", "paper", "prbcas", "rel_diff"]
    if kind == "stiffness":
        keys += ["spread", "within_rounding"]
    columns = ["quantity", "dof", f"paper ({table['unit']})", f"prbcas ({table['unit']})", "rel_diff (%)"]
    if kind == "stiffness":
        columns += ["spread_in_range (%)", "within_paper_rounding"]
    if kind == "error":  # every error table counts what its means leave out
        keys += list(LEFT_OUT_KEYS)
        columns += ["n_loads", "n_left_out_continuum", "n_left_out_equilibrium"]
    rows = [[c.get(k) for k in keys] for c in cells]
    dofs = [d for d in table["dofs"] if any(c["dof"] == d for c in cells)]
    md_cols = [f"{'stiffness' if kind == 'stiffness' else 'error'} ({table['unit']})"] + [f"n = {d}" for d in dofs]
    md_rows = []
    for label in table["rows"]:
        line = [label]
        for d in dofs:
            c = next((c for c in cells if c["row"] == label and c["dof"] == d), None)
            if c is None:
                line.append("N/A")
                continue
            txt = f"{fmt(c['paper'])} / {fmt(c['prbcas'])} ({c['rel_diff']:+.1f}%)"
            if np.isfinite(c["rel_diff"]) and abs(c["rel_diff"]) > limit:
                txt = f"**{txt}**"
            line.append(txt)
        md_rows.append(line)
    if kind == "error":
        md_rows.append(left_out_row(cells, dofs))
    title = f"Table {table['number']}: {table['title']} — paper / prbcas (relative difference)"
    base = (f"Cells: paper / prbcas (relative difference); bold where |difference| > {limit:g}%."
            + (" Range rows (k5-10, ...) compare the mean of prbcas's joints in the range."
               if kind == "stiffness" else
               " The last row counts the loads left out of the means: continuum solves that failed + chain"
               " equilibria that failed, of all loads (prbcas.evaluate's n_failed_continuum, n_failed_equilibrium)."))
    notes = base + ("\n\n" + notes.strip() if notes else "")
    return write_table(results_dir, stem, columns, rows, title, notes, md_columns=md_cols, md_rows=md_rows)


def write_comparisons(results_dir, stems, tables, models: dict, errors: dict, note: str,
                      error_note: str | None = None) -> tuple[list[dict], list[dict]]:
    """A stiffness table and its error table side by side with the paper's (:func:`write_comparison`).

    Parameters
    ----------
    stems : (str, str)
        File stems of the stiffness and the error table.
    tables : (dict, dict)
        The paper's stiffness and error tables (:mod:`studies.paper_values`).
    models, errors : dict
        DoF → PRBModel and DoF → :func:`prbcas.evaluate` result.
    note, error_note : str
        Notes of the stiffness table and of the error table (default: ``note``).

    Returns
    -------
    (stiffness cells, error cells)
    """
    k_cells, e_cells = stiffness_cells(tables[0], models), error_cells(tables[1], errors)
    write_comparison(results_dir, stems[0], tables[0], k_cells, "stiffness", note)
    write_comparison(results_dir, stems[1], tables[1], e_cells, "error", note if error_note is None else error_note)
    return k_cells, e_cells


def worst(cells: list[dict]) -> dict:
    """The cell with the largest |relative difference|."""
    good = [c for c in cells if np.isfinite(c["rel_diff"])]
    return max(good, key=lambda c: abs(c["rel_diff"])) if good else {}




def implied_scale(k_cells, skip_rows=()) -> dict:
    """The factor c by which prbcas's stiffness must be scaled so that every printed cell rounds right.

    Each cell gives the interval [lo, hi]/k_prbcas of factors under which c·k_prbcas prints as the
    paper's value; the intersection over cells (rows in ``skip_rows`` left out) is the set of factors
    consistent with the whole table. For a linear-elastic member at fixed normalised loads k ∝ EI,
    so c·EI is the flexural rigidity the table implies (checked by re-solving with it).

    Returns
    -------
    dict
        ``interval`` (lo, hi), ``consistent`` (lo <= hi), ``per_cell`` list of paper/prbcas ratios,
        ``estimate`` (interval midpoint, or the median ratio when the interval is empty).
    """
    lo, hi, ratios = 0.0, np.inf, []
    for c in k_cells:
        if c["row"] in skip_rows:
            continue
        a, b = rounding_interval(c["paper"])
        lo, hi = max(lo, a / c["prbcas"]), min(hi, b / c["prbcas"])
        ratios.append(c["paper"] / c["prbcas"])
    ok = lo <= hi
    return {"interval": (lo, hi), "consistent": bool(ok), "per_cell": ratios,
            "estimate": 0.5 * (lo + hi) if ok else float(np.median(ratios))}
