"""Three-dimensional golf-ball flight: drag, Magnus lift, spin decay, air and wind.

Frame (used by the whole swing package): ``x`` along the target line, ``y`` to the left of it as
seen from behind the ball, ``z`` up; the ball starts at the origin.  Reported lateral offsets and
spin axes use the launch-monitor sign, positive to the right.

Forces (physics-notes.md section 6): drag ``0.5 rho A V^2 Cd`` against the air-relative velocity,
lift ``0.5 rho A V^2 Cl`` along ``w_hat x v``; spin factor ``S = r w / V``; Reynolds number
``Re = V D / nu``.  The spin axis keeps its direction in space (the ball is a gyroscope); its rate
decays by the coefficient set's law.  The coefficient sets are data, in
``app/physics/data/flight_coefficients.json``, each with its source.

The integrator is a fixed-step classical Runge-Kutta scheme on plain floats (a flight is a few
hundred steps, so numpy's per-call cost would dominate), with the landing found on the cubic Hermite
interpolant of the last step.  ``bench/bench_swing.py`` compares it with ``solve_ivp``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from app.physics import units
from app.physics.errors import PhysicsInputError

GRAVITY_M_S2 = 9.80665
BALL_MASS_KG = 0.04593  # Rules of Golf maximum (physics-notes 5)
BALL_DIAMETER_M = 0.04267  # Rules of Golf minimum (physics-notes 5)
R_DRY_AIR_J_KG_K = 287.058
R_WATER_VAPOUR_J_KG_K = 461.495
SEA_LEVEL_PRESSURE_PA = 101325.0

_DATA_DIR = Path(__file__).with_name("data")
DEFAULT_COEFFICIENT_SET = "shaftlab_tour_fit"  # tuned to the PGA rows; see its "adjustment"


class FlightInputError(PhysicsInputError):
    """Bad flight input; ``field`` names the offending input and ``reason`` says why."""


def _require(ok: bool, field_name: str, reason: str) -> None:
    if not ok:
        raise FlightInputError(field_name, reason)


def _finite(x: float) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


# --------------------------------------------------------------------------------------------
# Air
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AirConditions:
    """Still-air state and a uniform wind.

    Parameters
    ----------
    temperature_c : float
        Air temperature, deg C.
    altitude_m : float
        Site altitude above sea level, m; sets the pressure when ``pressure_pa`` is None
        (ISA troposphere, ``p = p0 (1 - 2.25577e-5 h)^5.25588``).
    pressure_pa : float or None
        Station pressure, Pa; overrides the altitude.
    relative_humidity_pct : float
        Relative humidity, 0-100 %; moist air is lighter (partial pressures, Magnus saturation law).
    wind_mph : float
        Wind speed, mph, uniform with height.
    wind_toward_deg : float
        Direction the wind blows *toward*, from the target line, positive to the right:
        0 = straight downwind (helping), 180 = into the face, 90 = left-to-right.
    """

    temperature_c: float = 15.0
    altitude_m: float = 0.0
    pressure_pa: float | None = None
    relative_humidity_pct: float = 0.0
    wind_mph: float = 0.0
    wind_toward_deg: float = 0.0

    def __post_init__(self) -> None:
        _require(_finite(self.temperature_c) and -60.0 <= self.temperature_c <= 60.0,
                 "temperature_c", "must be a finite number between -60 and 60 deg C")
        _require(_finite(self.altitude_m) and -500.0 <= self.altitude_m <= 6000.0,
                 "altitude_m", "must be between -500 and 6000 m")
        if self.pressure_pa is not None:
            _require(_finite(self.pressure_pa) and 30000.0 <= self.pressure_pa <= 110000.0,
                     "pressure_pa", "must be between 30000 and 110000 Pa")
        _require(_finite(self.relative_humidity_pct) and 0.0 <= self.relative_humidity_pct <= 100.0,
                 "relative_humidity_pct", "must be between 0 and 100 %")
        _require(_finite(self.wind_mph) and 0.0 <= self.wind_mph <= 60.0,
                 "wind_mph", "must be between 0 and 60 mph")
        _require(_finite(self.wind_toward_deg), "wind_toward_deg", "must be a finite number")

    @property
    def station_pressure_pa(self) -> float:
        if self.pressure_pa is not None:
            return float(self.pressure_pa)
        return SEA_LEVEL_PRESSURE_PA * (1.0 - 2.25577e-5 * self.altitude_m) ** 5.25588

    @property
    def density_kg_m3(self) -> float:
        """Moist-air density, kg/m^3 (1.225 at 15 C, sea level, dry)."""
        t_k = self.temperature_c + 273.15
        # Magnus form of the saturation vapour pressure over water (Alduchov & Eskridge 1996).
        p_sat = 610.94 * math.exp(17.625 * self.temperature_c / (self.temperature_c + 243.04))
        p_v = self.relative_humidity_pct / 100.0 * p_sat
        p_d = self.station_pressure_pa - p_v
        return p_d / (R_DRY_AIR_J_KG_K * t_k) + p_v / (R_WATER_VAPOUR_J_KG_K * t_k)

    @property
    def kinematic_viscosity_m2_s(self) -> float:
        """Sutherland's law for the dynamic viscosity over the density, m^2/s."""
        t_k = self.temperature_c + 273.15
        mu = 1.716e-5 * (t_k / 273.15) ** 1.5 * (273.15 + 110.4) / (t_k + 110.4)
        return mu / self.density_kg_m3

    @property
    def wind_velocity_m_s(self) -> tuple[float, float, float]:
        w = units.mph_to_mps(self.wind_mph)
        a = math.radians(self.wind_toward_deg)
        # Positive angles point right of the target line, i.e. towards -y.
        return (w * math.cos(a), -w * math.sin(a), 0.0)


