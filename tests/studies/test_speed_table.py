"""The speed table of issue 30 (studies/benchmarks/speed_table.py), quick run: its structure and its
accuracy checks (answers against Mesh(64, 8), planar against spatial, the fit against the previous
formulas, the stored answers of today's code), never its timings."""

from __future__ import annotations

import json

from studies.benchmarks import speed_table


def test_quick_speed_table_has_every_row_and_its_checks_pass(tmp_path):
    data = speed_table.main(["--quick", "--out", str(tmp_path)])
    res = tmp_path / "results" / "benchmarks"
    stored = json.loads((res / "speed_table.json").read_text())
    md = (res / "speed_table.md").read_text()
    assert stored["all_checks_ok"] is True and data["all_checks_ok"] is True
    assert set(stored["rows"]) == {"1", "2", "3", "4", "5"}
    for num, what, target in speed_table.ROWS:
        row = stored["rows"][str(num)]
        assert row["what"] == what and row["target"] == target
        assert isinstance(row["met"], bool) and row["cell"] in md
        assert row["checks"] and all(c["ok"] for c in row["checks"].values()), (num, row["checks"])
        if not row["met"] and num in (1, 2, 4):
            assert row["profile"] in md  # where the time goes, for a row not met
    assert {"shapes at the 101 joint arcs", "Eq. (10) inverse kinematics", "joint torques (Eq. 7)"} <= set(
        stored["rows"]["4"]["profile_detail"]["groups"])
    for key in ("machine_before", "machine_after"):
        assert stored[key]["cpu_count"] >= 1 and "load_average" in stored[key]
    if speed_table.REFERENCE.is_file():  # today's answers are stored: the quick loads are compared with them
        assert "tips vs today's / S" in stored["rows"]["1"]["checks"]
        assert "tips vs today's / S" in stored["rows"]["2"]["checks"]
