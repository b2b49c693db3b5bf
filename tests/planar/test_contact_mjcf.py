"""The MJCF export with obstacles: MuJoCo's contact settles where the chain's contact equilibrium is.

MuJoCo's contact is soft: it settles at a penetration of about f·(1 − d)/d·τ²/M_eff (module notes of
:mod:`prbcas.planar.contact_mjcf`), and d = ``solimp``'s impedance is capped at 0.9999 by MuJoCo, τ
at two time steps by stability, so with the export's defaults (1 kg/m links, τ = 0.2 ms) what is
left is M_eff. Measured (MuJoCo 4.2): the settled tip is 1.7e-3 mm (wall, f = 0.024 N) and 4.4e-3 mm
(post, f = 0.082 N) from the chain's equilibrium, the joints 2.2e-5 and 7.1e-5 rad; the same with
half the time step, or twice the steps (the damped run has settled); 3.2e-4 and 7.3e-4 mm with ten
times the link mass, 1.7e-2 mm and 7 mm with a tenth. The tolerances below (5e-3 mm, 1e-4 rad) are
those of the defaults (the contact points likewise, the contact forces to 2e-3 relative: measured
3.7e-4 and 6.5e-4; the export's obstacles are frictionless, ``condim`` 1), and
:func:`test_the_gap_is_mujocos_soft_contact` checks that a heavier
member (a larger M_eff) closes it, as the estimate says.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar.chain.contact import chain_contact_equilibrium
from prbcas.planar.contact_mjcf import mjcf_with_obstacles, settle, settle_contacts

pytest.importorskip("mujoco")

MODEL = prbcas.PRBModel([20.0, 20.0, 10.0], [20.0, 15.0, 10.0], [0.0, 0.0, 0.0])


@pytest.mark.parametrize("obstacle, wrench", [(prbcas.Wall((0.0, 5.0), (0.0, -1.0)), [0.0, 0.05, 0.0]),
                                              (prbcas.Point((30.0, 6.0), 1.0), [0.0, 0.1, 0.0])])
def test_mujoco_settles_at_the_chain_contact_equilibrium(obstacle, wrench):
    eq = chain_contact_equilibrium(MODEL, wrench, [obstacle])
    assert eq.success and eq.contacts
    free = MODEL.equilibrium(wrench)
    assert np.linalg.norm(free.tip[:2] - eq.tip[:2]) > 1.0  # the obstacle matters
    q, tip, contacts = settle_contacts(mjcf_with_obstacles(MODEL, [obstacle]), wrench, steps=20000)
    assert np.abs(q - eq.phi).max() <= 1e-4
    assert np.linalg.norm(tip - eq.tip[:2]) <= 5e-3
    (o, point, force), = contacts  # one obstacle touched, its contacts summed
    c, = eq.contacts
    assert o == 0 and np.linalg.norm(point - c.point) <= 5e-3  # the same soft-contact penetration
    assert np.linalg.norm(force - c.force) <= 2e-3 * c.magnitude  # measured 3.7e-4 (wall), 6.5e-4 (post)


@pytest.mark.parametrize("obstacle, wrench", [(prbcas.Wall((0.0, 5.0), (0.0, -1.0)), [0.0, 0.05, 0.0]),
                                              (prbcas.Point((30.0, 6.0), 1.0), [0.0, 0.1, 0.0])])
def test_the_gap_is_mujocos_soft_contact(obstacle, wrench):
    eq = chain_contact_equilibrium(MODEL, wrench, [obstacle])
    gaps = []
    for density in (1.0, 10.0):  # ten times the effective mass: the soft contact's penetration shrinks
        _, tip = settle(mjcf_with_obstacles(MODEL, [obstacle], linear_density=density), wrench, steps=20000)
        gaps.append(float(np.linalg.norm(tip - eq.tip[:2])))
    assert gaps[1] <= 0.25 * gaps[0]


def test_the_export_refuses_what_mujoco_cannot_collide():
    with pytest.raises(ValueError, match="a lumen is concave"):
        mjcf_with_obstacles(MODEL, [prbcas.Circle((25.0, 0.0), 30.0)])
    with pytest.raises(ValueError, match="zero-radius pin"):
        mjcf_with_obstacles(MODEL, [prbcas.Point((25.0, 5.0))])
