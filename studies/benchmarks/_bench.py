"""Shared helpers of the speed benchmarks: output folders, machine description, result files.

Benchmarks write ``<name>.json`` (all numbers) and ``<name>.md`` (the table printed to the
terminal) to ``studies/results/benchmarks/`` and their figures to ``figures/bench_<name>.png``;
with ``--quick`` to ``studies/results/quick/benchmarks/`` and ``studies/results/quick/figures/``, with
``--out DIR`` to ``DIR/results/benchmarks/`` and ``DIR/figures/`` (:func:`output_dirs`). Every file
is written atomically with the umask's mode (:mod:`studies._common`). They are not part of the test
suite.

Only the standard library, NumPy and CasADi are imported at import time: the benchmark workers of
``round_two.py`` import this module under the previous code's prbcas.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import casadi as ca
import numpy as np

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent.parent

#: The CTR inner tube's load set of Section V-B (Table IV/V): 11 × 31 × 20 = 6820 loads.
CTR_LOADS = dict(f=(0.0, 0.0075, 11), psi=(0.0, 2 * np.pi, 31), m=(0.0, 0.2, 20))


def output_dirs(args) -> tuple[Path, Path]:
    """(results folder, figures folder) of a benchmark run from its parsed ``--quick`` and ``--out``."""
    from studies import _common as C

    res, fig = C.output_dirs(args.quick, args.out)
    res = res / "benchmarks"
    res.mkdir(parents=True, exist_ok=True)
    return res, fig


def defaults(args, **options):
    """Fill the options of ``args`` left unset (None): ``name=(full run's value, --quick's value)``."""
    for key, (full, quick) in options.items():
        if getattr(args, key) is None:
            setattr(args, key, quick if args.quick else full)
    return args


def machine() -> dict:
    """What the numbers were measured on (the machine is shared: load average included)."""
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "load_average": load,
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
    }


def write(res_dir, name: str, data: dict, markdown: str) -> tuple[Path, Path]:
    """Write ``<name>.json`` (canonical JSON) and ``<name>.md`` to ``res_dir`` and print the Markdown."""
    from studies import _common as C

    paths = (C.write_json(Path(res_dir) / f"{name}.json", _plain_paths(data)),
             C.atomic_write_text(Path(res_dir) / f"{name}.md", markdown))
    print(markdown)
    return paths


def _plain_paths(value):
    """``value`` with every Path replaced by its text (the JSON writer takes numbers, text and containers)."""
    if isinstance(value, dict):
        return {k: _plain_paths(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_paths(v) for v in value]
    return str(value) if isinstance(value, Path) else value


def figure_path(fig_dir, name: str) -> Path:
    """Where the figure of benchmark ``name`` goes: ``fig_dir/bench_<name>.png``."""
    return Path(fig_dir) / f"bench_{name}.png"


def table(columns, rows) -> str:
    """A Markdown table; floats with 4 significant figures."""
    def cell(v):
        if isinstance(v, (float, np.floating)):
            return f"{v:.4g}"
        return str(v)

    out = ["| " + " | ".join(columns) + " |", "|" + "|".join([":---"] + ["---:"] * (len(columns) - 1)) + "|"]
    out += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out) + "\n"
