"""First use: the development tools the README names install from an extra; the CLI's first-use options."""

import tomllib

from paths import REPO


def test_the_dev_extra_installs_the_readme_development_tools():
    """README.md's Development section runs ``python -m pytest`` and ``ruff check .``: both from ``.[dev]``."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = project["optional-dependencies"]
    dev = extras["dev"]
    assert any(req.split(">")[0].split("=")[0].strip() == "ruff" for req in dev), dev
    assert "prbcas[test]" in dev  # pytest, scipy, hypothesis of the test extra
    assert "ruff check ." in (REPO / "README.md").read_text(encoding="utf-8")
