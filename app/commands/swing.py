"""``shaftlab swing PROFILE.csv --golfer pga-tour --club driver``: a golfer's swing with a shaft (issue 17).

The golfer is one of three (exactly one is given):

``--golfer NAME|FILE.json``
    A preset (``pga-tour``, ``amateur-14hcp``, ``lpga-tour``; its drive is stored, nothing is fitted) or a fitted
    golfer saved with ``--save-golfer``.
``--fit-delivery DELIVERY.json --fit-shaft OWN.csv``
    Fit a golfer to a measured delivery (``{"head_speed_mph", "attack_deg", "dynamic_loft_deg" or
    "shaft_lean_deg", "path_deg", "face_to_path_deg", "tempo_s"}``) with the golfer's own shaft
    (``--fit-length-in``, ``--fit-mass-g``), then swing PROFILE.csv with it.
``--head-speed-mph V``
    The tour delivery of the club at that head speed, fitted on the shipped reference shaft of the
    club (``examples/reference_shafts.json``), then PROFILE.csv swung with that drive.

The shaft never re-tunes the drive: a softer or stiffer PROFILE.csv changes the delivery as the model
says.  ``--json`` prints one object ``{"impact", "launch", "flight", "golfer", "swing", "club", ...}``
(``golfer`` holds the drive, its fit and this shaft's delivery change); the summary is in fitters'
units (mph, deg, in, yd).  Bad input exits with status 2 and one line naming the option (or the
CSV row and column, or the JSON field) and the reason.
"""

from __future__ import annotations

import argparse
import json
import os

from app.commands._common import add_units_argument, fail, length, print_json, speed
from app.commands.flight import add_air_arguments, air_from_args, flight_summary
from app.physics.swing.warning_text import texts as warning_texts

OPTION_OF_FIELD = {
    "head_speed_mph": "--head-speed-mph", "tempo_s": "--tempo-s", "n_modes": "--n-modes",
    "torque_deg": "--torque-deg", "mass_kg": "--mass-g", "length_mm": "--length-in",
    "balance_point_mm": "--balance-point-in", "impact_height_mm": "--impact-height-mm",
    "impact_toe_mm": "--impact-toe-mm", "club": "--club", "golfer": "--golfer",
    "temperature_c": "--temperature-c", "altitude_m": "--altitude-m", "pressure_pa": "--pressure-pa",
    "relative_humidity_pct": "--humidity-pct", "wind_mph": "--wind-mph", "wind_toward_deg": "--wind-toward-deg",
    "coefficient_set": "--coefficient-set",
}
_MM_PER_IN = 25.4


def register(subparsers) -> None:
    from app.physics.clubs import CLUB_NAMES

    p = subparsers.add_parser("swing", help="swing a shaft with a golfer's drive: delivery, launch, carry",
                              description="A golfer's robot downswing with a flexible shaft (two bending planes "
                                          "and torsion), club-ball impact and ball flight for an EI profile CSV.")
    p.add_argument("profile", metavar="PROFILE.csv", help="EI profile, header position_mm,ei_nm2")
    who = p.add_mutually_exclusive_group()
    who.add_argument("--golfer", metavar="NAME|FILE.json", help="a preset name or a saved golfer JSON file")
    who.add_argument("--head-speed-mph", type=float, help="fit the tour delivery at this head speed on the "
                                                          "club's reference shaft, mph")
    who.add_argument("--fit-delivery", metavar="DELIVERY.json", help="fit a golfer to this measured delivery")
    p.add_argument("--fit-shaft", metavar="OWN.csv", help="the shaft the delivery was measured with (with --fit-delivery)")
    p.add_argument("--fit-length-in", type=float, default=None, help="its length, in (default: the club's)")
    p.add_argument("--fit-mass-g", type=float, default=None, help="its mass, g (default: OWN.csv's mass-per-length "
                                                                      "column, else as --mass-g)")
    p.add_argument("--save-golfer", metavar="FILE.json", help="write the golfer used (fitted or preset) to a file")
    p.add_argument("--club", choices=CLUB_NAMES, default=None,
                   help="the club (head, length, strike); default: a golfer file's own club, else the driver")
    p.add_argument("--tempo-s", type=float, default=None, help="with --head-speed-mph: downswing time, s "
                                                                "(default the tour's 0.267)")
    p.add_argument("--mass-g", type=float, default=None,
                   help="shaft mass, g (default: the file's mass-per-length column over the length, else the "
                        "club's reference shaft, 65 g for the driver)")
    p.add_argument("--length-in", type=float, default=None, help="shaft length, in (default: the club's length)")
    p.add_argument("--balance-point-in", type=float, default=None, help="shaft balance point from the tip, in")
    p.add_argument("--mapping", choices=("regions", "linear"), default="regions", help="EI between measurements")
    p.add_argument("--torque-deg", type=float, default=4.0, help="shaft torque, deg under 1 ft-lbf (default 4)")
    p.add_argument("--n-modes", type=int, default=3, help="clamped shaft modes per bending plane (default 3)")
    p.add_argument("--impact-height-mm", type=float, default=None,
                   help="contact above the face centre, mm (default: the club's documented strike)")
    p.add_argument("--impact-toe-mm", type=float, default=None, help="contact toward the toe, mm (default: the club's)")
    add_air_arguments(p)
    p.add_argument("--history", action="store_true", help="include the downswing time histories in the JSON")
    p.add_argument("--trajectory", action="store_true", help="include the ball trajectory points in the JSON")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_units_argument(p)
    p.set_defaults(func=run)


