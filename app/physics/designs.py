"""Shaft design parameterisations, design responses and constraint values for optimisation.

Pure physics (no service imports): the optimisation engine (``app.optimisation``) turns a vector
of design variables into a shaft with :class:`Parameterisation.build`, swings it with a shot
simulator, and scores it with :func:`evaluate_design`.

Parameterisations
-----------------
:class:`ThesisTubeParameterisation` (thesis 3.3.5, Table 8, eqs. 3.3-1 to 3.3-6)
    A 44 in steel tube.  The tip 3.8 in and the butt 12 in keep the baseline geometry; over the
    28.2 in between, the outer radius is the average of the 2nd, 3rd and 4th order polynomials
    that pass through the span's two end values and through 1, 2 and 3 interior control points,
    and the wall thickness the average of the 2nd and 3rd order polynomials through 1 and 2
    points: 9 (x, y) points, 18 variables with the Table 8 ranges (inches).  ``x`` runs over the
    span from its butt end (0 in, 12 in from the butt) to its tip end (28.2 in, 3.8 in from the
    tip), the order of the thesis's Table 6 elements.  ``I = pi/4 (Ro^4 - Ri^4)``, ``J = 2 I``,
    ``A = pi (Ro^2 - Ri^2)``; E, G and the density are constant; the mass distribution is
    ``density * A(x)``.
:class:`EIControlParameterisation`
    log EI at control points spread evenly from tip to butt, interpolated linearly or with a
    shape-preserving cubic (PCHIP) in log EI, optionally constrained to stiffen monotonically
    toward the butt.  Mass and balance point are those of the baseline.

Constraint values follow Optuna's convention: ``<= 0`` is feasible; each is scaled by its bound
so that violations of different responses are comparable.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from scipy.interpolate import PchipInterpolator

from app.physics import units
from app.physics.errors import PhysicsInputError
from app.physics.profile import EIProfile

# Thesis 3.3.5: the 44 in shaft, of which the tip 3.8 in and the butt 12 in stay at baseline.
THESIS_LENGTH_IN = 44.0
THESIS_TIP_FIXED_IN = 3.8
THESIS_BUTT_FIXED_IN = 12.0
THESIS_SPAN_IN = THESIS_LENGTH_IN - THESIS_TIP_FIXED_IN - THESIS_BUTT_FIXED_IN  # 28.2 in

# Baseline: a True Temper Dynamic Gold S300-like steel tube.  The outer diameters (0.355 in at
# the tip, 0.600 in at the butt) and the ~130 g weight are the maker's published figures; the
# wall profile is an assumption (steel shafts are thicker-walled toward the tip), chosen so the
# tube weighs about 130 g.  The real shaft steps down in diameter; this baseline tapers smoothly.
BASELINE_TIP_OD_IN = 0.355
BASELINE_BUTT_OD_IN = 0.600
BASELINE_TIP_WALL_IN = 0.0185
BASELINE_BUTT_WALL_IN = 0.0133

# Table 8 ranges (inches): the interior control points' x over the span and y (radius, wall).
TABLE8_RADIUS_RANGE_IN = (0.1, 0.4)
TABLE8_WALL_RANGE_IN = (0.01, 0.03)
TABLE8_RADIUS_X_RANGES_IN = {2: ((8.0, 20.0),), 3: ((6.0, 12.0), (16.0, 22.0)),
                             4: ((2.0, 8.0), (12.0, 16.0), (20.0, 24.0))}
TABLE8_WALL_X_RANGES_IN = {2: ((10.0, 18.0),), 3: ((6.0, 12.0), (16.0, 22.0))}


class DesignError(PhysicsInputError):
    """A design or problem definition that cannot be used; ``field`` names it, ``reason`` says why."""


def _require(ok: bool, field_name: str, reason: str) -> None:
    if not ok:
        raise DesignError(field_name, reason)


@dataclass(frozen=True)
class Material:
    """An isotropic shaft material.

    Parameters
    ----------
    youngs_modulus_pa : float
        E (Pa); steel 200 GPa.
    shear_modulus_pa : float
        G (Pa); steel ``E / (2 (1 + 0.29))`` = 77.5 GPa.
    density_kg_m3 : float
        Density (kg/m^3); steel 7850.
    allowable_stress_pa : float
        Allowable bending stress (Pa) for the stress constraint; 1.0 GPa suits a quenched and
        tempered shaft steel (yield about 1.2-1.4 GPa) with a margin.
    """

    youngs_modulus_pa: float = 200e9
    shear_modulus_pa: float = 200e9 / (2.0 * 1.29)
    density_kg_m3: float = 7850.0
    allowable_stress_pa: float = 1.0e9

    def __post_init__(self) -> None:
        for name in ("youngs_modulus_pa", "shear_modulus_pa", "density_kg_m3", "allowable_stress_pa"):
            v = getattr(self, name)
            _require(isinstance(v, int | float) and math.isfinite(v) and v > 0, name, f"must be > 0, got {v!r}")


STEEL = Material()


@dataclass(frozen=True, eq=False)
class TubeGeometry:
    """A round tube's outer radius and wall thickness along the shaft.

    Parameters
    ----------
    position_m : ndarray
        Stations from the tip (m), strictly increasing, first 0 and last the length.
    outer_radius_m, wall_m : ndarray
        Outer radius Ro and wall thickness t (m) at the stations; ``0 < t < Ro``.
    material : Material
    """

    position_m: np.ndarray
    outer_radius_m: np.ndarray
    wall_m: np.ndarray
    material: Material = STEEL

    def __post_init__(self) -> None:
        x = np.asarray(self.position_m, dtype=float)
        ro = np.asarray(self.outer_radius_m, dtype=float)
        t = np.asarray(self.wall_m, dtype=float)
        _require(x.ndim == 1 and x.size >= 3, "position_m", "needs at least 3 stations")
        _require(ro.shape == x.shape and t.shape == x.shape, "outer_radius_m", "one radius and wall per station")
        _require(bool(np.all(np.diff(x) > 0)) and x[0] == 0.0, "position_m", "must start at 0 and increase")
        _require(bool(np.all(np.isfinite(ro)) and np.all(ro > 0)), "outer_radius_m", "must be finite and > 0")
        _require(bool(np.all(np.isfinite(t)) and np.all(t > 0)), "wall_m", "must be finite and > 0")
        _require(bool(np.all(t < ro)), "wall_m", "the wall must be thinner than the outer radius")
        for name, arr in (("position_m", x), ("outer_radius_m", ro), ("wall_m", t)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def length_m(self) -> float:
        return float(self.position_m[-1])

    @property
    def inner_radius_m(self) -> np.ndarray:
        """Ri = Ro - t (m), thesis 3.3.5."""
        return self.outer_radius_m - self.wall_m

    @property
    def area_m2(self) -> np.ndarray:
        """Cross-section area A = pi (Ro^2 - Ri^2) (m^2), eq. 3.3-6."""
        return math.pi * (self.outer_radius_m**2 - self.inner_radius_m**2)

    @property
    def second_moment_m4(self) -> np.ndarray:
        """I = pi/4 (Ro^4 - Ri^4) (m^4), eq. 3.3-4."""
        return 0.25 * math.pi * (self.outer_radius_m**4 - self.inner_radius_m**4)

    @property
    def polar_moment_m4(self) -> np.ndarray:
        """J = 2 I (m^4), eq. 3.3-5."""
        return 2.0 * self.second_moment_m4

    @property
    def section_modulus_m3(self) -> np.ndarray:
        """Elastic section modulus S = I / Ro (m^3): bending stress is M / S."""
        return self.second_moment_m4 / self.outer_radius_m

    @property
    def ei_nm2(self) -> np.ndarray:
        return self.material.youngs_modulus_pa * self.second_moment_m4

    @property
    def gj_nm2(self) -> np.ndarray:
        return self.material.shear_modulus_pa * self.polar_moment_m4

    @property
    def mass_per_length_kg_per_m(self) -> np.ndarray:
        return self.material.density_kg_m3 * self.area_m2

    def mass_kg(self) -> float:
        """Tube mass (kg): the trapezoidal integral of density * A over the stations."""
        return float(np.trapezoid(self.mass_per_length_kg_per_m, self.position_m))

    def balance_point_m(self) -> float:
        """Centre of mass from the tip (m)."""
        rho = self.mass_per_length_kg_per_m
        return float(np.trapezoid(rho * self.position_m, self.position_m) / np.trapezoid(rho, self.position_m))

    def to_dict(self) -> dict:
        return {"position_mm": [float(v) for v in units.m_to_mm(self.position_m)],
                "outer_radius_mm": [float(v) for v in units.m_to_mm(self.outer_radius_m)],
                "wall_mm": [float(v) for v in units.m_to_mm(self.wall_m)],
                "mass_g": float(units.kg_to_g(self.mass_kg())),
                "balance_point_mm": float(units.m_to_mm(self.balance_point_m()))}


def thesis_stations_m(step_in: float = 1.0) -> np.ndarray:
    """Stations from the tip (m) of the 44 in shaft: every ``step_in`` plus the span ends."""
    _require(0.05 <= step_in <= 4.0, "station_step_in", f"must be within [0.05, 4] in, got {step_in!r}")
    grid = np.arange(0.0, THESIS_LENGTH_IN + 1e-9, step_in)
    edges = [THESIS_TIP_FIXED_IN, THESIS_LENGTH_IN - THESIS_BUTT_FIXED_IN, THESIS_LENGTH_IN]
    return units.in_to_m(np.unique(np.round(np.concatenate([grid, edges]), 9)))


def _baseline_od_and_wall_in(x_from_tip_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Baseline outer diameter and wall (in): parallel tip and butt sections, a linear taper between."""
    tip_end, butt_start = THESIS_TIP_FIXED_IN, THESIS_LENGTH_IN - THESIS_BUTT_FIXED_IN
    s = np.clip((x_from_tip_in - tip_end) / (butt_start - tip_end), 0.0, 1.0)
    od = BASELINE_TIP_OD_IN + s * (BASELINE_BUTT_OD_IN - BASELINE_TIP_OD_IN)
    wall = BASELINE_TIP_WALL_IN + s * (BASELINE_BUTT_WALL_IN - BASELINE_TIP_WALL_IN)
    return od, wall


