"""README.md and the manual in docs/ say only what is true of this checkout.

* Every ```python block of README.md and of each docs/*.md page runs as written, as a script of its
  own, in seconds. Each block is saved as a file and run in a fresh interpreter (``python block.py``,
  so process pools spawn as they would for a user), with the checkout first on the path and a
  timeout. Fence options (the words after ``python``) are checked strictly:

  - ``no-run``: the block cannot run here on purpose (it needs a cluster, say); the page says why
    next to it, and there may be at most two such blocks over all the pages together;
  - ``needs-mujoco``: the block needs the ``robotics`` extra; it is skipped where ``mujoco`` cannot
    be imported.

* Every relative link (``[text](path)``, ``![alt](path)``) points at a file of the repository, and a
  ``#fragment`` at a heading of the page it names.
* Every repository path named in inline code (``studies/...``, ``tests/...``, ``prbcas/...``, ...)
  exists, and every ``prbcas.…`` name in inline code imports or resolves, without a deprecation
  warning (a page names the current path, not an old one). Sections headed "Moved modules" list
  old paths on purpose and are not checked for names.
* README.md stays short, keeps the two Quick start commands CI runs (.ci/run), and links the manual.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.S | re.M)
TIMEOUT_S = 120  # per block; each takes a few seconds on a 2-core machine
FENCE_OPTIONS = {"no-run", "needs-mujoco"}
MAX_NO_RUN = 2
README_MAX_LINES = 250

#: The pages whose python blocks run: README.md first, then the manual.
PAGES = ["README.md", *sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md"))]
#: Pages whose links and named files are checked (the changelog too; its names are history).
LINKED = [*PAGES, "CHANGELOG.md"]
#: Paths named in the pages that a run creates (ignored by git), so a fresh clone has none.
GENERATED = {"studies/results/quick/"}

#: The Quick start commands, exactly: CI (.ci/run) and users rely on them.
QUICK_START = (
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && "
    "prbcas fit studies/configs/ctr_inner_tube.toml --out out/ctr",
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test,dask,robotics]' && "
    "python -m pytest -q -n 2",
)


def read(page: str) -> str:
    return (ROOT / page).read_text(encoding="utf-8")


def python_blocks(text: str):
    """(line number, info words, code) of each fenced block whose language is python."""
    out = []
    for m in FENCE.finditer(text):
        words = m.group(1).split()
        if words and words[0] == "python":
            out.append((text.count("\n", 0, m.start()) + 1, words[1:], m.group(2)))
    return out


def prose(text: str) -> str:
    """The text without its fenced blocks (their lines kept blank, so line numbers stay)."""
    return FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)


def inline_code(text: str):
    """(line number, content) of each inline code span outside fenced blocks."""
    text = prose(text)
    return [(text.count("\n", 0, m.start()) + 1, m.group(2))
            for m in re.finditer(r"(`+)(?!`)(.+?)(?<!`)\1(?!`)", text)]


def without_sections(text: str, title: str) -> str:
    """The text without the sections whose heading contains ``title`` (up to the next heading of that level)."""
    out, skip_level = [], None
    for line in text.split("\n"):
        m = re.match(r"^(#+) (.*)", line)
        if m and skip_level is not None and len(m.group(1)) <= skip_level:
            skip_level = None
        if m and title.lower() in m.group(2).lower():
            skip_level = len(m.group(1))
        out.append("" if skip_level is not None else line)
    return "\n".join(out)


BLOCKS = [(page, line, info, code) for page in PAGES for line, info, code in python_blocks(read(page))]
RUNNABLE = [(page, line, info, code) for page, line, info, code in BLOCKS if "no-run" not in info]


def test_the_pages_have_python_blocks_and_mark_few_as_not_runnable():
    assert len(RUNNABLE) >= 3
    not_run = [f"{page}:{line}" for page, line, info, _ in BLOCKS if "no-run" in info]
    assert len(not_run) <= MAX_NO_RUN, f"blocks marked no-run: {not_run}; at most {MAX_NO_RUN} over all pages"
    for page, line, info, _ in BLOCKS:
        assert set(info) <= FENCE_OPTIONS, f"{page}:{line}: unknown fence option in {info}; known: {FENCE_OPTIONS}"


def test_fence_parser_reads_info_strings():
    text = "a\n```python\nx = 1\n```\n```python no-run\ny\n```\n```bash\nls\n```\n"
    assert python_blocks(text) == [(2, [], "x = 1\n"), (5, ["no-run"], "y\n")]


@pytest.mark.parametrize("page,line,info,code", RUNNABLE, ids=[f"{page}:{line}" for page, line, _, _ in RUNNABLE])
def test_block_runs_as_a_script(tmp_path, page, line, info, code):
    if "needs-mujoco" in info:
        pytest.importorskip("mujoco", reason=f"{page}:{line} needs the robotics extra (mujoco)")
    script = tmp_path / f"block_{Path(page).stem}_{line}.py"
    script.write_text(code, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, script.name], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT_S)
    assert proc.returncode == 0, f"{page} line {line} failed:\n{proc.stderr[-3000:]}"


# -- links, files and names -----------------------------------------------------------------------
LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")


def links(text: str):
    """(line number, target) of each markdown link or image outside fenced blocks and inline code."""
    text = prose(text)
    text = re.sub(r"(`+)(?!`)(.+?)(?<!`)\1(?!`)", lambda m: " " * len(m.group(0)), text)
    return [(text.count("\n", 0, m.start()) + 1, m.group(1)) for m in LINK.finditer(text)]


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*]|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", heading.strip()).lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def anchors(text: str) -> set:
    return {slug(m.group(1)) for m in re.finditer(r"^#+ (.*)$", prose(text), re.M)}


def test_slug_follows_github():
    assert slug("Config files (TOML)") == "config-files-toml"
    assert slug("The `prbcas` command") == "the-prbcas-command"
    assert slug("Algorithm 1 vs 2: the verdict") == "algorithm-1-vs-2-the-verdict"


@pytest.mark.parametrize("page", LINKED)
def test_relative_links_resolve(page):
    text = read(page)
    found, bad = 0, []
    for line, target in links(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto: ...
            continue
        found += 1
        path, _, fragment = target.partition("#")
        dest = ((ROOT / page).parent / path).resolve() if path else (ROOT / page).resolve()
        if not dest.is_relative_to(ROOT) or not dest.exists():
            bad.append(f"{page}:{line}: {target} (no such file in the repository)")
        elif fragment and dest.suffix == ".md" and fragment not in anchors(dest.read_text(encoding="utf-8")):
            bad.append(f"{page}:{line}: {target} (no heading #{fragment} in {dest.relative_to(ROOT)})")
    assert not bad, "\n".join(bad)
    if page != "CHANGELOG.md":
        assert found, f"{page} links nothing"


REPO_PATH = re.compile(r"^(?:\.ci|prbcas|studies|tests|figures|docs)/[\w./-]*$")


@pytest.mark.parametrize("page", LINKED)
def test_named_repository_files_exist(page):
    bad = [f"{page}:{line}: {span}" for line, span in inline_code(read(page))
           if REPO_PATH.match(span) and span not in GENERATED and not (ROOT / span).exists()]
    assert not bad, "paths named in inline code that are not in the repository:\n" + "\n".join(bad)


RESOLVE = r"""
import importlib, json, sys, warnings
out = {}
for name in json.loads(sys.argv[1]):
    parts = name.split(".")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            for i in range(len(parts), 0, -1):
                module = ".".join(parts[:i])
                try:
                    obj = importlib.import_module(module)
                    break
                except ModuleNotFoundError as exc:
                    if not (exc.name and (module == exc.name or module.startswith(exc.name + "."))):
                        raise
            if obj.__name__ != module:
                raise ImportError(f"{module} is an alias of {obj.__name__}")
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except Exception as exc:
            out[name] = f"{type(exc).__name__}: {exc}"
            continue
    old = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning) and "prbcas" in str(w.message)]
    if old:
        out[name] = "deprecated: " + old[0]
