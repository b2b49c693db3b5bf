"""The compiled-engine cache (issue 15, cause 2): a truncated library is rebuilt, never loaded; a
recipe entry naming another file is ignored; an unusable cache falls back to CasADi's virtual
machine with one notice.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hostile_support import SMALL_CONFIG, _cli, _write_config

from prbcas.planar import compiled as compiled_cache


# -- cause 2: the compiled-engine cache ---------------------------------------------------------------
def _tiny_functions():
    x = ca.SX.sym("x", 2)
    return [ca.Function("prbcas_hostile_probe", [x], [ca.sin(x) * 3])]


@pytest.mark.skipif(compiled_cache.compiler() is None, reason="needs a C compiler")
def test_a_truncated_cached_library_is_rebuilt_never_loaded(tmp_path, monkeypatch, capsys):
    """Issue: `truncate -s 150000` of the cached engine, then PRBCAS_COMPILE=1 → bus error (exit 135)."""
    from prbcas.planar import compiled

    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "cache"))
    fns = _tiny_functions()
    lib, ready = compiled.compile_functions(fns, "hostile_probe")
    assert ready and compiled.verified(lib)
    with open(lib, "r+b") as fh:
        fh.truncate(lib.stat().st_size // 2)
    assert not compiled.verified(lib)
    assert compiled.load_compiled({"f": fns[0]}, lib) is None  # refused: never handed to dlopen
    assert "does not match its checksum" in capsys.readouterr().err
    lib2, ready = compiled.compile_functions(fns, "hostile_probe", build=False)
    assert lib2 == lib and not ready  # not rebuilt unless asked, and not trusted
    lib3, ready = compiled.compile_functions(fns, "hostile_probe")  # rebuilt
    assert ready and lib3 == lib
    loaded = compiled.load_compiled({"f": fns[0]}, lib3)
    np.testing.assert_allclose(np.asarray(loaded["f"]([0.3, -1.0])).ravel(), 3 * np.sin([0.3, -1.0]), rtol=1e-15)
    # variant: a garbage (or huge) checksum file is not a match either
    (lib.parent / (lib.name + ".sha256")).write_bytes(b"0" * 10_000)
    assert not compiled.verified(lib)


def test_a_recipe_entry_naming_another_file_is_ignored(tmp_path, monkeypatch):
    """A recipe entry is trusted only to name a verified engine library in the cache folder itself."""
    from prbcas.planar import compiled

    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    (tmp_path / "secret.so").write_bytes(b"x")
    for text in ("../secret.so", "/etc/passwd", "prbcas_engine_missing.so", "secret.so", "\xff\xfe"):
        (tmp_path / "prbcas_engine_recipe_abc.txt").write_text(text, encoding="latin-1")
        assert compiled.recipe_library("prbcas_engine", "abc") is None, text
    assert compiled.recipe_library("prbcas_engine", "nothing-recorded") is None


@pytest.mark.parametrize("where", ["cache dir is a file", "no home directory"])
def test_an_unusable_cache_falls_back_to_the_vm_with_one_notice(tmp_path, monkeypatch, capsys, where):
    """Issue: PRBCAS_CACHE_DIR set to a file, or HOME=/proc/self/nohome → FileExistsError/FileNotFoundError."""
    from prbcas.planar import compiled

    if where == "cache dir is a file":
        (tmp_path / "afile").write_text("x")
        monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "afile"))
    else:
        monkeypatch.delenv("PRBCAS_CACHE_DIR", raising=False)
        monkeypatch.setenv("HOME", "/proc/self/nohome")
    if compiled.compiler() is not None:
        path, ready = compiled.compile_functions(_tiny_functions(), "hostile_probe")
        assert path is None and not ready
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "using CasADi's virtual machine instead" in err[0]
    # through the command, compiled engine forced on: the fit runs on the VM and says so once
    monkeypatch.setenv("PRBCAS_COMPILE", "1")
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, out, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 0 and "prb_n3.json" in out
    assert len(err) <= 1 and all("virtual machine" in line for line in err), err
