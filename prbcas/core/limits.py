"""Size limits of accepted input, in one place so that every entry point applies the same bound.

The PRB chain's symbolic Functions (Eq. 5-7 and the exact Jacobian) grow with the square of the DoF n:
measured on this project's reference machine, ``prbcas export`` takes 0.06 s at n = 50, 0.15 s at
n = 100, 0.5 s at n = 200 and about 10 s at n = 500 (issue 15), and a chain equilibrium per load
grows alike. The errors of Eq. (16) stop falling long before (the paper's fits use n <= 10), so
:data:`MAX_DOF` bounds the DoF of a fit (:func:`prbcas.fit_prb`, ``[prb] dof``, ``--dof``), of a
model file (:meth:`prbcas.PRBModel.from_dict`) and of an export alike.
"""

from __future__ import annotations

#: Most wrenches a load-set builder (``LoadSet.grid``, ``LoadSet.polar``, ``SpatialLoadSet.spherical``) or a
#: config file makes: a guard against a typo such as a count of 10**6 in each of three ranges, which
#: would exhaust memory before any solve.
MAX_LOADS = 10_000_000
#: Largest DoF accepted by fits, model files and exports.
MAX_DOF = 200
#: Largest model file read by :func:`prbcas.read_model` (bytes); a 200-DoF fit document is ~30 kB.
MAX_MODEL_FILE_BYTES = 16 * 2**20
#: Deepest nesting of lists/tables accepted in a config file or a model file (the files prbcas
#: writes nest 3 levels deep); deeper documents are refused before anything walks them recursively.
MAX_NESTING = 32
#: Largest ratio max(k)/min(k) of the joint stiffness of a model accepted from a file or exported:
#: the tip compliance J K⁻¹ Jᵀ is inverted for the Cartesian stiffness, and beyond this ratio
#: (with k in N·mm/rad) it loses more than 10 of its 16 significant digits.
MAX_STIFFNESS_RATIO = 1e10
#: Range of each joint stiffness k_i (N·mm/rad) accepted from a file or exported.
STIFFNESS_RANGE = (1e-100, 1e100)


def nesting_depth(document, limit: int = MAX_NESTING) -> int:
    """Depth of nested lists/dicts in ``document`` (a scalar is 0), walked without recursion.

    Stops and returns ``limit + 1`` as soon as the depth exceeds ``limit``.
    """
    deepest = 0
    stack = [(document, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children = item.values()
        elif isinstance(item, (list, tuple)):
            children = item
        else:
            continue
        depth += 1
        if depth > limit:
            return limit + 1
        deepest = max(deepest, depth)
        stack.extend((child, depth) for child in children)
    return deepest