# --------------------------------------------------------------------------------------------
# Coefficients
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CoefficientSet:
    """One aerodynamic coefficient set read from ``data/flight_coefficients.json``.

    Drag forms: ``linear_spin`` ``Cd = cd0 + cd_spin S``; ``linear_spin_crisis`` the same above
    ``re_high``, ``cd_low`` below ``re_low`` and linear in Re between (the drag crisis);
    ``quadratic_re`` ``Cd = c0 Re^2 + c1 Re + c2`` with one coefficient triple below ``re_split``
    (``low``) and one above (``high``).
    Lift forms: ``power`` ``Cl = a S^b``; ``saturating`` ``Cl = cl_max k S / (1 + k S)``;
    ``quadratic`` ``Cl = c2 S^2 + c1 S``.
    Spin decay: ``smits`` ``dw/dt = -k (V / r) w``; ``exponential`` ``dw/dt = -rate w``.
    """

    name: str
    source: str
    adjustment: str
    drag: dict
    lift: dict
    spin_decay: dict

    def cd(self, s: float, re: float) -> float:
        d = self.drag
        if d["form"] == "quadratic_re":
            lo = re <= d["re_split"]
            c = d["low"] if lo else d["high"]
            return c[0] * re * re + c[1] * re + c[2]
        cd_high = d["cd0"] + d["cd_spin"] * s
        if d["form"] == "linear_spin" or re >= d["re_high"]:
            return cd_high
        if re <= d["re_low"]:
            return d["cd_low"]
        f = (re - d["re_low"]) / (d["re_high"] - d["re_low"])
        return d["cd_low"] + f * (cd_high - d["cd_low"])

    def fast_functions(self):
        """``(cd(s, re), cl(s))`` with the constants bound, for the integrator's inner loop."""
        d, lf = self.drag, self.lift
        if d["form"] == "quadratic_re":
            split, lo, hi = d["re_split"], tuple(d["low"]), tuple(d["high"])

            def cd(s, re):
                c = lo if re <= split else hi
                return c[0] * re * re + c[1] * re + c[2]
        elif d["form"] == "linear_spin":
            cd0, cds = d["cd0"], d["cd_spin"]

            def cd(s, re):
                return cd0 + cds * s
        else:
            cd0, cds, re_hi, re_lo, cd_lo = d["cd0"], d["cd_spin"], d["re_high"], d["re_low"], d["cd_low"]

            def cd(s, re):
                if re >= re_hi:
                    return cd0 + cds * s
                if re <= re_lo:
                    return cd_lo
                return cd_lo + (re - re_lo) / (re_hi - re_lo) * (cd0 + cds * s - cd_lo)
        if lf["form"] == "power":
            a, b = lf["a"], lf["b"]

            def cl(s):
                return a * s**b if s > 0.0 else 0.0
        elif lf["form"] == "quadratic":
            c2, c1 = lf["c2"], lf["c1"]

            def cl(s):
                return c2 * s * s + c1 * s if s > 0.0 else 0.0
        else:
            clmax, k = lf["cl_max"], lf["k"]

            def cl(s):
                return clmax * k * s / (1.0 + k * s) if s > 0.0 else 0.0
        return cd, cl

    def cl(self, s: float) -> float:
        lf = self.lift
        if s <= 0.0:
            return 0.0
        if lf["form"] == "power":
            return lf["a"] * s ** lf["b"]
        if lf["form"] == "quadratic":
            return lf["c2"] * s * s + lf["c1"] * s
        return lf["cl_max"] * lf["k"] * s / (1.0 + lf["k"] * s)


