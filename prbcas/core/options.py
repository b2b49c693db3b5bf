"""Solver options as explicit, immutable objects.

Every tuning knob of the continuum solvers (planar: :class:`ContinuumOptions`; spatial:
:class:`RodOptions`) is a field here, passed in (``solve_beams(..., options=ContinuumOptions(...))``)
and part of the key under which built CasADi Functions are cached, so changing a value always
takes effect: there is no module global that a cached engine has already baked in.
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass, field, replace


def _check(name: str, value, kind: str, low=None, high=None):
    if kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be True or False, got {value!r}")
        return
    is_int = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    is_real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if (kind == "int" and not is_int) or (kind == "real" and not is_real):
        raise ValueError(f"{name} must be {'an integer' if kind == 'int' else 'a number'}, got {value!r}")
    if (low is not None and not value >= low) or (high is not None and not value <= high):
        raise ValueError(f"{name} must lie in [{low}, {high}], got {value!r}")


@dataclass(frozen=True)
class NewtonOptions:
    """The batch Newton engine on ∇Π_h = 0 (:mod:`prbcas.planar.newton`).

    Attributes
    ----------
    abstol : float
        Stop when ‖∇Π_h‖∞ <= abstol · scale(w), with the problem's one residual scale
        (:meth:`prbcas.planar.collocation.Collocation.residual_scale`).
    abstol_step : float
        Stop on a vanishing step ‖Δz‖∞ (rad).
    max_iter : int
        Newton iterations per load (at least 9: the engine runs them in stages of 3, 5 and the rest).
    predict : bool
        Secant predictor along the load sweep (False: each load starts from the previous solution).
    block : int
        Loads per block of the sweep (a power of two).
    compile_from_loads : int
        With ``compiled=None`` (auto), compile the engine to C from this many loads of one beam.
    """

    abstol: float = 1e-12
    abstol_step: float = 1e-15
    max_iter: int = 40
    predict: bool = True
    block: int = 256
    compile_from_loads: int = 50000

    def __post_init__(self):
        _check("abstol", self.abstol, "real", 0.0, 1e-3)
        _check("abstol_step", self.abstol_step, "real", 0.0, 1e-3)
        _check("max_iter", self.max_iter, "int", 9, 10000)
        _check("predict", self.predict, "bool")
        _check("block", self.block, "int", 1, 4096)
        if self.block & (self.block - 1):
            raise ValueError(f"block must be a power of two, got {self.block!r}")
        _check("compile_from_loads", self.compile_from_loads, "int", 0)


@dataclass(frozen=True)
class IpoptOptions:
    """IPOPT: the canonical solver and the fallback of both kinds (planar: minimising the discrete
    energy Π_h; spatial: the feasibility NLP of the rod's equations).

    Attributes
    ----------
    tol, acceptable_tol, max_iter
        IPOPT's own tolerances and iteration budget.
    constr_viol_tol : float or None
        IPOPT's constraint-violation tolerance (None: IPOPT's default; the spatial default is 1e-13).
    """

    tol: float = 1e-13
    acceptable_tol: float = 1e-10
    max_iter: int = 300
    constr_viol_tol: float | None = None

    def __post_init__(self):
        _check("tol", self.tol, "real", 0.0, 1.0)
        _check("acceptable_tol", self.acceptable_tol, "real", 0.0, 1.0)
        _check("max_iter", self.max_iter, "int", 1, 100000)
        if self.constr_viol_tol is not None:
            _check("constr_viol_tol", self.constr_viol_tol, "real", 0.0, 1.0)

    def nlpsol_options(self) -> dict:
        """Options for ``casadi.nlpsol(..., "ipopt", ...)``: quiet, with these tolerances
        (``constr_viol_tol`` None: IPOPT's default)."""
        options = {"error_on_fail": False, "print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                   "ipopt.tol": self.tol, "ipopt.acceptable_tol": self.acceptable_tol,
                   "ipopt.max_iter": self.max_iter}
        if self.constr_viol_tol is not None:
            options["ipopt.constr_viol_tol"] = self.constr_viol_tol
        return options


@dataclass(frozen=True)
class ContinuumOptions:
    """Everything that decides how a continuum solve runs and what it accepts.

    Attributes
    ----------
    newton, ipopt : NewtonOptions, IpoptOptions
    residual_tol : float
        A solution is accepted when ‖∇Π_h‖∞ / scale(w) <= residual_tol (the one acceptance test).
    resolution_tol : float
        A converged load whose tip moves by more than resolution_tol·S between the d-point and a
        (d+3)-point Gauss rule on the same θ polynomial is not resolved by the mesh (failed as
        MESH_TOO_COARSE). A guard against meaningless results, not an accuracy target.
    chunk_size : int
        Loads per chunk of the continuation order in :func:`prbcas.solve_beams`; chunks are
        independent, so the result does not depend on the executor.
    """

    newton: NewtonOptions = field(default_factory=NewtonOptions)
    ipopt: IpoptOptions = field(default_factory=IpoptOptions)
    residual_tol: float = 1e-9
    resolution_tol: float = 1e-3
    chunk_size: int = 1024

    def __post_init__(self):
        if not isinstance(self.newton, NewtonOptions):
            raise ValueError(f"newton must be a NewtonOptions, got {type(self.newton).__name__}")
        if not isinstance(self.ipopt, IpoptOptions):
            raise ValueError(f"ipopt must be an IpoptOptions, got {type(self.ipopt).__name__}")
        _check("residual_tol", self.residual_tol, "real", 0.0, 1.0)
        _check("resolution_tol", self.resolution_tol, "real", 0.0, 1.0)
        _check("chunk_size", self.chunk_size, "int", 1)


@dataclass(frozen=True)
class ChainOptions:
    """Newton on the chain equilibrium K(φ − φ0) = J(φ)ᵀw (:mod:`prbcas.planar.chain.newton`).

    Attributes
    ----------
    abstol : float
        Newton stops when the relative residual (below) reaches it (or when it is within
        ``residual_tol`` and a full step no longer halves the residual: the round-off floor).
    abstol_step : float
        Newton stops on a vanishing step (rad).
    max_iter : int
        Newton iterations per solve (and per continuation step).
    residual_tol : float
        Accepted when ‖K(φ−φ0) − Jᵀw‖∞ <= residual_tol·(max k·(1 + ‖φ−φ0‖∞) + ‖Jᵀw‖∞).
    """

    abstol: float = 1e-14
    abstol_step: float = 1e-15
    max_iter: int = 50
    residual_tol: float = 1e-10

    def __post_init__(self):
        _check("abstol", self.abstol, "real", 0.0, 1e-3)
        _check("abstol_step", self.abstol_step, "real", 0.0, 1e-3)
        _check("max_iter", self.max_iter, "int", 1, 10000)
        _check("residual_tol", self.residual_tol, "real", 0.0, 1.0)


@dataclass(frozen=True)
class RodNewtonOptions:
    """Newton on the spatial rod's collocation equations G(z; w) = 0 (:mod:`prbcas.spatial.newton`).

    Attributes
    ----------
    abstol, abstol_step : float
        Stop on ‖G‖∞ <= abstol (the scaled equations, dimensionless), or on a vanishing step.
    max_iter : int
        Newton iterations per solve.
    engine : {"block", "casadi"}
        ``"block"``: the block elimination along the rod of :mod:`prbcas.spatial.newton`, keeping the
        last factorisation along a sweep (chord steps, refreshed when a step does not contract);
        ``"casadi"``: CasADi's 'newton' rootfinder (sparse LU of the full Jacobian every iteration).
        Both stop on the same rules; the converged answers agree to round-off.
    chord_rate : float
        Block engine: a step with the kept factorisation must reduce ‖G‖∞ at least by this factor,
        else the Jacobian is refreshed. Of 0.03, 0.1, 0.3 and 0.5 on the CTR spherical sweep of
        ``studies/benchmarks/spatial_throughput.py``, 0.3 and 0.5 were fastest (equal within the
        timing noise, 0.03 about twice as slow); 0.3 keeps the chord steps' contraction faster.
    predict : bool
        Secant predictor along a load sweep (False: each load starts from the previous solution).
    compiled : bool or None
        Block engine on the tip-wrench equations: run its iteration as compiled C
        (:mod:`prbcas.spatial.newton_c`, the same iteration; kept in the compiled cache of
        :mod:`prbcas.planar.compiled`). True compiles it if no library of this collocation is cached (a
        one-off of tens of seconds) and a C compiler is found; None (default) uses a cached library
        when there is one (``PRBCAS_COMPILE=1``/``0`` in the environment: as True/False); False keeps
        the NumPy engine of :mod:`prbcas.spatial.newton`. Without a library the NumPy engine runs.
    compile_from_loads : int
        With ``compiled=None``, a sweep (``solve_rods``) of at least this many loads compiles the library
        when none is cached, as the planar engine does from its own ``compile_from_loads``. Default
        25000: the first compile costs about 30 s of CPU, and the C engine saves about 1.3 ms of CPU per
        load (``studies/benchmarks/spatial_vs_planar.py``), so it pays from about that many loads.
    """

    abstol: float = 1e-13
    abstol_step: float = 1e-15
    max_iter: int = 25
    engine: str = "block"
    chord_rate: float = 0.3
    predict: bool = True
    compiled: bool | None = None
    compile_from_loads: int = 25000

    def __post_init__(self):
        _check("abstol", self.abstol, "real", 0.0, 1e-3)
        _check("abstol_step", self.abstol_step, "real", 0.0, 1e-3)
        _check("max_iter", self.max_iter, "int", 1, 10000)
        if self.engine not in ("block", "casadi"):
            raise ValueError(f"engine must be 'block' or 'casadi', got {self.engine!r}")
        _check("chord_rate", self.chord_rate, "real", 1e-6, 0.9)
        _check("predict", self.predict, "bool")
        if self.compiled is not None:
            _check("compiled", self.compiled, "bool")
        _check("compile_from_loads", self.compile_from_loads, "int", 0)

    def rootfinder_options(self) -> dict:
        """Options for ``casadi.rootfinder(..., "newton", ...)``."""
        return {"error_on_fail": False, "abstol": self.abstol, "abstolStep": self.abstol_step,
                "max_iter": self.max_iter}


#: RodOptions' flat names of the 0.2 release -> (nested options object, its field).
_ROD_FLAT_NAMES = {"newton_abstol": ("newton", "abstol"), "newton_abstol_step": ("newton", "abstol_step"),
                   "newton_max_iter": ("newton", "max_iter"), "newton_engine": ("newton", "engine"),
                   "chord_rate": ("newton", "chord_rate"), "predict": ("newton", "predict"),
                   "ipopt_constr_viol_tol": ("ipopt", "constr_viol_tol")}


def _rod_ipopt_default() -> IpoptOptions:
    return IpoptOptions(tol=1e-12, acceptable_tol=1e-6, max_iter=200, constr_viol_tol=1e-13)


@dataclass(frozen=True, init=False)
class RodOptions:
    """How a spatial rod solve runs and what it accepts (:mod:`prbcas.spatial.solvers`).

    Nested as :class:`ContinuumOptions` is: ``newton`` and ``ipopt`` options, then the acceptance
    tolerances and the chunking. Part of the key under which a rod's solvers and its unloaded
    solution are cached on its collocation, so every field takes effect whenever it is changed.

    Attributes
    ----------
    newton : RodNewtonOptions
    ipopt : IpoptOptions
        IPOPT on the feasibility NLP min 0 s.t. G(z; w) = 0 (default tol 1e-12, acceptable_tol 1e-6,
        max_iter 200, constr_viol_tol 1e-13: the equations are all constraints here).
    residual_tol : float
        A solution is accepted when ‖G(z; w)‖∞ <= residual_tol (the scaled collocation equations,
        rows O(h·|u|), dimensionless), whatever the solver said.
    resolution_tol : float
        A converged load whose tip moves by more than resolution_tol·S between the collocation and a
        (d+3)-point Gauss rule on the same quaternion polynomials is not resolved by the mesh
        (failed as MESH_TOO_COARSE): a guard against meaningless results, not an accuracy target. It
        also bounds, in rad, the frame gap summed over the intervals: the collocation's frame against a
        re-integration of each interval's rotation (:mod:`prbcas.spatial.frame_check`).
    chunk_size : int
        Loads per chunk of the continuation order in :func:`prbcas.spatial.solve_rods`.

    The flat names of the previous release (``newton_abstol``, ``newton_abstol_step``,
    ``newton_max_iter``, ``newton_engine``, ``chord_rate``, ``predict``, ``ipopt_constr_viol_tol``)
    still work as keyword arguments and attributes, with a DeprecationWarning.
    """

    newton: RodNewtonOptions
    ipopt: IpoptOptions
    residual_tol: float
    resolution_tol: float
    chunk_size: int

    def __init__(self, newton: RodNewtonOptions | None = None, ipopt: IpoptOptions | None = None,
                 residual_tol: float = 1e-10, resolution_tol: float = 1e-3, chunk_size: int = 1024, **flat):
        newton = RodNewtonOptions() if newton is None else newton
        ipopt = _rod_ipopt_default() if ipopt is None else ipopt
        if not isinstance(newton, RodNewtonOptions):
            raise ValueError(f"newton must be a RodNewtonOptions, got {type(newton).__name__}")
        if not isinstance(ipopt, IpoptOptions):
            raise ValueError(f"ipopt must be an IpoptOptions, got {type(ipopt).__name__}")
        unknown = sorted(set(flat) - set(_ROD_FLAT_NAMES))
        if unknown:
            raise TypeError(f"RodOptions got an unexpected keyword argument {unknown[0]!r}")
        if flat:
            warnings.warn(f"RodOptions({', '.join(sorted(flat))}=...): the flat names are deprecated; use "
                          "RodOptions(newton=RodNewtonOptions(...), ipopt=IpoptOptions(...))",
                          DeprecationWarning, stacklevel=2)
            nested = {"newton": {}, "ipopt": {}}
            for name, value in flat.items():
                group, fieldname = _ROD_FLAT_NAMES[name]
                nested[group][fieldname] = value
            newton = replace(newton, **nested["newton"]) if nested["newton"] else newton
            ipopt = replace(ipopt, **nested["ipopt"]) if nested["ipopt"] else ipopt
        for name, value in (("newton", newton), ("ipopt", ipopt), ("residual_tol", residual_tol),
                            ("resolution_tol", resolution_tol), ("chunk_size", chunk_size)):
            object.__setattr__(self, name, value)
        _check("residual_tol", self.residual_tol, "real", 0.0, 1.0)
        _check("resolution_tol", self.resolution_tol, "real", 0.0, 1.0)
        _check("chunk_size", self.chunk_size, "int", 1)

    def __getattr__(self, name):
        # only reached for names that are not fields: the deprecated flat ones
        if name in _ROD_FLAT_NAMES:
            group, fieldname = _ROD_FLAT_NAMES[name]
            warnings.warn(f"RodOptions.{name} is deprecated; use RodOptions.{group}.{fieldname}",
                          DeprecationWarning, stacklevel=2)
            return getattr(object.__getattribute__(self, group), fieldname)
        raise AttributeError(f"'RodOptions' object has no attribute {name!r}")

    def rootfinder_options(self) -> dict:
        """Options for ``casadi.rootfinder(..., "newton", ...)``."""
        return self.newton.rootfinder_options()

    def nlpsol_options(self) -> dict:
        """Options for ``casadi.nlpsol(..., "ipopt", ...)`` on the feasibility NLP."""
        return self.ipopt.nlpsol_options()
