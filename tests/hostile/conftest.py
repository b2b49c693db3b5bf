"""Fixtures of the hostile-input tests: nothing they run writes into the checkout."""

from __future__ import annotations

import pytest
from hypothesis import configuration


@pytest.fixture(autouse=True)
def _work_in_tmp_path(tmp_path, monkeypatch):
    """Each test runs with its ``tmp_path`` as working directory, so a file that the library, CasADi
    (``jit_tmp*.c``) or a command writes to the working directory lands there, not in the checkout."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(autouse=True, scope="module")
def _hypothesis_storage_outside_the_checkout(tmp_path_factory):
    """Hypothesis keeps its caches (character map, source constants) in a temporary folder instead
    of ``./.hypothesis``; the previous folder is restored after each module."""
    previous = configuration.storage_directory(intent_to_write=False).home_directory
    configuration.set_hypothesis_home_dir(tmp_path_factory.mktemp("hypothesis"))
    yield
    configuration.set_hypothesis_home_dir(previous)
