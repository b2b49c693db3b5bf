"""What an export of a planar PRB model writes: its CasADi Functions, the C comment, its JSON document.

A PRB model earns its keep inside a controller or a force estimator running at kHz rates. A
:class:`~prbcas.planar.chain.model.PRBModel` is frozen into four CasADi Functions of the joint angles
alone, with the model's numbers (l, k, φ0, φ_{n+1}, l0) embedded as constants:

``prb_fk``                    φ[n] → p̂ = [x̂_n, ŷ_n, θ̂_{n+1}] [3]                       (Eq. 5-6)
``prb_jacobian``              φ[n] → J = ∂p̂/∂φ [3×n], dense, column-major              (AD of Eq. 6)
``prb_equilibrium_residual``  φ[n], w[3] → K(φ − φ0) − J(φ)ᵀw [n]                      (Eq. 7, 9)
``prb_cartesian_stiffness``   φ[n] → K_c = (J K⁻¹ Jᵀ)⁻¹ [3×3], all NaN where singular  (n >= 3)

Each is built from :func:`prbcas.planar.chain.symbolic.chain_functions` by calling the symbolic chain
with ``par`` fixed to :attr:`PRBModel.parameters` (never by hand-differentiating). They are written,
as ``.casadi`` files and as C in ``prb_model.c`` / ``prb_model.h``, by the export shared with the
spatial chain (:func:`prbcas.io.export.export_model`), which this module describes the planar chain
to (:data:`KIND`). The C files also have the forward statics w → φ, ``prb_equilibrium_solve``
(Newton on Eq. 9 with the generated ``prb_equilibrium_jvp`` (∂r/∂φ)·v, :mod:`prbcas.io.c_solve`),
and the header the model's sizes as macros (:func:`c_solve`): ``PRB_MODEL_DOF`` (n),
``PRB_MODEL_N_Q`` (n), ``PRB_MODEL_N_WRENCH`` (3), ``PRB_MODEL_N_TIP`` (3), ``PRB_MODEL_N_PARAMETERS``
(3n + 2, the numbers embedded), ``PRB_MODEL_Q0`` (φ0 as an initialiser list), and the solve's
``PRB_MODEL_NEWTON_TOL``, ``PRB_MODEL_NEWTON_MAX_ITER``, ``PRB_MODEL_SOLVE_SZ_W``. The JSON model
file is the dictionary of :meth:`PRBModel.to_dict` plus provenance
(:func:`model_document`), read back by :func:`model_from_document`.
"""

from __future__ import annotations

import casadi as ca

from ..core.limits import MAX_DOF
from ..io.c_solve import CSolve
from ..io.kinds import ModelKind
from .chain import PRBModel, chain_functions
from .chain.observability import SINGULAR_RCOND, rcond_symbolic
from .fit.joints import check_model_links

#: Names of the exported Functions, in the order they are written.
FUNCTION_NAMES = ("prb_fk", "prb_jacobian", "prb_equilibrium_residual", "prb_cartesian_stiffness")
#: Base name of the generated C source and header.
C_NAME = "prb_model"


def exported_functions(model: PRBModel) -> dict:
    """The model's CasADi Functions of φ (and w) alone, with its parameters embedded.

    Parameters
    ----------
    model : PRBModel

    Returns
    -------
    dict of str → casadi.Function
        Keyed by :data:`FUNCTION_NAMES`; ``prb_cartesian_stiffness`` only for ``model.dof >= 3``
        (for fewer joints the 3×3 compliance J K⁻¹ Jᵀ is singular). All outputs are dense.

    Notes
    -----
    ``prb_cartesian_stiffness`` is (J K⁻¹ Jᵀ)⁻¹, the stiffness of the springs seen at the tip
    (:meth:`PRBModel.cartesian_stiffness` with ``wrench=None``); the load stiffness of a wrench
    holding the chain at φ is not included. Where that inverse does not exist (a straight chain has
    no axial compliance; the rank test of :mod:`prbcas.planar.chain.observability`, where
    :meth:`PRBModel.cartesian_stiffness` raises) all 9 entries are NaN: that is the documented
    flag (in C, ``isnan(K_c[0])``); it is never partly NaN or infinite otherwise.
    """
    if not isinstance(model, PRBModel):
        raise ValueError(f"model must be a PRBModel, got {type(model).__name__}")
    if model.dof > MAX_DOF:
        raise ValueError(f"a {model.dof}-DoF model is too large to export; at most {MAX_DOF} joints "
                         "(prbcas.core.limits.MAX_DOF)")
    PRBModel.check_stiffness_range(model.stiffness)
    n = model.dof
    fns = chain_functions(n)
    par = ca.DM(model.parameters)
    phi = ca.SX.sym("phi", n)
    w = ca.SX.sym("w", 3)
    tip = fns["fk"](phi, par)
    J = fns["jacobian"](phi, par)
    residual = fns["residual"](phi, w, par)
    out = {
        "prb_fk": ca.Function("prb_fk", [phi], [ca.densify(tip)], ["phi"], ["tip"]),
        "prb_jacobian": ca.Function("prb_jacobian", [phi], [ca.densify(J)], ["phi"], ["J"]),
        "prb_equilibrium_residual": ca.Function(
            "prb_equilibrium_residual", [phi, w], [ca.densify(residual)], ["phi", "w"], ["r"]
        ),
    }
    if n >= 3:
        k_inv = ca.diag(ca.DM(1.0 / model.stiffness))
        compliance = ca.mtimes([J, k_inv, J.T])
        # At a singular configuration (a straight chain: no axial compliance) the inverse does not
        # exist: return NaN in all 9 entries, never a partial inf/NaN or round-off garbage (the rank
        # test of prbcas.planar.chain.observability, the one PRBModel.cartesian_stiffness raises on).
        regular = rcond_symbolic(J, model.total_length) >= SINGULAR_RCOND
        K_c = ca.if_else(regular, ca.inv(compliance), ca.DM.nan(3, 3))
        out["prb_cartesian_stiffness"] = ca.Function(
            "prb_cartesian_stiffness", [phi], [ca.densify(K_c)], ["phi"], ["K_c"]
        )
    return out


