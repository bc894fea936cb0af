"""Simulation service: bodies in, physics results out; nothing is stored (issues 5 and 17).

A swing is a golfer's (``app.physics.swing.golfer``): a preset, a fitted golfer object, or the tour
delivery at a head speed fitted on the club's reference shaft.  The drive is never re-tuned to the
shaft being swung; a shaft of another length than the golfer's own swings the drive re-aimed for that
length (``golfer.length_adapted_drive``), the same for every shaft of it.

Physics input errors (``FlightInputError``, ``ImpactInputError``, ``SwingInputError``,
``ProfileError``) become :class:`InputError` 422s naming the body field.
"""

from __future__ import annotations

from dataclasses import replace

from sqlalchemy.orm import Session

from app.core import compute_pool
from app.core.errors import InputError, profile_input_error
from app.physics.clubs import club_spec
from app.physics.errors import PhysicsInputError
from app.physics.flight import (
    DEFAULT_COEFFICIENT_SET,
    AirConditions,
    FlightInputError,
    Launch,
    simulate_flight,
)
from app.physics.impact import MEASURED_DRIVER, SEVEN_IRON, Delivery, simulate_impact
from app.physics.profile import ProfileError
from app.physics.swing import golfer as golfers
from app.physics.swing.robot import SwingInputError
from app.physics.units import g_to_kg
from app.shafts.service import build_profile, get_shaft, latest_measurement, profile_of
from app.simulations.schemas import AirIn, DeliveryIn, FitGolferIn, FlightIn, HeadIn, ImpactIn, SwingIn

# Physics field -> the body field that sets it.
_BODY_FIELD = {"relative_humidity_pct": ("air", "relative_humidity_pct"), "temperature_c": ("air", "temperature_c"),
               "altitude_m": ("air", "altitude_m"), "pressure_pa": ("air", "pressure_pa"),
               "wind_mph": ("air", "wind_mph"), "wind_toward_deg": ("air", "wind_toward_deg"),
               "mass_kg": ("head", "mass_g"), "cor": ("head", "cor"), "friction": ("head", "friction"),
               "face_angle_deg": ("face_to_path_deg",), "downswing_time_s": ("tempo_s",),
               "delivery": ("club_speed_mph",)}


def _loc(field: str) -> tuple:
    return ("body", *_BODY_FIELD.get(field, (field,)))


def _air(a: AirIn) -> AirConditions:
    return AirConditions(temperature_c=a.temperature_c, altitude_m=a.altitude_m, pressure_pa=a.pressure_pa,
                         relative_humidity_pct=a.relative_humidity_pct, wind_mph=a.wind_mph,
                         wind_toward_deg=a.wind_toward_deg)


def _head(h: HeadIn, club: str | None = None):
    if club is not None:
        head = club_spec(club).head
    else:
        head = MEASURED_DRIVER if h.kind == "driver" else SEVEN_IRON
    changes = {k: v for k, v in (("mass_kg", None if h.mass_g is None else g_to_kg(h.mass_g)), ("cor", h.cor),
                                 ("friction", h.friction)) if v is not None}
    return replace(head, **changes) if changes else head


def flight(body: FlightIn) -> dict:
    try:
        result = compute_pool.run(simulate_flight, Launch(body.ball_speed_mph, body.launch_deg, body.spin_rpm,
                                                          body.spin_axis_deg, body.direction_deg), _air(body.air),
                                  coefficient_set=body.coefficient_set or DEFAULT_COEFFICIENT_SET)
    except FlightInputError as exc:
        raise InputError(_loc(exc.field), exc.reason) from None
    d = result.to_dict()
    if not body.include_trajectory:
        d.pop("trajectory")
    return d


def impact(body: ImpactIn) -> dict:
    try:
        head = _head(body.head, body.club)
        spec = club_spec(body.club) if body.club is not None else None
        height = body.impact_height_mm if body.impact_height_mm is not None else (spec.strike_height_mm if spec else 0.0)
        toe = body.impact_toe_mm if body.impact_toe_mm is not None else (spec.strike_toe_mm if spec else 0.0)
        res = compute_pool.run(simulate_impact, Delivery(body.club_speed_mph, body.attack_deg, body.path_deg,
                                                         body.dynamic_loft_deg, body.path_deg + body.face_to_path_deg,
                                                         height, toe), head)
        fl = compute_pool.run(simulate_flight, res.launch(), _air(body.air),
                              coefficient_set=body.coefficient_set or DEFAULT_COEFFICIENT_SET)
    except PhysicsInputError as exc:
        raise InputError(_loc(exc.field), exc.reason) from None
    d = res.to_dict()
    f = fl.to_dict()
    f.pop("trajectory")
    d["flight"] = f
    d["head"] = head.name
    d["club"] = body.club
    return d