def _read_json(path: str, option: str):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as exc:
        raise _ArgError(f"{option}: cannot read {path}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _ArgError(f"{option}: {path} is not JSON ({exc})") from None


class _ArgError(ValueError):
    pass


def _profile(args, path: str, length_in: float | None, mass_g: float | None, option: str,
             default_mass_g: float | None = None):
    """The profile of ``path``: ``mass_g`` if given, else its mass-per-length column's weight, else
    ``default_mass_g``, else the club's reference shaft's mass."""
    from app.commands.analyze import ProfileArgsError, profile_from_args
    from app.physics.swing.golfer import club_setup, reference_shaft

    ns = argparse.Namespace(profile=path, mapping=args.mapping, balance_point_in=args.balance_point_in,
                            length_in=length_in if length_in is not None else club_setup(args.club).length_mm / _MM_PER_IN,
                            mass_g=mass_g)
    try:
        return profile_from_args(ns, default_mass_g=default_mass_g if default_mass_g is not None
                                 else round(reference_shaft(args.club).mass_kg * 1e3, 1))
    except ProfileArgsError as exc:
        msg = str(exc)
        if option != "PROFILE.csv" and msg.startswith(path):
            msg = f"{option}: {msg}"
        raise _ArgError(msg) from None


def _golfer(args, options):
    from app.physics.swing.golfer import (
        GOLFER_PRESETS,
        DeliveryTarget,
        Golfer,
        fit_golfer,
        golfer_for_head_speed,
        golfer_preset,
    )
    from app.physics.swing.robot import SwingInputError

    if args.fit_shaft is not None and args.fit_delivery is None:
        raise _ArgError("--fit-shaft: only with --fit-delivery")
    if args.tempo_s is not None and args.head_speed_mph is None:
        raise _ArgError("--tempo-s: only with --head-speed-mph (a golfer's tempo is in its delivery)")
    if args.golfer is not None:
        if args.golfer in GOLFER_PRESETS:
            return golfer_preset(args.golfer, args.club)
        if not os.path.isfile(args.golfer):
            raise _ArgError(f"--golfer: {args.golfer!r} is neither a preset ({', '.join(GOLFER_PRESETS)}) "
                            "nor a golfer JSON file")
        d = _read_json(args.golfer, "--golfer")
        try:
            return Golfer.from_dict(d)
        except SwingInputError as exc:
            raise _ArgError(f"--golfer: {args.golfer}: {exc.field}: {exc.reason}") from None
    if args.head_speed_mph is not None:
        return golfer_for_head_speed(args.head_speed_mph, args.club, tempo_s=args.tempo_s, options=options)
    if args.fit_delivery is not None:
        if args.fit_shaft is None:
            raise _ArgError("--fit-shaft: needed with --fit-delivery (the shaft the delivery was measured with)")
        d = _read_json(args.fit_delivery, "--fit-delivery")
        try:
            target = DeliveryTarget.from_dict(d)
        except SwingInputError as exc:
            raise _ArgError(f"--fit-delivery: {args.fit_delivery}: {exc.field}: {exc.reason}") from None
        own = _profile(args, args.fit_shaft, args.fit_length_in, args.fit_mass_g, "--fit-shaft",
                       default_mass_g=args.mass_g)
        try:
            return fit_golfer(target, own, args.club, options=options, shaft_label=args.fit_shaft)
        except SwingInputError as exc:
            raise _ArgError(f"--fit-delivery: {exc.field}: {exc.reason}") from None
    raise _ArgError("--golfer: give a golfer (--golfer NAME|FILE.json, --head-speed-mph V, or "
                    "--fit-delivery DELIVERY.json --fit-shaft OWN.csv)")


def _club(args: argparse.Namespace) -> str:
    """``--club``, else the club a ``--golfer`` file was fitted for, else the driver."""
    from app.physics.swing.golfer import GOLFER_PRESETS

    if args.club is not None or args.golfer is None or args.golfer in GOLFER_PRESETS or not os.path.isfile(args.golfer):
        return args.club or "driver"
    d = _read_json(args.golfer, "--golfer")
    own = d.get("club") if isinstance(d, dict) else None
    return own if isinstance(own, str) else "driver"


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from app.physics.errors import PhysicsInputError
    from app.physics.flight import DEFAULT_COEFFICIENT_SET, Ball
    from app.physics.swing.golfer import default_options, swing_golfer

    try:
        args.club = _club(args)
        opts = default_options(args.club)
        changes = {"n_modes": args.n_modes, "torque_deg": args.torque_deg, "record_history": args.history,
                   "coefficient_set": args.coefficient_set or DEFAULT_COEFFICIENT_SET}
        if args.impact_height_mm is not None:
            changes["impact_height_mm"] = args.impact_height_mm
        if args.impact_toe_mm is not None:
            changes["impact_toe_mm"] = args.impact_toe_mm
        options = replace(opts, **changes)
        profile = _profile(args, args.profile, args.length_in, args.mass_g, "PROFILE.csv")
        golfer = _golfer(args, replace(options, record_history=False))
        shot = swing_golfer(profile, golfer, club=args.club, ball=Ball(), air=air_from_args(args), options=options)
    except _ArgError as exc:
        return fail(str(exc))
    except PhysicsInputError as exc:
        return fail(f"{OPTION_OF_FIELD.get(exc.field, exc.field)}: {exc.reason}")
    d = shot.to_dict(include_history=args.history, include_trajectory=args.trajectory)
    d["swing"] = d["golfer"]["swung_drive"]  # the drive behind these numbers (re-aimed at another length)
    d["club"] = args.club
    if args.save_golfer:
        try:
            with open(args.save_golfer, "w", encoding="utf-8") as f:
                json.dump(golfer.to_dict(), f, indent=1, allow_nan=False)
                f.write("\n")
        except OSError as exc:
            return fail(f"--save-golfer: cannot write {args.save_golfer}: {exc.strerror or exc}")
    if args.json:
        print_json(d)
        return 0
    print(summary(d, args.units))
    return 0


def summary(d: dict, units: str = "imperial") -> str:
    """The text summary of a shot dict, in fitters' units (imperial) or SI."""
    i, la, g = d["impact"], d["launch"], d["golfer"]
    ch, dl = g["delivery_change"], g["delivery"]
    fit = g.get("fit", {}).get("quantities", {})
    worst = max((abs(v["residual"]) for v in fit.values()), default=float("nan"))
    lines = [
        f"impact: head {speed(i['head_speed_mph'], units)}, dynamic loft {i['dynamic_loft_deg']:.2f} deg, "
        f"attack {i['attack_deg']:+.2f} deg, path {dl['path_deg']:+.2f} deg, face to path {dl['face_to_path_deg']:+.2f} deg "
        "(at the face centre)",
        f"shaft:  lead {length(i['lead_deflection_mm'], units, '+.2f')}, "
        f"toe-down {length(i['toe_down_deflection_mm'], units, '+.2f')}, "
        f"twist {i['twist_deg']:+.2f} deg, shaft lean {i['shaft_lean_deg']:+.1f} deg; "
        f"modes {', '.join(f'{f:.1f}' for f in d['shaft_modes_hz'])} Hz",
        f"golfer: {g['name']} ({g['club']}); this shaft vs the golfer's delivery: head {speed(ch['head_speed_mph'], units, '+.2f')}, "
        + ", ".join(f"{k.removesuffix('_deg').replace('_', ' ')} {v:+.2f} deg" for k, v in ch.items() if k != "head_speed_mph")
        + (f"; fit worst residual {worst:.2f}" if fit else ""),
        f"launch: ball {speed(la['ball_speed_mph'], units)}, launch {la['launch_deg']:.2f} deg, spin {la['spin_rpm']:.0f} rpm, "
        f"axis {la['spin_axis_deg']:+.1f} deg",
        "flight: " + flight_summary(d["flight"], units),
    ]
    lines += [f"warning: {w}" for w in warning_texts(g, units)]
    return "\n".join(lines)
