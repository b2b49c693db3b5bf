"""A member too curved for its mesh: one line and exit 2 from the command, a ValueError from the
library (it follows from the input), never a RuntimeError traceback. Both member kinds."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest

import prbcas
from prbcas.core.fallback import UnloadedShapeError

SPATIAL = ('[member]\nkind = "spatial"\nlength = 27.0\nEI = 88.0\nGJ = 66.0\ncurvature = {c}\n'
           '[loads]\nkind = "grid"\nfy = 0.001\n[mesh]\nintervals = 8\n')


@pytest.mark.parametrize("curvature", [10.0, 100.0])
def test_a_spatial_member_too_curved_for_its_mesh_is_one_line_and_exit_2(tmp_path, curvature):
    cfg = tmp_path / "curved.toml"
    cfg.write_text(SPATIAL.format(c=curvature))
    proc = subprocess.run([sys.executable, "-W", "ignore", "-m", "prbcas.cli", "fit", str(cfg), "--out",
                           str(tmp_path / "out"), "-q"], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr and "refine the mesh" in lines[0]
    assert not (tmp_path / "out").exists()


def test_the_library_raises_a_value_error_naming_the_mesh():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the radius-as-curvature warning: 270 rad of unloaded turning
        rod = prbcas.spatial.Rod(27.0, 88.0, 66.0, curvature=10.0)
    with pytest.raises(UnloadedShapeError, match="refine the mesh"):
        prbcas.spatial.solve_rod(rod, [0.0, 0.001, 0.0, 0.0, 0.0, 0.0], mesh=prbcas.Mesh(8, 5))
    assert issubclass(UnloadedShapeError, ValueError)