_DRAG_FORMS = {"linear_spin": ("cd0", "cd_spin"),
               "linear_spin_crisis": ("cd0", "cd_spin", "re_high", "re_low", "cd_low"),
               "quadratic_re": ("re_split",)}
_LIFT_FORMS = {"power": ("a", "b"), "saturating": ("cl_max", "k"), "quadratic": ("c2", "c1")}
_DECAY_FORMS = {"smits": ("k",), "exponential": ("rate_per_s",)}


def _check_form(name: str, part: str, spec: dict, forms: dict) -> None:
    form = spec.get("form")
    if form not in forms:
        raise FlightInputError(f"coefficients.{name}.{part}.form", f"must be one of {sorted(forms)}")
    for key in forms[form]:
        if not _finite(spec.get(key)):
            raise FlightInputError(f"coefficients.{name}.{part}.{key}", "must be a finite number")
    if form == "quadratic_re":
        for key in ("low", "high"):
            c = spec.get(key)
            if not (isinstance(c, list) and len(c) == 3 and all(_finite(x) for x in c)):
                raise FlightInputError(f"coefficients.{name}.{part}.{key}", "must be three finite numbers")


@lru_cache(maxsize=1)
def _coefficient_file() -> dict:
    return json.loads((_DATA_DIR / "flight_coefficients.json").read_text(encoding="utf-8"))


def coefficient_set_names() -> list[str]:
    """Names of the coefficient sets in the data file."""
    return sorted(k for k in _coefficient_file() if not k.startswith("_"))


@lru_cache(maxsize=16)
def load_coefficient_set(name: str = DEFAULT_COEFFICIENT_SET) -> CoefficientSet:
    """Return the named coefficient set, checked.

    Raises
    ------
    FlightInputError
        Unknown name or a malformed entry.
    """
    data = _coefficient_file()
    if name.startswith("_") or name not in data:
        raise FlightInputError("coefficient_set", f"unknown set {name!r}; known: {coefficient_set_names()}")
    spec = data[name]
    _check_form(name, "drag", spec["drag"], _DRAG_FORMS)
    _check_form(name, "lift", spec["lift"], _LIFT_FORMS)
    _check_form(name, "spin_decay", spec["spin_decay"], _DECAY_FORMS)
    return CoefficientSet(name=name, source=spec["source"], adjustment=spec.get("adjustment", "none"),
                          drag=dict(spec["drag"]), lift=dict(spec["lift"]),
                          spin_decay=dict(spec["spin_decay"]))


