"""What both member kinds use: outcomes, options, limits, caching, the load homotopy, executors,
profiles, the mesh, argument checks, the fallback ladder, the solution bases and the sweep driver.

Nothing here knows a member kind: :mod:`prbcas.planar` and :mod:`prbcas.spatial` each give their
physics (collocation, solvers, post-checks) and the core gives the policy.
"""