def baseline_geometry(material: Material = STEEL, station_step_in: float = 1.0) -> TubeGeometry:
    """The Dynamic Gold S300-like baseline tube (see the module constants for the sources).

    Returns
    -------
    TubeGeometry
        44 in long; 0.355 in OD over the tip 3.8 in, 0.600 in OD over the butt 12 in, a linear
        taper between; wall 0.0185 in at the tip to 0.0133 in at the butt (about 130 g of steel).
    """
    x_m = thesis_stations_m(station_step_in)
    od_in, wall_in = _baseline_od_and_wall_in(units.m_to_in(x_m))
    return TubeGeometry(x_m, units.in_to_m(od_in / 2.0), units.in_to_m(wall_in), material)


def polynomial_through(x_points: Sequence[float], y_points: Sequence[float]) -> np.ndarray:
    """Coefficients (highest power first) of the polynomial of degree n-1 through n points.

    Eqs. 3.3-1 to 3.3-3: with the span's two end values fixed, a 2nd order polynomial needs one
    interior point, a 3rd order two and a 4th order three.

    Raises
    ------
    DesignError
        If two points share an x.
    """
    x = np.asarray(x_points, dtype=float)
    y = np.asarray(y_points, dtype=float)
    _require(np.unique(x).size == x.size, "x_points", "control points must have distinct x")
    return np.linalg.solve(np.vander(x), y)