def c_preamble(model: PRBModel, names) -> str:
    """The comment before the generated C code: the model's numbers and the Functions ``names``."""
    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    lines = [
        "/* prbcas PRB model export: the model's numbers are embedded as constants.",
        f" *   dof        = {model.dof}",
        f" *   lengths    = {vec(model.lengths)} mm",
        f" *   stiffness  = {vec(model.stiffness)} N*mm/rad",
        f" *   phi0       = {vec(model.phi0)} rad",
        f" *   tip_offset = {float(model.tip_offset)!r} rad, base_length = {float(model.base_length)!r} mm",
        " * Functions (CasADi calling convention f(arg, res, iw, w, mem); sizes from f_work):",
    ]
    sigs = {
        "prb_fk": "phi[n] -> tip[3] = [x, y, theta]",
        "prb_jacobian": "phi[n] -> J[3*n], dense, column-major",
        "prb_equilibrium_residual": "phi[n], w[3] = [fx, fy, m] -> K(phi - phi0) - J^T w [n]",
        "prb_cartesian_stiffness": "phi[n] -> (J K^-1 J^T)^-1 [3*3], column-major; all NaN where singular",
    }
    lines += [f" *   {name}: {sigs[name]}" for name in names]
    lines += [" *   prb_equilibrium_jvp: phi[n], w[3], v[n] -> d(residual)/d(phi) * v [n]",
              " * and prb_equilibrium_solve(w, phi, work, &iterations): Newton for the residual's root phi at",
              " * wrench w, from phi on entry (PRB_MODEL_Q0 = phi0, or the last solution); see prb_model.h.",
              " */"]
    return "\n".join(lines) + "\n"


def export_file_names(dof: int) -> list:
    """The files an export of a ``dof``-joint model writes (no stiffness Function below 3 joints)."""
    names = [n for n in FUNCTION_NAMES if dof >= 3 or n != "prb_cartesian_stiffness"]
    return [f"{n}.casadi" for n in names] + [f"{C_NAME}.c", f"{C_NAME}.h"]


def model_document(model: PRBModel, **extra) -> dict:
    """The JSON document of a model: :meth:`PRBModel.to_dict` merged with ``extra`` keys.

    Wall-clock entries of ``model.info`` (``fit_time``) are dropped so the document depends only on
    the inputs. ``extra`` keys must be among :attr:`PRBModel.PROVENANCE_KEYS`, so that every file
    written can be read back by :func:`prbcas.io.export.read_model`.
    """
    doc = model.to_dict()
    doc["info"] = {k: v for k, v in doc.get("info", {}).items() if not k.endswith("_time")}
    clash = sorted(set(extra) & set(doc))
    if clash:
        raise ValueError(f"extra keys {clash} would overwrite the model's own entries")
    unknown = sorted(set(extra) - set(PRBModel.PROVENANCE_KEYS))
    if unknown:
        raise ValueError(f"extra keys {unknown} are not provenance keys of a model file; allowed are "
                         f"{', '.join(PRBModel.PROVENANCE_KEYS)} (free-form data goes in the model's info)")
    doc.update(extra)
    return doc


def model_from_document(data) -> PRBModel:
    """The model of a JSON model document (:meth:`PRBModel.from_dict`), its links and joint arc
    lengths checked (chord-link models need the latter); a ValueError says what is wrong."""
    try:
        model = PRBModel.from_dict(data)
        check_model_links(model)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"not a PRB model: {exc}") from None
    return model


def c_solve(model: PRBModel) -> CSolve:
    """The header's macros and the C equilibrium solve of ``model`` (:mod:`prbcas.io.c_solve`)."""
    return CSolve("prb", "PRB_MODEL", "prb_equilibrium_residual", tuple(model.phi0), float(model.stiffness.max()),
                  {"DOF": model.dof, "N_TIP": 3, "N_PARAMETERS": len(model.parameters)})


#: The planar chain as the io dispatch sees it (the default kind).
KIND = ModelKind(PRBModel, None, FUNCTION_NAMES, exported_functions, C_NAME, c_preamble, model_document,
                 model_from_document, c_solve)