# --------------------------------------------------------------------------------------------
# Launch and result
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Launch:
    """Ball launch conditions in launch-monitor terms.

    Parameters
    ----------
    ball_speed_mph : float
        Ball speed, mph.
    launch_deg : float
        Vertical launch angle above the horizontal, deg.
    spin_rpm : float
        Total spin rate, rpm (>= 0).
    spin_axis_deg : float
        Tilt of the spin axis, deg, positive to the right (a fade / slice for a right-hander).
    direction_deg : float
        Horizontal launch direction from the target line, deg, positive to the right.
    """

    ball_speed_mph: float
    launch_deg: float
    spin_rpm: float
    spin_axis_deg: float = 0.0
    direction_deg: float = 0.0

    def __post_init__(self) -> None:
        _require(_finite(self.ball_speed_mph) and 1.0 <= self.ball_speed_mph <= 250.0,
                 "ball_speed_mph", "must be between 1 and 250 mph")
        _require(_finite(self.launch_deg) and -30.0 <= self.launch_deg <= 80.0,
                 "launch_deg", "must be between -30 and 80 deg")
        _require(_finite(self.spin_rpm) and 0.0 <= self.spin_rpm <= 15000.0,
                 "spin_rpm", "must be between 0 and 15000 rpm")
        _require(_finite(self.spin_axis_deg) and -90.0 <= self.spin_axis_deg <= 90.0,
                 "spin_axis_deg", "must be between -90 and 90 deg")
        _require(_finite(self.direction_deg) and -90.0 <= self.direction_deg <= 90.0,
                 "direction_deg", "must be between -90 and 90 deg")

    def state(self) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
        """Velocity (m/s), unit spin axis and spin rate (rad/s) in the flight frame.

        Backspin about the axis pointing to the golfer's right of the velocity gives upward lift;
        a positive spin-axis tilt turns the lift to the right.
        """
        v = units.mph_to_mps(self.ball_speed_mph)
        la, dr, ax = (math.radians(a) for a in (self.launch_deg, self.direction_deg, self.spin_axis_deg))
        ch, sh = math.cos(dr), -math.sin(dr)  # heading unit (x, y); right is -y
        vel = (v * math.cos(la) * ch, v * math.cos(la) * sh, v * math.sin(la))
        # Axis perpendicular to the launch velocity: start from 'right' and tilt it by the axis angle.
        right = (sh, -ch, 0.0)
        up_perp = (-math.sin(la) * ch, -math.sin(la) * sh, math.cos(la))
        axis = tuple(math.cos(ax) * r - math.sin(ax) * u for r, u in zip(right, up_perp, strict=True))
        return vel, axis, units.rpm_to_rad_s(self.spin_rpm)


@dataclass(frozen=True)
class Ball:
    """Ball mass (kg) and diameter (m); defaults are the Rules of Golf limits."""

    mass_kg: float = BALL_MASS_KG
    diameter_m: float = BALL_DIAMETER_M

    def __post_init__(self) -> None:
        _require(_finite(self.mass_kg) and 0.02 <= self.mass_kg <= 0.1, "mass_kg", "must be 0.02-0.1 kg")
        _require(_finite(self.diameter_m) and 0.03 <= self.diameter_m <= 0.06,
                 "diameter_m", "must be 0.03-0.06 m")

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def area_m2(self) -> float:
        return math.pi * self.radius_m**2


@dataclass
class FlightResult:
    """Carry-point figures and the sampled trajectory (flight frame, SI inside)."""

    carry_m: float
    apex_m: float
    land_angle_deg: float
    flight_time_s: float
    lateral_m: float  # positive right of the target line
    land_speed_m_s: float
    land_spin_rad_s: float
    coefficient_set: str
    t_s: list[float] = field(repr=False, default_factory=list)
    x_m: list[float] = field(repr=False, default_factory=list)
    y_m: list[float] = field(repr=False, default_factory=list)
    z_m: list[float] = field(repr=False, default_factory=list)

    def to_dict(self) -> dict:
        return {
            "carry_yd": units.m_to_yd(self.carry_m),
            "apex_yd": units.m_to_yd(self.apex_m),
            "land_angle_deg": self.land_angle_deg,
            "flight_time_s": self.flight_time_s,
            "lateral_yd": units.m_to_yd(self.lateral_m) + 0.0,
            "land_speed_mph": units.mps_to_mph(self.land_speed_m_s),
            "land_spin_rpm": units.rad_s_to_rpm(self.land_spin_rad_s),
            "coefficient_set": self.coefficient_set,
            "trajectory": {
                "t_s": list(self.t_s),
                "downrange_yd": [units.m_to_yd(x) for x in self.x_m],
                "right_yd": [-units.m_to_yd(y) for y in self.y_m],
                "height_yd": [units.m_to_yd(z) for z in self.z_m],
            },
        }


