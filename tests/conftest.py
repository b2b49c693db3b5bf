"""Shared test set-up: the helper modules of tests/ on the path, and nothing written into the checkout.

Every test runs with its own ``tmp_path`` as working directory: MuJoCo writes ``MUJOCO_LOG.TXT``
and CasADi's JIT writes ``jit_tmp*.c`` into the working directory, so a test started from the
checkout would otherwise leave files there. Tests name the checkout's folders by absolute paths
(``tests/paths.py``).
"""

import os
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import configuration

# Hypothesis caches what it learns (the source constants it scans right after collection, its
# character map) in ./.hypothesis by default, i.e. in the checkout: keep it in the temporary folder
# instead (one per user, kept between runs as a cache), unless HYPOTHESIS_STORAGE_DIRECTORY says where.
if not os.environ.get("HYPOTHESIS_STORAGE_DIRECTORY"):
    configuration.set_hypothesis_home_dir(
        Path(tempfile.gettempdir()) / f"prbcas-hypothesis-{getattr(os, 'getuid', lambda: 'user')()}")

# tests/references.py, spatial_references.py (SciPy-only reference solutions) and paths.py.
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path, monkeypatch):
    """Each test's working directory is its ``tmp_path`` (module notes)."""
    monkeypatch.chdir(tmp_path)


def pytest_report_header(config):
    """The rigid-robot engines the robotics tests ran against (or that they are missing)."""
    versions = []
    for module, label in (("mujoco", "mujoco"), ("pinocchio", "pin")):
        try:
            versions.append(f"{label} {__import__(module).__version__}")
        except ImportError:
            versions.append(f"{label} not installed (tests/io/test_robotics.py skips its tests)")
    return "robotics engines: " + ", ".join(versions)
