"""How much a sensor layout can tell about the tip wrench: the Cramér-Rao bound, before buying it.

For Gaussian noise of standard deviation σ on observations y(w) of the continuum model, the Fisher
information of the wrench is F = JᵀΣ⁻¹J with J = dy/dw along the equilibrium (:mod:`.sensors`), and
no unbiased estimator has a covariance below F⁻¹ (Cramér-Rao). Point sensors whose arc lengths are
unknown contribute only their normal component (the arc length is a nuisance parameter, eliminated by
the Schur complement). Components the layout cannot see get an infinite standard deviation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.checks import check_wrench, real_array
from ..planar.collocation import discretise
from ..planar.solve import solve_beam
from .observations import MAX_SENSORS, SIGMA_MAX, SIGMA_MIN
from .result import WRENCH_NAMES, normal_matrix_inverse, wrench_scales
from .sensors import MeasurementModel

_KINDS = ("points", "curvatures")


@dataclass(frozen=True)
class SensorLayout:
    """A set of identical sensors along the member.

    Parameters
    ----------
    kind : {"points", "curvatures"}
        Centreline points [x, y] (camera, fluoroscope) or curvatures (shape-sensing fibre).
    sigma : float
        Noise standard deviation: mm for points (each coordinate), 1/mm for curvatures.
    count : int
        Number of sensors, evenly spread at s_i = i·S/count, i = 1..count (unless ``s`` is given);
        at most :data:`.observations.MAX_SENSORS`.
    s : tuple of float, optional
        Explicit arc lengths (mm); overrides ``count``.
    s_known : bool
        Points only: whether the arc length of each point is known (marker on the member) or not.
    """

    kind: str
    sigma: float
    count: int = 25
    s: tuple | None = None
    s_known: bool = True

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"sensor kind must be one of {_KINDS}, got {self.kind!r}")
        if (isinstance(self.sigma, bool) or not isinstance(self.sigma, (int, float, np.integer, np.floating))
                or not np.isfinite(self.sigma) or self.sigma <= 0):
            raise ValueError(f"sensor sigma must be a positive number, got {self.sigma!r}")
        if not SIGMA_MIN <= self.sigma <= SIGMA_MAX:
            raise ValueError(f"sensor sigma = {self.sigma:g} is outside [{SIGMA_MIN:g}, {SIGMA_MAX:g}]: its square "
                             "and the covariance would not be normal floating-point numbers")
        if self.s is None and (isinstance(self.count, bool) or not isinstance(self.count, (int, np.integer))
                               or self.count < 1):
            raise ValueError(f"sensor count must be a positive integer, got {self.count!r}")
        n = self.count if self.s is None else (len(self.s) if hasattr(self.s, "__len__") else 1)
        if n > MAX_SENSORS:
            raise ValueError(f"{n} sensors exceed the limit of {MAX_SENSORS} per layout (memory and time grow "
                             "with them)")
        if self.kind == "curvatures" and not self.s_known:
            raise ValueError("curvature sensors sit at known arc lengths (s_known=False is for points)")

    def arc_lengths(self, length: float) -> np.ndarray:
        """Sensor arc lengths (mm) on a member of length S."""
        if self.s is not None:
            s = real_array(self.s, "sensor arc lengths s must be numbers (mm)").ravel()
            if s.size == 0 or not np.isfinite(s).all() or (s < 0).any() or (s > length).any():
                raise ValueError(f"sensor arc lengths must be in [0, {length:g}] mm, got {self.s!r}")
            return s
        return np.arange(1, self.count + 1) * length / self.count

    def with_count(self, count: int) -> SensorLayout:
        """The same sensors, ``count`` of them, evenly spread."""
        return SensorLayout(self.kind, self.sigma, int(count), None, self.s_known)

    def describe(self, with_count: bool = True) -> str:
        """A label such as '25 points, s known, σ = 0.02 mm'."""
        unit = "mm" if self.kind == "points" else "1/mm"
        known = "" if self.kind == "curvatures" else (", s known" if self.s_known else ", s unknown")
        n = self.count if self.s is None else len(self.s)
        return f"{n if with_count else ''} {self.kind}{known}, σ = {self.sigma:g} {unit}".strip()


@dataclass
class Observability:
    """The Cramér-Rao covariance of the wrench for one member, load and sensor set.

    Attributes
    ----------
    covariance : ndarray (3, 3)
        F⁻¹ (inf variance where a component is unobservable).
    fisher : ndarray (3, 3)
        F = JᵀΣ⁻¹J.
    observable : ndarray of bool (3,)
    wrench : ndarray (3,)
    sensors : tuple of SensorLayout
    """

    covariance: np.ndarray
    fisher: np.ndarray
    observable: np.ndarray
    wrench: np.ndarray
    sensors: tuple = field(default=())

    @property
    def std(self) -> np.ndarray:
        """Standard deviations of [fx, fy, m] (N, N, N·mm)."""
        return np.sqrt(np.diag(self.covariance))

    def table(self, load_range=None) -> list[dict]:
        """One row per wrench component: std, and std in percent of ``load_range`` (3,) if given."""
        rows = []
        for j, name in enumerate(WRENCH_NAMES):
            row = {"component": name, "std": float(self.std[j]), "observable": bool(self.observable[j])}
            if load_range is not None:
                row["std_percent_of_range"] = 100.0 * float(self.std[j]) / float(load_range[j])
            rows.append(row)
        return rows


def _layouts(sensors) -> tuple:
    layouts = (sensors,) if isinstance(sensors, SensorLayout) else tuple(sensors)
    if not layouts or not all(isinstance(x, SensorLayout) for x in layouts):
        raise ValueError("sensors must be a SensorLayout or a non-empty sequence of SensorLayout")
    total = sum(x.count if x.s is None else len(x.s) for x in layouts)
    if total > MAX_SENSORS:
        raise ValueError(f"{total} sensors in all exceed the limit of {MAX_SENSORS} (memory and time grow with them)")
    return layouts


def observation_jacobian(beam, solution, sensors, col=None) -> np.ndarray:
    """Whitened Jacobian Σ^(-1/2) dy/dw of all sensors at a continuum solution (rows stacked)."""
    col = col if col is not None else solution.collocation
    rows = []
    for layout in _layouts(sensors):
        s = layout.arc_lengths(beam.length)
        if layout.kind == "points":
            _, J, theta = MeasurementModel(col, s, None).evaluate(solution.z, solution.wrench)
            m = s.size
            J = J / layout.sigma
            if layout.s_known:
                rows.append(J)
            else:  # only the normal component informs the wrench when s is a nuisance parameter
                n = np.column_stack([-np.sin(theta), np.cos(theta)])
                inner = (s > 0) & (s < beam.length)
                normal = n[:, :1] * J[:m] + n[:, 1:] * J[m:]
                rows.append(normal[inner])
                rows.extend([J[:m][~inner], J[m:][~inner]])
        else:
            _, J, _ = MeasurementModel(col, None, s).evaluate(solution.z, solution.wrench)
            rows.append(J / layout.sigma)
    return np.vstack(rows)


def observability(beam, wrench, sensors, mesh=None) -> Observability:
    """Cramér-Rao covariance of the tip wrench for a member, a load and a sensor layout.

    Parameters
    ----------
    beam : Beam
    wrench : array_like (3,)
        The load [fx, fy, m] (N, N, N·mm) at which the bound is evaluated (it depends on the load).
    sensors : SensorLayout or sequence of SensorLayout
        Combined layouts add their information.
    mesh : Mesh, optional

    Returns
    -------
    Observability
        ``.covariance``, ``.std``, ``.observable``, ``.table(load_range)``.
    """
    wrench = check_wrench(wrench, ("fx", "fy", "m"), "(N, N, N·mm)")
    sol = solve_beam(beam, wrench, mesh)
    if not sol.success:
        raise ValueError(f"the continuum model did not solve at wrench {list(wrench)}: {sol.status}")
    layouts = _layouts(sensors)
    J = observation_jacobian(beam, sol, layouts, discretise(beam, mesh))
    cov, observable, _ = normal_matrix_inverse(J, wrench_scales(beam))
    return Observability(cov, J.T @ J, observable, np.asarray(sol.wrench, float), layouts)


def std_against_count(beam, wrench, sensors: SensorLayout, counts, mesh=None) -> np.ndarray:
    """Cramér-Rao standard deviations (len(counts)×3) for evenly spread layouts of each count."""
    return np.array([observability(beam, wrench, sensors.with_count(c), mesh).std for c in counts])


def plot_std_against_count(beam, wrench, layouts, counts=(3, 5, 10, 25, 50, 100), load_range=None,
                           mesh=None, path=None, title=None):
    """Figure: CRB standard deviation of fx, fy, m against the number of sensors, one line per layout.

    With ``load_range`` (3,) the axis is in percent of the load range, otherwise in N and N·mm.
    Returns the matplotlib Figure (saved to ``path`` if given).
    """
    import matplotlib.pyplot as plt

    layouts = _layouts(layouts)
    counts = np.asarray(counts, dtype=int)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    units = ("N", "N", "N·mm")
    for layout in layouts:
        sd = std_against_count(beam, wrench, layout, counts, mesh)
        if load_range is not None:
            sd = 100.0 * sd / np.asarray(load_range, float)[None, :]
        for j, ax in enumerate(axes):
            ax.loglog(counts, np.where(np.isfinite(sd[:, j]), sd[:, j], np.nan), "o-",
                      label=layout.describe(with_count=False))
    for j, ax in enumerate(axes):
        ax.set_xlabel("number of sensors")
        ax.set_ylabel(f"CRB std of {WRENCH_NAMES[j]} " + ("(% of load range)" if load_range is not None
                                                       else f"({units[j]})"))
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    w_text = ", ".join(f"{float(v):g}" for v in np.asarray(wrench, float))
    fig.suptitle(title or f"{beam.name or 'member'}: Cramér-Rao bound at w = ({w_text}) (N, N, N·mm)")
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
