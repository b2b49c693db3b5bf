"""prbcas.plotting.plot_model draws the chain at its equilibrium under the load set's loads along the member.

Reference: a one-joint chain (link S, stiffness k, straight) under a point force f_y at s = S/2 (the link's
midpoint) and a uniform q_y has the torque (f_y S/2 + q_y S²/2) cos θ, so its angle solves
k θ = (f_y S/2 + q_y S²/2) cos θ (scipy's brentq), and the tip is S (cos θ, sin θ).
"""

import numpy as np
from scipy.optimize import brentq

import prbcas
from prbcas import plotting


def test_plot_model_draws_the_chain_under_the_loads_along_the_member():
    import matplotlib.pyplot as plt

    beam = prbcas.Beam.catheter()
    S, k = beam.length, 2.0 * beam.EI(0.0).item() / beam.length
    fy, qy = np.array([0.0, 0.01]), np.array([0.004, 0.002]) / S
    loads = prbcas.LoadSet(np.zeros((2, 3)), point_loads={S / 2: np.c_[0 * fy, fy, 0 * fy]},
                           distributed=np.c_[0 * qy, qy])
    model = prbcas.PRBModel([S], [k], [0.0])
    ax = plotting.plot_model(model, beam, loads, samples=21)
    chains = [line.get_xydata() for line in ax.get_lines() if line.get_marker() == "o"][1:]  # the loaded ones
    assert len(chains) == 2
    for xy, f, q in zip(chains, fy, qy):
        lever = f * S / 2 + q * S * S / 2
        theta = brentq(lambda t, a=lever: k * t - a * np.cos(t), 0.0, np.pi / 2, xtol=1e-15)
        np.testing.assert_allclose(xy[-1], S * np.array([np.cos(theta), np.sin(theta)]), rtol=0, atol=1e-9 * S)
        assert theta > 1e-3  # the loads along the member deflect the chain visibly (no tip load in the set)
    plt.close(ax.figure)
