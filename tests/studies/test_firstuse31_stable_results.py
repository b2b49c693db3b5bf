"""A rerun leaves a committed result alone when its numbers differ only below the methods' accuracy,
and no result file holds a timing (issue 31, first use 1).

The writers are studies._common.atomic_write_text / write_json and studies._tables.write_table; the
reference is the previous file's bytes.
"""

from __future__ import annotations

import json

import pytest

from studies import _common as C
from studies import _tables as T
from tests.paths import STUDIES

#: The values of the issue: the same result in the last bits (6.5e-15 relative).
OLD, NEW = 0.020378087490474345, 0.020378087490474213


def test_json_written_twice_with_last_bit_changes_is_byte_identical():
    path = C.write_json("r.json", {"e": OLD, "n": 3, "rows": [[OLD, 1.5]]})
    before = path.read_bytes()
    C.write_json(path, {"e": NEW, "n": 3, "rows": [[NEW, 1.5]]})
    assert path.read_bytes() == before


def test_table_written_twice_with_last_bit_changes_is_byte_identical(tmp_path):
    csv, md = T.write_table(tmp_path, "t", ["a", "b"], [[OLD, 2]], "title")
    before = csv.read_bytes(), md.read_bytes()
    T.write_table(tmp_path, "t", ["a", "b"], [[NEW, 2]], "title")
    assert (csv.read_bytes(), md.read_bytes()) == before


@pytest.mark.parametrize("second", [
    {"e": OLD * (1 + 1e-6), "n": 3},   # a real change, above RESULT_RTOL
    {"e": OLD, "n": 4},                # a count: integers compare exactly
    {"e": OLD, "n": 3, "extra": 1},    # a new key
])
def test_a_real_change_is_written(second):
    path = C.write_json("r.json", {"e": OLD, "n": 3})
    C.write_json(path, second)
    assert json.loads(path.read_text()) == second


def test_the_tolerance_is_the_documented_one():
    assert C.same_result("x 1.0", f"x {1.0 + 0.9 * C.RESULT_RTOL!r}")
    assert not C.same_result("x 1.0", f"x {1.0 + 2 * C.RESULT_RTOL!r}")
    assert C.same_result("r 0.0", f"r {0.5 * C.RESULT_ATOL!r}")
    assert not C.same_result("a 1.0", "b 1.0")


def test_no_timing_key_in_the_result_json(capsys):
    summary = {"study": "s", "value": OLD, "timing_s": {"fit": 1.25, "figures": 0.5}}
    path = C.write_json("s.json", summary)
    assert "timing_s" not in json.loads(path.read_text())
    C.finish(".", "s2", summary, True, "done")
    assert not (set(json.loads(open("s2.json").read())) & C.TIMING_KEYS)
    assert "fit 1.25" in capsys.readouterr().out  # printed instead


def test_no_committed_result_json_holds_a_timing():
    found = [p.name for p in sorted((STUDIES / "results").glob("*.json"))
             if set(json.loads(p.read_text(encoding="utf-8"))) & C.TIMING_KEYS]
    assert found == []