@dataclass(frozen=True)
class DesignVariable:
    """One design variable: its name, bounds and unit."""

    name: str
    low: float
    high: float
    unit: str

    def to_dict(self) -> dict:
        return {"name": self.name, "low": self.low, "high": self.high, "unit": self.unit}


@dataclass(frozen=True, eq=False)
class DesignProfile:
    """A built design: its EI profile plus what the profile cannot carry.

    Attributes
    ----------
    profile : EIProfile
        EI at the stations ("linear" mapping), the tube's mass, and its balance point when a
        linear mass distribution can reproduce it.
    position_m : ndarray
        The stations from the tip (m), same as ``profile.position_mm / 1000``.
    gj_nm2 : ndarray
        Torsional stiffness at the stations (N m^2).
    mass_per_length_kg_per_m : ndarray
        The geometry's own mass distribution at the stations (EIProfile holds only a linear one).
    geometry : TubeGeometry or None
        The tube, for tube parameterisations (stress needs its section modulus).
    clipped : bool
        True when the averaged polynomials left the Table 8 ranges and were clipped to them.
    """

    profile: EIProfile
    position_m: np.ndarray
    gj_nm2: np.ndarray
    mass_per_length_kg_per_m: np.ndarray
    geometry: TubeGeometry | None = None
    clipped: bool = False

    def to_dict(self) -> dict:
        out = {"profile": self.profile.to_dict(),
               "gj_nm2": [float(v) for v in self.gj_nm2],
               "mass_per_length_kg_per_m": [float(v) for v in self.mass_per_length_kg_per_m],
               "clipped": bool(self.clipped)}
        if self.geometry is not None:
            out["geometry"] = self.geometry.to_dict()
        return out


def design_from_geometry(geometry: TubeGeometry, clipped: bool = False) -> DesignProfile:
    """Wrap a tube as a :class:`DesignProfile` (EI "linear" between the stations)."""
    length_mm = float(units.m_to_mm(geometry.length_m))
    bp_mm = float(units.m_to_mm(geometry.balance_point_m()))
    bp_ok = length_mm / 3.0 <= bp_mm <= 2.0 * length_mm / 3.0
    profile = EIProfile(units.m_to_mm(geometry.position_m), geometry.ei_nm2, length_mm, geometry.mass_kg(),
                        bp_mm if bp_ok else None, "linear")
    return DesignProfile(profile, geometry.position_m, geometry.gj_nm2, geometry.mass_per_length_kg_per_m,
                         geometry, clipped)


class Parameterisation(Protocol):
    name: str

    def variables(self) -> tuple[DesignVariable, ...]: ...

    def build(self, values: Mapping[str, float]) -> DesignProfile: ...

    def baseline(self) -> DesignProfile: ...

    def static_constraints(self, values: Mapping[str, float]) -> dict[str, float]: ...


def _values_vector(variables: Sequence[DesignVariable], values: Mapping[str, float]) -> np.ndarray:
    out = []
    for var in variables:
        _require(var.name in values, f"variables.{var.name}", "missing")
        v = values[var.name]
        _require(isinstance(v, int | float) and math.isfinite(v), f"variables.{var.name}", f"not a number: {v!r}")
        _require(var.low - 1e-12 <= v <= var.high + 1e-12, f"variables.{var.name}",
                 f"{v:g} {var.unit} is outside [{var.low:g}, {var.high:g}]")
        out.append(float(v))
    extra = sorted(set(values) - {v.name for v in variables})
    _require(not extra, "variables", f"unknown variables {extra}")
    return np.array(out)


