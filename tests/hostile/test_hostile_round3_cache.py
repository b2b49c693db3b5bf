"""The compiled-engine cache, round three (item 10): a FIFO in place of a cache file is refused, never
waited on; a library truncated with its checksum rewritten to match is refused by its own headers,
never handed to dlopen (where it killed the process with SIGBUS), and rebuilt.
"""

from __future__ import annotations

import hashlib
import os
import threading

import casadi as ca
import numpy as np
import pytest

from prbcas.planar import compiled

needs_cc = pytest.mark.skipif(compiled.compiler() is None, reason="needs a C compiler")


def _functions():
    x = ca.SX.sym("x", 2)
    return [ca.Function("prbcas_round3_probe", [x], [ca.cos(x) * 2])]


def _without_waiting(call, fifo):
    """``call()``'s result, asserting it returns within 20 s although ``fifo`` has no writer."""
    result = []
    thread = threading.Thread(target=lambda: result.append(call()), daemon=True)
    thread.start()
    thread.join(20)
    hung = thread.is_alive()
    if hung:  # unblock the reader (open for writing, then close: end of file), so the test ends
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        os.close(fd)
        thread.join(20)
    assert not hung, "the cache waited on a FIFO"
    return result[0]


@needs_cc
@pytest.mark.parametrize("cut", [1, 2], ids=["one byte", "half"])
def test_a_truncated_library_with_a_rewritten_checksum_is_refused_and_rebuilt(tmp_path, monkeypatch, capsys, cut):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "cache"))
    fns = _functions()
    lib, ready = compiled.compile_functions(fns, "round3_probe")
    assert ready
    size = lib.stat().st_size
    with open(lib, "r+b") as fh:
        fh.truncate(size - 1 if cut == 1 else size // 2)
    (lib.parent / (lib.name + ".sha256")).write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")
    assert not compiled.verified(lib)
    assert compiled.load_compiled({"f": fns[0]}, lib) is None  # never handed to dlopen
    assert "does not match its checksum" in capsys.readouterr().err
    again, ready = compiled.compile_functions(fns, "round3_probe")  # rebuilt
    assert ready and again == lib and lib.stat().st_size == size
    f = compiled.load_compiled({"f": fns[0]}, lib)["f"]
    np.testing.assert_allclose(np.asarray(f([0.4, -2.0])).ravel(), 2 * np.cos([0.4, -2.0]), rtol=1e-15)


@needs_cc
def test_a_fifo_in_place_of_the_checksum_is_refused_without_waiting(tmp_path, monkeypatch):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "cache"))
    lib, ready = compiled.compile_functions(_functions(), "round3_probe")
    assert ready
    checksum = lib.parent / (lib.name + ".sha256")
    checksum.unlink()
    os.mkfifo(checksum)
    assert _without_waiting(lambda: compiled.verified(lib), checksum) is False


@needs_cc
def test_a_fifo_in_place_of_the_library_is_refused_without_waiting(tmp_path, monkeypatch):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "cache"))
    lib, ready = compiled.compile_functions(_functions(), "round3_probe")
    assert ready
    lib.unlink()
    os.mkfifo(lib)
    assert _without_waiting(lambda: compiled.verified(lib), lib) is False


def test_a_fifo_in_place_of_the_recipe_file_is_ignored_without_waiting(tmp_path, monkeypatch):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    entry = tmp_path / "prbcas_engine_recipe_abc.txt"
    os.mkfifo(entry)
    assert _without_waiting(lambda: compiled.recipe_library("prbcas_engine", "abc"), entry) is None


def test_elf_headers_that_point_past_the_end_are_incomplete():
    """A hand-made 64-bit little-endian ELF header whose section table lies past the file's end."""
    header = bytearray(64)
    header[:6] = b"\x7fELF\x02\x01"
    header[0x28:0x30] = (4096).to_bytes(8, "little")  # e_shoff
    header[0x3A:0x3C] = (64).to_bytes(2, "little")  # e_shentsize
    header[0x3C:0x3E] = (3).to_bytes(2, "little")  # e_shnum
    assert not compiled.complete_shared_object(None, bytes(header))
    header[0x28:0x30] = (0).to_bytes(8, "little")
    header[0x3C:0x3E] = (0).to_bytes(2, "little")  # no sections, no segments: nothing lies outside
    assert compiled.complete_shared_object(None, bytes(header))
    assert not compiled.complete_shared_object(None, b"\x7fELF\x02")  # too short to hold a header
