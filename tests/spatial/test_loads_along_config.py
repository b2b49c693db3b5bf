"""The spatial config's loads along the rod: [loads] gravity, distributed, point_loads; strict, one line."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from prbcas.io.config_reader import ConfigError
from prbcas.spatial import SpatialLoadSet, solve_rod, solve_rods
from prbcas.spatial.config import load_spatial_config, parse_spatial_config

RHO_A = 0.00127  # kg/m
BASE = {"member": {"kind": "spatial", "length": 27.0, "EI": 88.78, "GJ": 66.75, "curvature": "1/27",
                   "linear_density": RHO_A},
        "loads": {"kind": "grid", "fz": [0.0, 0.01, 2], "gravity": [0.0, 1.0, 0.0],
                  "distributed": [0.0, 0.0, "1e-4*s"],
                  "point_loads": [[13.5, 0, 0.01, 0, 0, 0, 0], [13.5, 0, 0, 0.01, 0, 0, 0],
                                  [27.0, 0, 0, 0, 0.01, 0, 0]]}}


def test_config_loads_along_are_solved_as_given(tmp_path):
    path = tmp_path / "rod.toml"
    path.write_text('[member]\nkind = "spatial"\nlength = 27.0\nEI = 88.78\nGJ = 66.75\ncurvature = "1/27"\n'
                    f'linear_density = {RHO_A}\n[loads]\nkind = "grid"\nfz = [0.0, 0.01, 2]\n'
                    'gravity = [0.0, 1.0, 0.0]\ndistributed = [0.0, 0.0, "1e-4*s"]\n'
                    'point_loads = [[13.5, 0, 0.01, 0, 0, 0, 0], [13.5, 0, 0, 0.01, 0, 0, 0], '
                    '[27.0, 0, 0, 0, 0.01, 0, 0]]\n')
    cfg = load_spatial_config(path)
    assert isinstance(cfg.loads, SpatialLoadSet) and not cfg.loads.along.is_empty
    assert cfg.load_spec["point_loads"] == BASE["loads"]["point_loads"]
    batch = solve_rods(cfg.rod, cfg.loads)
    assert batch.success.all()
    weight = RHO_A * 9.80665e-3  # N/mm along +y
    one = solve_rod(cfg.rod, [0, 0, 0.01, 0, 0, 0], solver="newton", distributed=(0.0, weight, "1e-4*s"),
                    point_loads=[(13.5, 0, 0.01, 0.01, 0, 0, 0), (27.0, 0, 0, 0, 0.01, 0, 0)])
    assert np.abs(batch.tip_positions[1] - one.tip_position).max() <= 1e-12 * 27.0


BAD = [
    ("loads", "gravity", "yes", "loads.gravity"),
    ("loads", "gravity", [0, 0], "loads.gravity"),
    ("loads", "gravity", [0, 0, 0], "loads.gravity"),
    ("member", "linear_density", -1.0, "member.linear_density"),
    ("loads", "distributed", [0, 0], "loads.distributed"),
    ("loads", "distributed", [0, "1/(s-3)", 0], "loads.distributed"),
    ("loads", "distributed", [0, True, 0], "loads.distributed[1]"),
    ("loads", "point_loads", [[0.0, 0, 0, 0, 0, 0, 0]], "loads.point_loads[0][0]"),
    ("loads", "point_loads", [[28.0, 0, 0, 0, 0, 0, 0]], "loads.point_loads[0][0]"),
    ("loads", "point_loads", [[5.0, 0, 0]], "loads.point_loads[0]"),
    ("loads", "point_loads", [[5.0, 0, 0, "x", 0, 0, 0]], "loads.point_loads[0][3]"),
    ("loads", "point_loads", [[5.0, 0, 0, float("nan"), 0, 0, 0]], "loads.point_loads[0][3]"),
    ("loads", "point_loads", [], "loads.point_loads"),
    ("loads", "weight", 1.0, "loads.weight"),
]


@pytest.mark.parametrize("section, key, value, named", BAD, ids=[f"{b[1]}-{i}" for i, b in enumerate(BAD)])
def test_bad_loads_along_name_file_and_key(section, key, value, named):
    data = copy.deepcopy(BASE)
    data[section][key] = value
    with pytest.raises(ConfigError) as info:
        parse_spatial_config(data, "rod.toml")
    text = str(info.value)
    assert "\n" not in text and text.startswith("rod.toml: ") and named in text, text


def test_gravity_needs_a_density():
    data = copy.deepcopy(BASE)
    del data["member"]["linear_density"]
    with pytest.raises(ConfigError, match="linear_density"):
        parse_spatial_config(data, "rod.toml")
