"""``prbcas solve`` applies a config's loads along the member (point loads, distributed, gravity)."""

import json

import numpy as np

import prbcas
from prbcas import cli

CONFIG = """
[beam]
length = 27.0
EI = 88.78
curvature = "1/27"
linear_density = 0.0006

[loads]
kind = "polar"
f = 0.0
psi = 0.0
m = 0.0
gravity = [0, -1]
point_loads = [[13.5, 0.0, 0.02, 0.0]]
"""


def test_solve_command_applies_the_config_loads_along_the_member(tmp_path, capsys):
    path = tmp_path / "member.toml"
    path.write_text(CONFIG)
    assert cli.main(["solve", str(path), "--wrench", "0.01", "0", "0"]) == 0
    tip = np.array(json.loads(capsys.readouterr().out)["tip"])
    beam = prbcas.Beam(27.0, 88.78, curvature="1/27")
    q = prbcas.core.member_loads.weight_per_length(0.0006, (0, -1))
    ref = prbcas.solve_beam(beam, [0.01, 0, 0], point_loads=[(13.5, 0.0, 0.02, 0.0)], distributed=tuple(q))
    bare = prbcas.solve_beam(beam, [0.01, 0, 0])
    assert np.abs(tip - ref.tip).max() <= 1e-9 * 27.0
    assert np.abs(tip - bare.tip).max() > 1e-3  # the loads along the member moved the tip


SPATIAL = """
[member]
kind = "spatial"
length = 27.0
EI = 88.78
GJ = 66.75
curvature = "1/27"
linear_density = 0.0006

[loads]
kind = "spherical"
f = 0.0
directions = 1
gravity = [0, 0, -1]
point_loads = [[13.5, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0]]
"""


def test_spatial_solve_command_applies_the_config_loads_along_the_rod(tmp_path, capsys):
    from prbcas.spatial import Rod, solve_rod

    path = tmp_path / "rod.toml"
    path.write_text(SPATIAL)
    assert cli.main(["solve", str(path), "--wrench", "0.01", "0", "0", "0", "0", "0"]) == 0
    out = json.loads(capsys.readouterr().out)
    rod = Rod(27.0, 88.78, 66.75, curvature="1/27")
    q = prbcas.core.member_loads.weight_per_length(0.0006, (0, 0, -1))
    ref = solve_rod(rod, [0.01, 0, 0, 0, 0, 0], point_loads=[(13.5, 0, 0, 0.02, 0, 0, 0)], distributed=tuple(q))
    bare = solve_rod(rod, [0.01, 0, 0, 0, 0, 0])
    tip = np.array(out["tip_position"])
    assert np.abs(tip - ref.tip_position).max() <= 1e-9 * 27.0
    assert np.abs(tip - bare.tip_position).max() > 1e-3
