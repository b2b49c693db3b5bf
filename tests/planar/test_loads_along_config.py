"""``[loads]`` gravity, distributed and point_loads in a planar config: carried to the solve, strict checks."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar.config import parse_config

BASE = {"beam": {"length": 27.0, "EI": 88.78, "curvature": "1/27", "linear_density": 0.0006},
        "loads": {"kind": "polar", "f": [0.0, 0.0075, 3], "psi": [0.0, "2*pi", 4], "m": 0.1}}


def _config(beam=None, **loads):
    data = {"beam": dict(BASE["beam"], **(beam or {})), "loads": dict(BASE["loads"], **loads)}
    return parse_config(data, "member.toml")


def test_loads_along_reach_the_load_set_and_the_solve():
    cfg = _config(gravity=[0, -1], distributed=[0, "-1e-4*s/27"], point_loads=[[13.5, 0, 1e-3, 0], [27, 1e-3, 0, 0.01]])
    along = cfg.loads.along
    assert list(along.arcs) == [13.5, 27.0] and len(cfg.loads) == 12
    assert np.array_equal(along.values[:, 0], np.tile([0.0, 1e-3, 0.0], (12, 1)))
    assert cfg.load_spec["gravity"] == [0.0, -1.0] and cfg.load_spec["units"]["distributed"] == "N/mm"
    res = prbcas.solve_beams(cfg.beam, cfg.loads)
    weight = 0.0006 * 9.80665 * 1e-3
    one = prbcas.solve_beam(cfg.beam, cfg.loads.wrenches[5], distributed=(0.0, f"-1e-4*s/27 - {weight!r}"),
                            point_loads=[(13.5, 0, 1e-3, 0), (27.0, 1e-3, 0, 0.01)])
    assert res.success.all() and np.abs(res.tips[5] - one.tip).max() <= 1e-9 * 27.0
    same = prbcas.solve_beam(cfg.beam, cfg.loads.wrenches[5], **cfg.along_keywords())
    assert np.abs(same.tip - one.tip).max() <= 1e-12 * 27.0
    assert _config().along_keywords() == {}


@pytest.mark.parametrize("beam, loads, words", [
    ({"linear_density": None}, {"gravity": [0, -1]}, ["loads.gravity", "linear_density"]),
    ({}, {"gravity": [0, 0]}, ["loads.gravity", "not all zero"]),
    ({}, {"gravity": [0, -1, 0]}, ["loads.gravity", "2 numbers"]),
    ({}, {"distributed": [0.1]}, ["loads.distributed", "qx, qy"]),
    ({}, {"distributed": [0.0, "nan_function(s)"]}, ["loads.distributed[1]"]),
    ({}, {"distributed": [0.0, "1/(s-10)"]}, ["loads.distributed", "s = 10"]),
    ({}, {"distributed": [0.0, True]}, ["loads.distributed[1]"]),
    ({}, {"point_loads": [[0.0, 0, 1, 0]]}, ["loads.point_loads[0][0]", "(0, 27] mm"]),
    ({}, {"point_loads": [[28.0, 0, 1, 0]]}, ["loads.point_loads[0][0]", "(0, 27] mm"]),
    ({}, {"point_loads": [[13.0, 0, 1]]}, ["loads.point_loads[0]", "[s, fx, fy, m]"]),
    ({}, {"point_loads": [[13.0, 0, "x", 0]]}, ["loads.point_loads[0][2]", "number"]),
    ({}, {"point_loads": [[13.0, 0, float("inf"), 0]]}, ["loads.point_loads[0][2]", "finite"]),
    ({}, {"point_loads": []}, ["loads.point_loads", "list"]),
    ({}, {"weight": 1}, ["loads.weight", "unknown key"]),
    ({"linear_density": -1.0}, {}, ["beam.linear_density", "> 0"]),
])
def test_bad_loads_along_one_line(beam, loads, words):
    b = {k: v for k, v in (beam or {}).items() if v is not None}
    data = {"beam": {k: v for k, v in dict(BASE["beam"], **b).items()
                     if not (k in (beam or {}) and beam[k] is None)}, "loads": dict(BASE["loads"], **loads)}
    with pytest.raises(prbcas.ConfigError) as e:
        parse_config(data, "member.toml")
    text = str(e.value)
    assert "\n" not in text and text.startswith("member.toml: ")
    for w in words:
        assert w in text, text