# --------------------------------------------------------------------------------------------
# Equations of motion
# --------------------------------------------------------------------------------------------


def make_derivative(coeffs: CoefficientSet, air: AirConditions, ball: Ball, axis):
    """Return ``f(state) -> dstate`` for ``state = [x, y, z, vx, vy, vz, w]`` (SI, w in rad/s).

    Built once per flight so the inner loop touches only local floats.  Also used by the
    ``solve_ivp`` reference in the tests and the bench.
    """
    rho = air.density_kg_m3
    nu = air.kinematic_viscosity_m2_s
    k_force = 0.5 * rho * ball.area_m2 / ball.mass_kg
    r = ball.radius_m
    d = ball.diameter_m
    wx_air, wy_air, wz_air = air.wind_velocity_m_s
    ax, ay, az = axis
    cd, cl = coeffs.fast_functions()
    decay = coeffs.spin_decay
    smits = decay["form"] == "smits"
    decay_k = decay["k"] if smits else decay["rate_per_s"]
    g = GRAVITY_M_S2

    def f(s):
        vx = s[3] - wx_air
        vy = s[4] - wy_air
        vz = s[5] - wz_air
        w = s[6]
        v = math.sqrt(vx * vx + vy * vy + vz * vz)
        if v < 1e-9:
            return [s[3], s[4], s[5], 0.0, 0.0, -g, 0.0]
        spin_factor = r * w / v
        c_d = cd(spin_factor, v * d / nu)
        c_l = cl(spin_factor)
        # w_hat x v_rel, then scaled to magnitude v so that the lift is 0.5 rho A V^2 Cl.
        lx = ay * vz - az * vy
        ly = az * vx - ax * vz
        lz = ax * vy - ay * vx
        ln = math.sqrt(lx * lx + ly * ly + lz * lz)
        lift = k_force * v * c_l * (v / ln) if ln > 1e-12 else 0.0
        drag = k_force * v * c_d
        dw = -decay_k * (v / r) * w if smits else -decay_k * w
        return [s[3], s[4], s[5],
                -drag * vx + lift * lx,
                -drag * vy + lift * ly,
                -drag * vz + lift * lz - g,
                dw]

    return f


def _hermite(p0, m0, p1, m1, h, tau):
    """Cubic Hermite value and derivative at fraction ``tau`` of a step of length ``h``."""
    t2, t3 = tau * tau, tau * tau * tau
    val = ((2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + tau) * h * m0
           + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * h * m1)
    der = ((6 * t2 - 6 * tau) * p0 + (3 * t2 - 4 * tau + 1) * h * m0
           + (-6 * t2 + 6 * tau) * p1 + (3 * t2 - 2 * tau) * h * m1) / h
    return val, der


