"""Fixtures of the hostile-input tests: nothing they run writes into the checkout."""

from __future__ import annotations

import os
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


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path, monkeypatch):
    """Each test runs with its ``tmp_path`` as working directory, so a file that the library, CasADi
    (``jit_tmp*.c``) or a command writes to the working directory lands there, not in the checkout."""
    monkeypatch.chdir(tmp_path)