@dataclass(frozen=True)
class ThesisTubeParameterisation:
    """The thesis's 18-variable tube (thesis 3.3.5, Table 8); see the module docstring.

    Parameters
    ----------
    material : Material
    station_step_in : float
        Spacing of the stations at which the geometry is evaluated (in); the thesis used 1 in
        elements over the span (Table 6).
    """

    material: Material = STEEL
    station_step_in: float = 1.0
    name: str = "thesis_tube"

    def variables(self) -> tuple[DesignVariable, ...]:
        out = []
        for kind, ranges, y_range in (("radius", TABLE8_RADIUS_X_RANGES_IN, TABLE8_RADIUS_RANGE_IN),
                                      ("wall", TABLE8_WALL_X_RANGES_IN, TABLE8_WALL_RANGE_IN)):
            for order, xr in ranges.items():
                for k, (lo, hi) in enumerate(xr, start=1):
                    out.append(DesignVariable(f"{kind}_n{order}_x{k}_in", lo, hi, "in"))
                    out.append(DesignVariable(f"{kind}_n{order}_y{k}_in", *y_range, "in"))
        return tuple(out)

    def baseline(self) -> DesignProfile:
        return design_from_geometry(baseline_geometry(self.material, self.station_step_in))

    def baseline_values(self) -> dict[str, float]:
        """The variables whose polynomials pass through the baseline (a taper is linear, so any
        interior point on it reproduces it): control points on the baseline line at mid-range x."""
        out = {}
        for var in self.variables():
            if "_x" in var.name:
                x_in = 0.5 * (var.low + var.high)
                out[var.name] = x_in
                od, wall = _baseline_od_and_wall_in(np.array([THESIS_LENGTH_IN - THESIS_BUTT_FIXED_IN - x_in]))
                y = od[0] / 2.0 if var.name.startswith("radius") else wall[0]
                out[var.name.replace("_x", "_y")] = float(y)
        return out

    def span_curves_in(self, values: Mapping[str, float], x_span_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Averaged radius and wall polynomials (in) at ``x_span_in`` (from the span's butt end).

        Unclipped: eqs. 3.3-1 to 3.3-3 averaged, as in the thesis's MATLAB step.
        """
        _values_vector(self.variables(), values)
        od_ends, wall_ends = _baseline_od_and_wall_in(
            np.array([THESIS_LENGTH_IN - THESIS_BUTT_FIXED_IN, THESIS_TIP_FIXED_IN]))
        curves = []
        for kind, ranges, ends in (("radius", TABLE8_RADIUS_X_RANGES_IN, od_ends / 2.0),
                                   ("wall", TABLE8_WALL_X_RANGES_IN, wall_ends)):
            polys = []
            for order, xr in ranges.items():
                xs = [0.0] + [values[f"{kind}_n{order}_x{k}_in"] for k in range(1, len(xr) + 1)] + [THESIS_SPAN_IN]
                ys = [ends[0]] + [values[f"{kind}_n{order}_y{k}_in"] for k in range(1, len(xr) + 1)] + [ends[1]]
                polys.append(np.polyval(polynomial_through(xs, ys), x_span_in))
            curves.append(np.mean(polys, axis=0))
        return curves[0], curves[1]

    def build(self, values: Mapping[str, float]) -> DesignProfile:
        """The tube of one design: baseline ends, averaged polynomials over the span.

        The curves are clipped to the Table 8 radius and wall ranges (the thesis's "maximum and
        minimum allowable" lines, Figs. 22-23), which also keeps ``t < Ro``.
        """
        base = baseline_geometry(self.material, self.station_step_in)
        x_tip_in = units.m_to_in(base.position_m)
        span_butt_end_in = THESIS_LENGTH_IN - THESIS_BUTT_FIXED_IN
        in_span = (x_tip_in > THESIS_TIP_FIXED_IN + 1e-9) & (x_tip_in < span_butt_end_in - 1e-9)
        r_in, t_in = self.span_curves_in(values, span_butt_end_in - x_tip_in[in_span])
        r_c = np.clip(r_in, *TABLE8_RADIUS_RANGE_IN)
        t_c = np.clip(t_in, *TABLE8_WALL_RANGE_IN)
        clipped = bool(np.any(r_c != r_in) or np.any(t_c != t_in))
        ro = base.outer_radius_m.copy()
        wall = base.wall_m.copy()
        ro[in_span] = units.in_to_m(r_c)
        wall[in_span] = units.in_to_m(t_c)
        return design_from_geometry(TubeGeometry(base.position_m, ro, wall, self.material), clipped)

    def static_constraints(self, values: Mapping[str, float]) -> dict[str, float]:
        return {}

    def to_dict(self) -> dict:
        return {"name": self.name, "station_step_in": self.station_step_in,
                "material": {"youngs_modulus_pa": self.material.youngs_modulus_pa,
                             "shear_modulus_pa": self.material.shear_modulus_pa,
                             "density_kg_m3": self.material.density_kg_m3,
                             "allowable_stress_pa": self.material.allowable_stress_pa}}


INTERPOLATIONS = ("linear", "pchip")


@dataclass(frozen=True)
class EIControlParameterisation:
    """EI at control points directly: variables ``log10_ei_k`` (log10 of N m^2).

    Parameters
    ----------
    n_points : int
        Control points, evenly spaced from the tip (0) to the butt (length), 3 to 20.
    ei_min_nm2, ei_max_nm2 : float
        Bounds of every control point's EI (N m^2).
    interpolation : {"linear", "pchip"}
        Between control points, in log EI: piecewise linear, or PCHIP (C1 and shape-preserving:
        no overshoot between points, the "smoothness" option).
    monotone : bool
        Adds the static constraint that EI does not decrease from tip to butt (the largest drop
        between neighbouring points, in log10, must be <= 0).
    baseline_design : DesignProfile or None
        Source of the mass distribution, GJ and length; the thesis baseline tube when None.
    station_step_in : float
        Spacing of the stations the built profile is tabulated at (in).
    """

    n_points: int = 8
    ei_min_nm2: float = 5.0
    ei_max_nm2: float = 600.0
    interpolation: str = "pchip"
    monotone: bool = True
    station_step_in: float = 1.0
    baseline_design: DesignProfile | None = field(default=None, compare=False)
    name: str = "ei_control_points"

    def __post_init__(self) -> None:
        _require(isinstance(self.n_points, int) and 3 <= self.n_points <= 20, "n_points", "must be 3 to 20")
        _require(0 < self.ei_min_nm2 < self.ei_max_nm2, "ei_max_nm2", "needs 0 < ei_min_nm2 < ei_max_nm2")
        _require(self.interpolation in INTERPOLATIONS, "interpolation", f"must be one of {INTERPOLATIONS}")

    def _base(self) -> DesignProfile:
        if self.baseline_design is not None:
            return self.baseline_design
        return design_from_geometry(baseline_geometry(station_step_in=self.station_step_in))

    def control_positions_m(self) -> np.ndarray:
        return np.linspace(0.0, self._base().profile.length_m, self.n_points)

    def variables(self) -> tuple[DesignVariable, ...]:
        lo, hi = math.log10(self.ei_min_nm2), math.log10(self.ei_max_nm2)
        return tuple(DesignVariable(f"log10_ei_{k}", lo, hi, "log10(N m^2)") for k in range(self.n_points))

    def baseline(self) -> DesignProfile:
        return self._base()

    def baseline_values(self) -> dict[str, float]:
        base = self._base()
        ei = base.profile.ei_at(self.control_positions_m())
        lo, hi = math.log10(self.ei_min_nm2), math.log10(self.ei_max_nm2)
        return {f"log10_ei_{k}": float(np.clip(np.log10(e), lo, hi)) for k, e in enumerate(ei)}

    def build(self, values: Mapping[str, float]) -> DesignProfile:
        log_ei = _values_vector(self.variables(), values)
        base = self._base()
        xc = self.control_positions_m()
        x = base.position_m
        if self.interpolation == "pchip":
            log_at = PchipInterpolator(xc, log_ei)(x)
        else:
            log_at = np.interp(x, xc, log_ei)
        p = base.profile
        profile = EIProfile(p.position_mm, 10.0**log_at, p.length_mm, p.mass_kg, p.balance_point_mm, "linear")
        return DesignProfile(profile, base.position_m, base.gj_nm2, base.mass_per_length_kg_per_m, None, False)

    def static_constraints(self, values: Mapping[str, float]) -> dict[str, float]:
        if not self.monotone:
            return {}
        log_ei = _values_vector(self.variables(), values)
        return {"monotone_ei": float(np.max(log_ei[:-1] - log_ei[1:]))}

    def to_dict(self) -> dict:
        return {"name": self.name, "n_points": self.n_points, "ei_min_nm2": self.ei_min_nm2,
                "ei_max_nm2": self.ei_max_nm2, "interpolation": self.interpolation, "monotone": self.monotone,
                "station_step_in": self.station_step_in}


# --- responses, objectives and constraints ----------------------------------------------------------

# What a shot simulator reports per swing (thesis Table 9 and beyond); units in the names.
SHOT_RESPONSES = ("ball_speed_mph", "launch_deg", "dispersion_deg", "backspin_rpm", "y_rotation_rad_s",
                  "carry_yd", "head_speed_mph", "max_bending_stress_pa")
MAGNITUDE_RESPONSES = ("dispersion_deg", "y_rotation_rad_s")
# Responses of the shaft alone, from its geometry or lab tests.
STATIC_RESPONSES = ("mass_g", "frequency_cpm")
OBJECTIVES = {"backspin_rpm": "minimize", "carry_yd": "maximize", "ball_speed_mph": "maximize",
              "launch_window_deg": "minimize", "max_bending_stress_pa": "minimize", "mass_g": "minimize"}
# The per-swing value that stands for a response in a constraint when the swing set is aggregated
# "worst": the largest excess over the bound.
AGGREGATES = ("mean", "worst")


@dataclass(frozen=True)
class ResponseBound:
    """``lower <= response <= upper`` (either side may be None).

    ``dispersion_deg`` and ``y_rotation_rad_s`` are bounded in magnitude (thesis Table 9: under
    15 deg and 200 rad/s either way).
    """

    response: str
    lower: float | None = None
    upper: float | None = None

    def __post_init__(self) -> None:
        _require(self.response in SHOT_RESPONSES + STATIC_RESPONSES, "constraints.response",
                 f"unknown response {self.response!r}; known: {SHOT_RESPONSES + STATIC_RESPONSES}")
        _require(self.lower is not None or self.upper is not None, f"constraints.{self.response}",
                 "give a lower or an upper bound")
        if self.lower is not None and self.upper is not None:
            _require(self.lower < self.upper, f"constraints.{self.response}", "lower must be below upper")

    def values(self, value: float) -> list[float]:
        """Constraint values (<= 0 feasible), each scaled by its bound's magnitude (at least 1)."""
        if self.response in MAGNITUDE_RESPONSES:
            value = abs(value)
        out = []
        if self.lower is not None:
            out.append((self.lower - value) / max(abs(self.lower), 1.0))
        if self.upper is not None:
            out.append((value - self.upper) / max(abs(self.upper), 1.0))
        return out

    def names(self) -> list[str]:
        out = []
        if self.lower is not None:
            out.append(f"{self.response}>={self.lower:g}")
        if self.upper is not None:
            out.append(f"{self.response}<={self.upper:g}")
        return out


# Thesis Table 9.
THESIS_CONSTRAINTS = (ResponseBound("launch_deg", 7.0, 15.0), ResponseBound("dispersion_deg", None, 15.0),
                      ResponseBound("ball_speed_mph", 140.0, None), ResponseBound("y_rotation_rad_s", None, 200.0))


@dataclass(frozen=True)
class Objective:
    """One objective; ``launch_window_deg`` is the distance of the launch from ``window_deg``."""

    name: str
    window_deg: tuple[float, float] = (9.0, 11.0)

    def __post_init__(self) -> None:
        _require(self.name in OBJECTIVES, "objectives", f"unknown objective {self.name!r}; known: {sorted(OBJECTIVES)}")
        _require(self.window_deg[0] < self.window_deg[1], "objectives.window_deg", "low must be below high")

    @property
    def direction(self) -> str:
        return OBJECTIVES[self.name]

    def value(self, responses: Mapping[str, float]) -> float:
        if self.name == "launch_window_deg":
            launch = responses["launch_deg"]
            lo, hi = self.window_deg
            return float(max(lo - launch, 0.0, launch - hi))
        return float(responses[self.name])


@dataclass(frozen=True)
class FrequencyBand:
    """A flex band: the zonal frequency at ``cantilever_mm`` with ``tip_mass_g`` within [min, max] cpm."""

    min_cpm: float
    max_cpm: float
    cantilever_mm: float = 991.0
    tip_mass_g: float = 200.0

    def __post_init__(self) -> None:
        _require(0 < self.min_cpm < self.max_cpm, "frequency_band", "needs 0 < min_cpm < max_cpm")


ShotSimulator = Callable[[DesignProfile, Any], Mapping[str, float]]


@dataclass(frozen=True)
class DesignProblem:
    """What to vary, what to swing it with, and how to score it.

    Parameters
    ----------
    parameterisation : ThesisTubeParameterisation or EIControlParameterisation
    swings : sequence
        Swing settings handed to the shot simulator, one shot each (robust design: several).
    simulate : callable
        ``simulate(design, swing) -> {response: value}`` with at least the :data:`SHOT_RESPONSES`
        the objectives and constraints use.
    objectives : tuple of Objective
        One (single-objective) or several (Pareto).
    constraints : tuple of ResponseBound
        Thesis Table 9 by default.
    aggregate : {"mean", "worst"}
        Over the swings: the mean response, or the worst case (largest constraint value, worst
        objective value).
    max_stress_pa : float or None
        Bending-stress constraint: the swings' peak bending stress must stay below this (Pa).
    frequency_band : FrequencyBand or None
    """

    parameterisation: Any
    swings: tuple
    simulate: ShotSimulator
    objectives: tuple[Objective, ...] = (Objective("backspin_rpm"),)
    constraints: tuple[ResponseBound, ...] = THESIS_CONSTRAINTS
    aggregate: str = "mean"
    max_stress_pa: float | None = None
    frequency_band: FrequencyBand | None = None

    def __post_init__(self) -> None:
        _require(len(self.swings) >= 1, "swings", "at least one swing")
        _require(len(self.objectives) >= 1, "objectives", "at least one objective")
        _require(self.aggregate in AGGREGATES, "aggregate", f"must be one of {AGGREGATES}")
        names = [o.name for o in self.objectives]
        _require(len(set(names)) == len(names), "objectives", "an objective is listed twice")
        if self.max_stress_pa is not None:
            _require(self.max_stress_pa > 0, "max_stress_mpa", "must be > 0")

    @property
    def directions(self) -> list[str]:
        return [o.direction for o in self.objectives]

    def constraint_names(self) -> list[str]:
        names = [n for b in self.constraints for n in b.names()]
        if self.max_stress_pa is not None:
            names.append(f"max_bending_stress_pa<={self.max_stress_pa:g}")
        if self.frequency_band is not None:
            names += [f"frequency_cpm>={self.frequency_band.min_cpm:g}", f"frequency_cpm<={self.frequency_band.max_cpm:g}"]
        if isinstance(self.parameterisation, EIControlParameterisation) and self.parameterisation.monotone:
            names.append("monotone_ei")
        return names


def max_bending_stress_pa(design: DesignProfile, x_m: np.ndarray, moment_nm: np.ndarray) -> float:
    """Peak bending stress ``|M| Ro / I`` (Pa) over stations ``x_m`` (from the tip) and time.

    Parameters
    ----------
    design : DesignProfile
        Must carry a tube geometry (the section modulus needs Ro and I).
    x_m : array_like, shape (n,)
        Where the bending moment is known (m from the tip).
    moment_nm : array_like, shape (..., n)
        Bending moment magnitude (N m) at those stations, for any number of time steps.
    """
    _require(design.geometry is not None, "max_stress_mpa", "needs a tube parameterisation (Ro and I)")
    geo = design.geometry
    s = np.interp(np.asarray(x_m, dtype=float), geo.position_m, geo.section_modulus_m3)
    return float(np.max(np.abs(np.asarray(moment_nm, dtype=float)) / s))


def frequency_cpm(design: DesignProfile, band: FrequencyBand) -> float:
    """Zonal frequency (cpm) of the design for a flex band (app.physics.labtests)."""
    from app.physics.labtests import zonal_frequencies

    (res,) = zonal_frequencies(design.profile, cantilever_mm=(band.cantilever_mm,),
                               tip_mass_kg=units.g_to_kg(band.tip_mass_g))
    return float(res.cpm)


@dataclass
class DesignEvaluation:
    """Everything one design evaluation produced.

    Attributes
    ----------
    variables : dict
        The design variables.
    design : DesignProfile
    responses : dict
        Aggregated responses (the mean over swings) plus static ones (``mass_g``, ``frequency_cpm``).
    per_swing : list of dict
        The simulator's responses for each swing.
    constraint_values : list of float
        In :meth:`DesignProblem.constraint_names` order, ``<= 0`` feasible.
    objective_values : list of float
        In the problem's objective order.
    """

    variables: dict[str, float]
    design: DesignProfile
    responses: dict[str, float]
    per_swing: list[dict[str, float]]
    constraint_values: list[float]
    constraint_names: list[str]
    objective_values: list[float]

    @property
    def feasible(self) -> bool:
        return all(c <= 0.0 for c in self.constraint_values)

    def to_dict(self) -> dict:
        return {"variables": dict(self.variables), "design": self.design.to_dict(),
                "responses": _clean(self.responses), "per_swing": [_clean(r) for r in self.per_swing],
                "constraints": dict(zip(self.constraint_names, self.constraint_values, strict=True)),
                "objective_values": [float(v) for v in self.objective_values], "feasible": self.feasible}


def _clean(d: Mapping[str, Any]) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, int | float | np.floating):
            v = float(v)
            out[k] = v if math.isfinite(v) else None
    return out


def score(problem: DesignProblem, per_swing: Sequence[Mapping[str, float]],
          static: Mapping[str, float]) -> tuple[dict[str, float], list[float], list[float]]:
    """Aggregate per-swing responses into (responses, constraint values, objective values).

    ``static`` holds the shaft-only responses (``mass_g``, ``frequency_cpm``, ``monotone_ei``).
    """
    _require(len(per_swing) == len(problem.swings), "swings", "one response set per swing")
    keys = set.intersection(*(set(r) for r in per_swing))
    responses = {k: float(np.mean([r[k] for r in per_swing])) for k in sorted(keys)}
    responses.update({k: float(v) for k, v in static.items() if k in STATIC_RESPONSES})

    def per_swing_constraints(r: Mapping[str, float]) -> list[float]:
        merged = {**r, **static}
        vals = []
        for b in problem.constraints:
            _require(b.response in merged, "constraints.response", f"the simulator did not report {b.response}")
            vals += b.values(merged[b.response])
        if problem.max_stress_pa is not None:
            vals.append((merged["max_bending_stress_pa"] - problem.max_stress_pa) / problem.max_stress_pa)
        return vals

    matrix = np.array([per_swing_constraints(r) for r in per_swing]).reshape(len(per_swing), -1)
    cons = list(matrix.max(axis=0) if problem.aggregate == "worst" else matrix.mean(axis=0))
    if problem.frequency_band is not None:
        band = problem.frequency_band
        f = static["frequency_cpm"]
        cons += [(band.min_cpm - f) / band.min_cpm, (f - band.max_cpm) / band.max_cpm]
    if "monotone_ei" in static:
        cons.append(float(static["monotone_ei"]))

    objectives = []
    for obj in problem.objectives:
        vals = [obj.value({**r, **static}) for r in per_swing]
        if problem.aggregate == "worst":
            objectives.append(max(vals) if obj.direction == "minimize" else min(vals))
        else:
            objectives.append(float(np.mean(vals)))
    return responses, [float(c) for c in cons], [float(o) for o in objectives]


def evaluate_design(variables: Mapping[str, float], problem: DesignProblem,
                    design: DesignProfile | None = None) -> DesignEvaluation:
    """Build a design, swing it once per swing of the problem, and score it.

    Parameters
    ----------
    variables : mapping
        Design variables (:meth:`Parameterisation.variables`); ignored when ``design`` is given.
    problem : DesignProblem
    design : DesignProfile, optional
        An already-built design (e.g. the baseline) to score instead of building one.

    Returns
    -------
    DesignEvaluation
        Constraint values follow Optuna's ``<= 0`` feasible convention.
    """
    par = problem.parameterisation
    if design is None:
        design = par.build(variables)
        static = dict(par.static_constraints(variables))
    else:
        static = {}
    static["mass_g"] = float(units.kg_to_g(design.profile.mass_kg))
    if problem.frequency_band is not None:
        static["frequency_cpm"] = frequency_cpm(design, problem.frequency_band)
    per_swing = [dict(problem.simulate(design, swing)) for swing in problem.swings]
    responses, cons, objs = score(problem, per_swing, static)
    if isinstance(par, EIControlParameterisation) and par.monotone and "monotone_ei" not in static:
        cons.append(0.0)  # an explicitly given design (the baseline) is not held to the variable constraint
    return DesignEvaluation(dict(variables), design, responses, per_swing, cons, problem.constraint_names(), objs)


# --- the swing robot as the shot simulator ------------------------------------------------------------

@dataclass(frozen=True)
class ShotSetting:
    """One robot swing of a problem: the tuned robot and the shot model options.

    ``robot`` is an :class:`app.physics.swing.robot.RobotSwing` tuned once, on the baseline shaft, to
    ``head_speed_mph`` (:func:`app.physics.swing.shot.tune_swing`): every design is then swung by
    the same robot, as the thesis's fixed load curves swing every design (3.2.4).
    """

    robot: Any
    options: Any
    head_speed_mph: float
    with_stress: bool = False


def torque_deg_of(design: DesignProfile, grip_from_butt_m: float) -> float:
    """Twist (deg) of the mounted length (hands to tip) under 1 ft-lbf: ``T int dx / GJ(x)``.

    The swing model takes torsion as one torque figure (app.physics.swing.club.gj_from_torque_deg);
    this is the figure equivalent to the design's own GJ distribution (J = 2 I, eq. 3.3-5).
    """
    x = design.position_m
    mounted = x <= design.profile.length_m - grip_from_butt_m + 1e-12
    compliance = float(np.trapezoid(1.0 / design.gj_nm2[mounted], x[mounted]))
    return math.degrees(units.NM_PER_FT_LBF * compliance)


def hands_moment_stress_pa(design: DesignProfile, peak_moment_at_hands_nm: float, grip_from_butt_m: float) -> float:
    """Peak bending stress (Pa) along the free shaft from the peak moment at the hands.

    The swing reports the bending moment at the hands only; along the free length the moment is
    taken as that of a tip load, ``M(x) = M_hands x / x_hands`` (x from the tip), the dominant
    loading near impact (the head's inertia at the tip, physics-notes 4 and 7).  Stress is
    ``M(x) / S(x)`` with the tube's section modulus.
    """
    x_hands = design.profile.length_m - grip_from_butt_m
    x = design.position_m[design.position_m <= x_hands + 1e-12]
    return max_bending_stress_pa(design, x, abs(peak_moment_at_hands_nm) * x / x_hands)


def swing_shot_responses(design: DesignProfile, setting: ShotSetting) -> dict[str, float]:
    """Swing the design on the robot; impact and flight; the responses of thesis Table 9 and more.

    Returns
    -------
    dict
        ``ball_speed_mph``, ``launch_deg``, ``dispersion_deg``, ``y_rotation_rad_s`` and
        ``backspin_rpm`` by thesis eqs. 3.3-7 to 3.3-10 (impact module's thesis axes),
        ``carry_yd``, ``head_speed_mph``, ``dynamic_loft_deg``, ``attack_deg``, ``torque_deg``, and
        ``max_bending_stress_pa`` when the setting asks for it.
    """
    from dataclasses import replace

    from app.physics.swing.shot import simulate_shot

    grip_m = units.mm_to_m(setting.options.grip_from_butt_mm)
    torque = min(max(torque_deg_of(design, grip_m), 0.5), 15.0)
    options = replace(setting.options, torque_deg=torque, record_history=setting.with_stress)
    shot = simulate_shot(design.profile, setting.robot, options=options)
    q = shot.launch.thesis_quantities()
    out = {"ball_speed_mph": q["velocity_magnitude_mph"], "launch_deg": q["launch_angle_deg"],
           "dispersion_deg": q["dispersion_angle_deg"], "y_rotation_rad_s": float(q["y_rot_rad_s"]),
           "backspin_rpm": float(units.rad_s_to_rpm(q["backspin_rad_s"])),
           "carry_yd": float(units.m_to_yd(shot.flight.carry_m)),
           "head_speed_mph": float(units.mps_to_mph(shot.swing_impact.head_speed_m_s)),
           "dynamic_loft_deg": float(shot.swing_impact.dynamic_loft_deg),
           "attack_deg": float(shot.swing_impact.attack_deg), "torque_deg": float(torque)}
    if setting.with_stress:
        h = shot.history
        peak = float(np.max(np.hypot(np.asarray(h.lead_moment_nm), np.asarray(h.toe_moment_nm))))
        out["peak_moment_at_hands_nm"] = peak
        out["max_bending_stress_pa"] = hands_moment_stress_pa(design, peak, grip_m)
    return {k: float(v) for k, v in out.items()}


def tune_settings(baseline: DesignProfile, swings: Sequence[Mapping[str, Any]], with_stress: bool) -> list[ShotSetting]:
    """Tune the robot once per swing on the baseline shaft (head speed, and in-line club at impact).

    Each swing mapping has ``head_speed_mph``, optional ``downswing_s`` and ``time_step_ms``.
    """
    from dataclasses import replace

    from app.physics.swing.robot import RobotSwing
    from app.physics.swing.shot import ShotOptions, tune_swing

    out = []
    for sw in swings:
        robot = RobotSwing(dt_s=float(sw.get("time_step_ms") or 1.0) * 1e-3)
        if sw.get("downswing_s") is not None:
            robot = replace(robot, downswing_time_s=float(sw["downswing_s"]))
        options = ShotOptions(record_history=False)
        options = replace(options, torque_deg=min(max(torque_deg_of(baseline, units.mm_to_m(options.grip_from_butt_mm)),
                                                      0.5), 15.0))
        tuned = tune_swing(baseline.profile, robot, head_speed_mph=float(sw["head_speed_mph"]), options=options)
        out.append(ShotSetting(tuned, options, float(sw["head_speed_mph"]), with_stress))
    return out


def setting_to_dict(setting: ShotSetting) -> dict:
    from dataclasses import asdict

    return {"robot": setting.robot.to_dict(), "options": asdict(setting.options),
            "head_speed_mph": setting.head_speed_mph, "with_stress": setting.with_stress}


def setting_from_dict(d: Mapping[str, Any]) -> ShotSetting:
    from app.physics.swing.robot import RobotSwing
    from app.physics.swing.shot import ShotOptions

    robot = dict(d["robot"])
    for name in ("arm_moment_nm", "wrist_moment_nm", "roll_moment_nm"):
        robot[name] = tuple(tuple(p) for p in robot[name])
    return ShotSetting(RobotSwing(**robot), ShotOptions(**d["options"]), float(d["head_speed_mph"]),
                       bool(d["with_stress"]))