def _profile(session: Session, lab_id: int, body: SwingIn):
    if body.shaft_id is not None:
        shaft = get_shaft(session, lab_id, body.shaft_id)
        measurement = latest_measurement(session, lab_id, body.shaft_id)
        if measurement is None:
            raise InputError(("body", "shaft_id"), f"shaft {body.shaft_id} has no measurement set")
        try:
            return profile_of(shaft, measurement)
        except ProfileError as err:
            raise InputError(("body", "shaft_id"), f"shaft {body.shaft_id} has no usable profile: {err}") from None
    p = body.profile
    try:
        return build_profile(p.length_in, p.mass_g, p.balance_point_in, [x.position_mm for x in p.points],
                             [x.ei_nm2 for x in p.points], p.mass_profile)
    except ProfileError as err:
        raise profile_input_error(err, loc=("body", "profile")) from None


def _options(body):
    opts = golfers.default_options(body.club)
    changes = {"n_modes": body.n_modes, "torque_deg": body.torque_deg,
               "record_history": bool(getattr(body, "include_history", False))}
    if body.impact_height_mm is not None:
        changes["impact_height_mm"] = body.impact_height_mm
    if body.impact_toe_mm is not None:
        changes["impact_toe_mm"] = body.impact_toe_mm
    return replace(opts, **changes)


def _golfer_loc(field: str) -> tuple:
    """``golfer.drive.arm_rate_rad_s`` -> ``("body", "golfer", "drive", "arm_rate_rad_s")``."""
    return ("body", *field.split("."))


def _swing_club(body: SwingIn) -> str:
    """The club swung: ``club`` when given, else a fitted golfer object's own club, else the driver."""
    own = body.golfer.get("club") if isinstance(body.golfer, dict) else None
    if "club" in body.model_fields_set or not isinstance(own, str):
        return body.club
    return own


def _golfer(body: SwingIn, options):
    if body.head_speed_mph is not None:
        try:
            return compute_pool.run(golfers.golfer_for_head_speed, body.head_speed_mph, body.club,
                                    tempo_s=body.tempo_s, options=replace(options, record_history=False))
        except SwingInputError as exc:
            loc = {"club": ("body", "club"), "tempo_s": ("body", "tempo_s")}.get(exc.field, ("body", "head_speed_mph"))
            raise InputError(loc, f"{exc.field}: {exc.reason}" if loc[-1] != exc.field else exc.reason) from None
    if isinstance(body.golfer, str):
        if body.golfer not in golfers.GOLFER_PRESETS:
            raise InputError(("body", "golfer"), f"unknown preset {body.golfer!r}; presets: "
                                                 f"{', '.join(golfers.GOLFER_PRESETS)}")
        try:
            return golfers.golfer_preset(body.golfer, body.club)
        except SwingInputError as exc:
            raise InputError(("body", exc.field), exc.reason) from None
    try:
        return golfers.Golfer.from_dict(body.golfer)
    except SwingInputError as exc:
        raise InputError(_golfer_loc(exc.field), exc.reason) from None


def swing(session: Session, lab_id: int, body: SwingIn) -> dict:
    """Swing the shaft with the golfer's drive (re-aimed only for another length), impact, fly.

    ``flight.trajectory`` (yd, s; the flight route's shape) only with ``include_trajectory``.
    """
    body = body.model_copy(update={"club": _swing_club(body)})
    profile = _profile(session, lab_id, body)
    options = _options(body)
    golfer = _golfer(body, options)
    try:
        shot = compute_pool.run(golfers.swing_golfer, profile, golfer, club=body.club, air=_air(body.air),
                                options=options)
    except PhysicsInputError as exc:
        raise InputError(_loc(exc.field), exc.reason) from None
    # The trajectory is of the same flight as the numbers, so its last point is the carry.
    d = shot.to_dict(include_history=body.include_history, include_trajectory=body.include_trajectory)
    d["swing"] = d["golfer"]["swung_drive"]  # the drive behind these numbers (re-aimed at another length)
    d["club"] = body.club
    d["head"] = golfers.club_setup(body.club).head.name
    d["shaft_id"] = body.shaft_id
    return d


def _target(delivery: DeliveryIn) -> golfers.DeliveryTarget:
    try:
        return golfers.DeliveryTarget.from_dict(delivery.model_dump())
    except SwingInputError as exc:
        raise InputError(("body", "delivery", exc.field), exc.reason) from None


def fit_golfer(session: Session, lab_id: int, body: FitGolferIn) -> dict:
    """Fit the drive that reproduces the delivery with this shaft; the golfer as ``Golfer.to_dict()``."""
    profile = _profile(session, lab_id, body)
    target = _target(body.delivery)
    label = f"shaft {body.shaft_id}" if body.shaft_id is not None else "inline profile"
    try:
        g = compute_pool.run(golfers.fit_golfer, target, profile, body.club, name=body.name,
                             options=replace(_options(body), record_history=False), shaft_label=label)
    except SwingInputError as exc:
        if exc.field in golfers.TOLERANCES:
            raise InputError(("body", "delivery", exc.field), exc.reason) from None
        raise InputError(_loc(exc.field), exc.reason) from None
    d = g.to_dict()
    d["fit"]["shaft"]["shaft_id"] = body.shaft_id
    return d


def golfer_presets() -> list[dict]:
    """The presets with their source, tempo and per-club published row and delivery target."""
    return [golfers.preset_record(name) for name in golfers.GOLFER_PRESETS]
