"""Compare every study table (studies/results/**/*.csv) in the working tree with a git revision.

    python -m studies.compare_tables [REV]        # default REV: HEAD

For each CSV that exists in both, prints the largest difference over its numeric cells, measured
relative to the largest magnitude in the cell's column (so that a round-off-level cell, such as the
"equilibrium" consistency reading at 1e-12 %, is judged against the column it sits in), and the
number of text cells that differ. Used to check that a refactoring leaves every table unchanged.
"""

from __future__ import annotations

import csv
import io
import math
import subprocess
import sys

from studies import _common as C


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def compare(old: str, new: str) -> tuple[float, int, str | None]:
    """(largest column-relative difference, text cells that differ, note) between two CSV texts."""
    A, B = list(csv.reader(io.StringIO(old))), list(csv.reader(io.StringIO(new)))
    if len(A) != len(B):
        return math.inf, 0, f"row count {len(A)} -> {len(B)}"
    width = max((len(r) for r in A), default=0)
    scale = []
    for j in range(width):
        vals = [abs(v) for r in A[1:] if j < len(r) and (v := _number(r[j])) is not None and math.isfinite(v)]
        scale.append(max(vals, default=0.0))
    worst, text = 0.0, 0
    for ra, rb in zip(A, B):
        for j, (a, b) in enumerate(zip(ra, rb)):
            if a == b:
                continue
            x, y = _number(a), _number(b)
            if x is None or y is None:
                text += 1
            elif not (math.isnan(x) and math.isnan(y)):
                worst = max(worst, abs(x - y) / max(scale[j], 1e-300))
    return worst, text, None


def main(argv: list[str] | None = None) -> int:
    ap = C.parser(__doc__, __spec__, outputs=False)
    ap.add_argument("rev", nargs="?", default="HEAD", help="the git revision to compare with (default HEAD)")
    rev = ap.parse_args(argv).rev
    root = C.REPO
    files = subprocess.run(["git", "-C", str(root), "ls-files", "studies/results"], capture_output=True,
                           text=True, check=True).stdout.split()
    overall = (0.0, "")
    for name in sorted(f for f in files if f.endswith(".csv")):
        shown = subprocess.run(["git", "-C", str(root), "show", f"{rev}:{name}"], capture_output=True, text=True)
        path = root / name
        if shown.returncode != 0 or not path.exists():
            print(f"{name}: only on one side")
            continue
        worst, text, note = compare(shown.stdout, path.read_text())
        print(f"{name}: {note or f'largest difference {worst:.3g} of the column scale'}"
              + (f", {text} text cells differ" if text else ""))
        if worst > overall[0]:
            overall = (worst, name)
    print(f"largest over all tables: {overall[0]:.3g} ({overall[1] or '-'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
