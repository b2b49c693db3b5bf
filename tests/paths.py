"""Where the checkout's folders are, for tests that read its configs or run its studies."""

from pathlib import Path

#: The repository root (the folder holding pyproject.toml).
REPO = Path(__file__).resolve().parents[1]
#: The case studies (a package: ``python -m studies.NAME``).
STUDIES = REPO / "studies"
#: The paper's members as config files.
CONFIGS = STUDIES / "configs"