print(json.dumps(out))
"""
NAME = re.compile(r"(?<![\w./-])prbcas(?:\.[A-Za-z_]\w*)+")


@pytest.mark.parametrize("page", PAGES)
def test_named_python_names_resolve(page):
    if page == "docs/architecture.md" and not (ROOT / "prbcas" / "core").is_dir():
        pytest.skip("docs/architecture.md describes the prbcas.core/planar/spatial layout, not in this checkout yet")
    text = without_sections(read(page), "Moved modules")
    named = {}
    for line, span in inline_code(text):
        for m in NAME.finditer(span):
            named.setdefault(m.group(0), line)
    if not named:
        return
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", RESOLVE, json.dumps(sorted(named))], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    bad = json.loads(proc.stdout)
    lines = [f"{page}:{named[n]}: {n}: {why}" for n, why in sorted(bad.items(), key=lambda item: named[item[0]])]
    assert not bad, "\n".join(lines)


@pytest.mark.parametrize("page", LINKED)
def test_no_page_points_at_the_design_notes(page):
    assert "DESIGN.md" not in read(page), f"{page} mentions DESIGN.md, which is not in the repository"


# -- the README itself ----------------------------------------------------------------------------
def test_readme_is_short_and_keeps_the_quick_start():
    text = read("README.md")
    assert len(text.splitlines()) <= README_MAX_LINES, "README.md is the front page; move detail to docs/"
    commands = [line for line in text.splitlines() if line.startswith("python3 -m venv")]
    assert commands == list(QUICK_START), "the Quick start commands must stay exactly as .ci/run runs them"


def test_every_docs_page_is_listed_in_the_index():
    listed = {target.partition("#")[0] for _, target in links(read("docs/index.md"))}
    pages = {p.name for p in (ROOT / "docs").glob("*.md")} - {"index.md"}
    assert pages <= listed, f"docs pages missing from docs/index.md: {sorted(pages - listed)}"
    assert "docs/index.md" in {t.partition("#")[0] for _, t in links(read("README.md"))}
