"""The PRB chain against obstacles: a one-link chain against a round post, in closed form.

One link of length L and joint stiffness k under a tip force fy, the post (centre c, radius R) above
it: the link stops where its line is tangent to the post, φ_c = α − asin(R/|c|) (α the polar angle of
c), touching it at ρ = |c| cos(α − φ_c) along the link, and the moment balance k φ_c = fy L cos φ_c − λρ
gives the contact force λ, normal to the link (pushing it down).
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.obstacles import Point, Wall
from prbcas.planar.chain.contact import chain_contact_equilibrium

L, K, FY = 50.0, 10.0, 0.1


def test_one_link_against_a_post_matches_the_closed_form():
    model = prbcas.PRBModel([L], [K], [0.0])
    c, R = np.array([30.0, 10.0]), 2.0
    alpha = np.arctan2(c[1], c[0])
    phi_c = alpha - np.arcsin(R / np.linalg.norm(c))
    rho = np.linalg.norm(c) * np.cos(alpha - phi_c)
    lam = (FY * L * np.cos(phi_c) - K * phi_c) / rho
    assert lam > 0 and K * 0.2 < FY * L  # the free link would pass the post
    eq = chain_contact_equilibrium(model, [0.0, FY, 0.0], [Point(c, R)])
    assert eq.success and len(eq.contacts) == 1
    con = eq.contacts[0]
    assert abs(eq.phi[0] - phi_c) <= 1e-8
    assert abs(con.s - rho) <= 1e-6 * L
    np.testing.assert_allclose(con.force, lam * np.array([np.sin(phi_c), -np.cos(phi_c)]), rtol=0, atol=1e-8 * lam)


def test_free_chain_unchanged_and_bad_input():
    model = prbcas.PRBModel([20.0, 20.0, 10.0], [20.0, 15.0, 10.0], [0.0, 0.0, 0.0])
    w = [0.0, 0.05, 0.0]
    free = model.equilibrium(w)
    far = chain_contact_equilibrium(model, w, [Wall([0.0, 100.0], [0.0, -1.0])])
    assert far.success and far.contacts == []
    np.testing.assert_allclose(far.phi, free.phi, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="penetrated by the chain"):
        chain_contact_equilibrium(model, w, [Wall([0.0, 1.0], [0.0, 1.0])])
    with pytest.raises(ValueError, match="zero-radius pin"):
        chain_contact_equilibrium(model, w, [Point([10.0, 5.0])])
