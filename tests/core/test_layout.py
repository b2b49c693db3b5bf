"""The package layout's rules (docs/architecture.md), checked on the source.

* imports form no cycle between modules, and no private name (``_name``) is imported across modules;
* ``prbcas.core`` imports no member kind and nothing above it; ``prbcas.planar`` does not import
  ``prbcas.spatial``; neither kind imports the layers above it (estimation, io, cli);
* no module is longer than 400 lines;
* every module imports without a DeprecationWarning (nothing inside the package uses an old path);
* the table of moved modules in docs/architecture.md is :data:`prbcas.moved.MOVED`.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "prbcas"
MAX_LINES = 400


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(name: str, path: Path, top_level: bool = False) -> list[tuple[str, list[str]]]:
    """(imported module, names) of the import statements in the module, absolute: every one, or with
    ``top_level`` those run when the module is imported (not those inside functions, which load
    their module only when called)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    nodes = tree.body if top_level else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import):
            out += [(alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, [alias.name for alias in node.names]))
    return out


def resolve(target: str, names: list[str], known: dict) -> list[str]:
    """The package modules an import statement loads (``from pkg import mod`` counts as pkg.mod)."""
    hits = [f"{target}.{n}" for n in names if f"{target}.{n}" in known]
    if target in known and len(hits) < max(1, len(names)):
        hits.append(target)
    return hits


def graph(top_level: bool = False) -> dict:
    known = modules()
    edges = {}
    for name, path in known.items():
        deps = set()
        for target, names in imports_of(name, path, top_level):
            if target.startswith("prbcas"):
                deps.update(resolve(target, names, known))
        deps.discard(name)
        edges[name] = deps
    return edges


def test_no_import_cycles():
    """No cycle among the imports run at import time (a function may import its module lazily)."""
    edges = graph(top_level=True)
    # a package's __init__ importing its own submodules is not a cycle of the layout
    edges = {m: {d for d in ds if not m.startswith(d + ".") and not d.startswith(m + ".")} for m, ds in edges.items()}
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []
    counter = [0]

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10000))  # restored below: other tests rely on the default depth
    try:
        for v in edges:
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    assert not cycles, f"import cycles: {cycles}"


def test_no_private_names_imported_across_modules():
    bad = []
    for name, path in modules().items():
        for target, names in imports_of(name, path):
            if target.startswith("prbcas"):
                bad += [f"{name}: from {target} import {n}" for n in names
                        if n.startswith("_") and not n.startswith("__")]
    assert not bad, bad


@pytest.mark.parametrize("layer,forbidden", [
    ("prbcas.core", ("prbcas.planar", "prbcas.spatial", "prbcas.estimation", "prbcas.io", "prbcas.cli")),
    ("prbcas.planar", ("prbcas.spatial", "prbcas.estimation", "prbcas.cli")),
    ("prbcas.spatial", ("prbcas.estimation", "prbcas.cli")),
])
def test_imports_flow_one_way(layer, forbidden):
    edges = graph()
    bad = [f"{m} imports {d}" for m, ds in edges.items() if m == layer or m.startswith(layer + ".")
           for d in ds if any(d == f or d.startswith(f + ".") for f in forbidden)]
    assert not bad, bad


def test_no_module_over_400_lines():
    long = {name: n for name, path in modules().items()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_every_module_imports_without_a_deprecation_warning():
    names = [n for n in modules() if n != "prbcas.moved" and not n.endswith("__main__")]
    code = ("import importlib, warnings\nwarnings.simplefilter('error', DeprecationWarning)\n"
            f"for name in {names!r}:\n    importlib.import_module(name)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_architecture_page_lists_every_moved_module():
    from prbcas.moved import MOVED

    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    table = text.split("## Moved modules", 1)[1]
    rows = {}
    for line in table.splitlines():
        cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0].startswith("prbcas."):
            rows[cells[0]] = cells[1]
    assert rows == MOVED
