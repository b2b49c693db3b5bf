"""The MJCF export with obstacles: MuJoCo's contact settles where the chain's contact equilibrium is.

MuJoCo's contact is soft: the export's defaults (module notes of :mod:`prbcas.planar.contact_mjcf`)
make its penetration a few µm for these forces, so the settled tip is compared to 1e-2 mm and the
joint angles to 1e-3 rad (the damped run, 2 s = 200 relaxation times of the slowest joint, has
settled far below that).
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar.chain.contact import chain_contact_equilibrium
from prbcas.planar.contact_mjcf import mjcf_with_obstacles, settle

pytest.importorskip("mujoco")

MODEL = prbcas.PRBModel([20.0, 20.0, 10.0], [20.0, 15.0, 10.0], [0.0, 0.0, 0.0])


@pytest.mark.parametrize("obstacle, wrench", [(prbcas.Wall((0.0, 5.0), (0.0, -1.0)), [0.0, 0.05, 0.0]),
                                              (prbcas.Point((30.0, 6.0), 1.0), [0.0, 0.1, 0.0])])
def test_mujoco_settles_at_the_chain_contact_equilibrium(obstacle, wrench):
    eq = chain_contact_equilibrium(MODEL, wrench, [obstacle])
    assert eq.success and eq.contacts
    free = MODEL.equilibrium(wrench)
    assert np.linalg.norm(free.tip[:2] - eq.tip[:2]) > 1.0  # the obstacle matters
    q, tip = settle(mjcf_with_obstacles(MODEL, [obstacle]), wrench, steps=20000)
    assert np.abs(q - eq.phi).max() <= 1e-3
    assert np.linalg.norm(tip - eq.tip[:2]) <= 1e-2


def test_the_export_refuses_what_mujoco_cannot_collide():
    with pytest.raises(ValueError, match="a lumen is concave"):
        mjcf_with_obstacles(MODEL, [prbcas.Circle((25.0, 0.0), 30.0)])
    with pytest.raises(ValueError, match="zero-radius pin"):
        mjcf_with_obstacles(MODEL, [prbcas.Point((25.0, 5.0))])