def simulate_flight(launch: Launch, air: AirConditions | None = None, ball: Ball | None = None, *,
                    coefficient_set: str | CoefficientSet = DEFAULT_COEFFICIENT_SET,
                    dt_s: float = 0.0625, max_time_s: float = 20.0,
                    start_height_m: float = 0.0) -> FlightResult:
    """Fly a ball from its launch to its return to the launch height.

    Parameters
    ----------
    launch : Launch
        Ball speed, launch angle, spin and spin axis.
    air : AirConditions, optional
        Density, viscosity and wind; default 15 C, sea level, dry, still.
    ball : Ball, optional
        Mass and diameter; default the Rules of Golf limits.
    coefficient_set : str or CoefficientSet
        A set name from ``data/flight_coefficients.json`` or a loaded set.
    dt_s : float
        Fixed RK4 step, s.  0.0625 s keeps the carry within 0.5 mm of a tight adaptive solve
        (tests/unit/test_flight.py).
    max_time_s : float
        Give up after this long (a ball that has not landed raises).
    start_height_m : float
        Height of the ball above the landing plane at launch, m (e.g. a tee is negligible).

    Returns
    -------
    FlightResult
        Carry, apex, landing angle, time, lateral offset, and the sampled trajectory.

    Notes
    -----
    Landing is the root of the cubic Hermite interpolant of the height over the last step, so the
    carry has the order of the integrator rather than of the step.
    """
    air = air or AirConditions()
    ball = ball or Ball()
    coeffs = coefficient_set if isinstance(coefficient_set, CoefficientSet) else load_coefficient_set(
        coefficient_set)
    _require(_finite(dt_s) and 1e-5 <= dt_s <= 0.1, "dt_s", "must be between 1e-5 and 0.1 s")
    vel, axis, w0 = launch.state()
    f = make_derivative(coeffs, air, ball, axis)
    s = [0.0, 0.0, float(start_height_m), vel[0], vel[1], vel[2], w0]
    ds = f(s)
    t = 0.0
    ts, xs, ys, zs = [0.0], [s[0]], [s[1]], [s[2]]
    apex = s[2]
    h = dt_s
    n_max = int(max_time_s / h) + 1
    hh, h6 = 0.5 * h, h / 6.0
    for _ in range(n_max):
        k1 = ds
        k2 = f([a + hh * b for a, b in zip(s, k1, strict=True)])
        k3 = f([a + hh * b for a, b in zip(s, k2, strict=True)])
        k4 = f([a + h * b for a, b in zip(s, k3, strict=True)])
        new = [a + h6 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]
        dnew = f(new)
        if new[2] <= 0.0 and new[5] < 0.0:
            return _land(s, ds, new, dnew, t, h, ts, xs, ys, zs, apex, coeffs.name)
        if new[5] < 0.0 <= s[5]:
            # Apex inside this step: the Hermite interpolant's stationary point.
            apex = max(apex, _hermite_max(s[2], s[5], new[2], new[5], h))
        s, ds = new, dnew
        t += h
        ts.append(t)
        xs.append(s[0])
        ys.append(s[1])
        zs.append(s[2])
        apex = max(apex, s[2])
    raise FlightInputError("max_time_s", f"the ball had not landed after {max_time_s} s")


def _hermite_max(z0, vz0, z1, vz1, h):
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        _, der = _hermite(z0, vz0, z1, vz1, h, mid)
        if der > 0.0:
            lo = mid
        else:
            hi = mid
    return _hermite(z0, vz0, z1, vz1, h, 0.5 * (lo + hi))[0]


def _land(s, ds, new, dnew, t, h, ts, xs, ys, zs, apex, name) -> FlightResult:
    z0, vz0, z1, vz1 = s[2], s[5], new[2], new[5]
    lo, hi = 0.0, 1.0
    # The height is positive at lo and not positive at hi.
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if _hermite(z0, vz0, z1, vz1, h, mid)[0] > 0.0:
            lo = mid
        else:
            hi = mid
    tau = 0.5 * (lo + hi)
    pos = []
    vel = []
    for i in range(3):
        p, _ = _hermite(s[i], s[i + 3], new[i], new[i + 3], h, tau)
        v, _ = _hermite(s[i + 3], ds[i + 3], new[i + 3], dnew[i + 3], h, tau)
        pos.append(p)
        vel.append(v)
    w_land = s[6] + tau * (new[6] - s[6])
    t_land = t + tau * h
    ts.append(t_land)
    xs.append(pos[0])
    ys.append(pos[1])
    zs.append(0.0)
    horiz = math.hypot(vel[0], vel[1])
    return FlightResult(
        carry_m=math.hypot(pos[0], pos[1]),
        apex_m=apex,
        land_angle_deg=math.degrees(math.atan2(-vel[2], horiz)),
        flight_time_s=t_land,
        lateral_m=-pos[1],
        land_speed_m_s=math.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2),
        land_spin_rad_s=w_land,
        coefficient_set=name,
        t_s=ts, x_m=xs, y_m=ys, z_m=zs,
    )
