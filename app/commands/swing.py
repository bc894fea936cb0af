"""``shaftlab swing PROFILE.csv --head-speed-mph 110``: robot swing, impact and flight (issue 5).

The robot (prescribed arm, wrist hinge free after release, prescribed roll by default) is tuned to
the head speed for this shaft, then swung once; the ball meets the face where the face centre
reaches it (thesis 3.3.3), plus any ``--impact-*-mm`` offset.  Prints a summary, or with
``--json`` one JSON object ``{"impact", "launch", "flight", "swing", ...}``
(:meth:`app.physics.swing.shot.ShotResult.to_dict`).  Bad input exits with status 2 and one line
naming the option (or the CSV row and column) and the reason.
"""

from __future__ import annotations

import argparse

from app.commands._common import fail, print_json
from app.commands.flight import add_air_arguments, air_from_args, flight_summary
from app.commands.impact import OPTION_OF_FIELD as IMPACT_OPTIONS
from app.commands.impact import add_head_arguments, head_from_args

OPTION_OF_FIELD = {
    **IMPACT_OPTIONS,
    "head_speed_mph": "--head-speed-mph", "downswing_time_s": "--tempo-s", "arm_length_m": "--arm-length-m",
    "wrist_release_s": "--wrist-release-s", "n_modes": "--n-modes", "torque_deg": "--torque-deg",
    "mass_kg": "--mass-g", "length_mm": "--length-in", "balance_point_mm": "--balance-point-in",
    "dt_s": "--dt-ms", "drive": "--drive", "plane_angle_deg": "--plane-deg", "impact_height_mm": "--impact-height-mm",
    "impact_toe_mm": "--impact-toe-mm",
}


def register(subparsers) -> None:
    p = subparsers.add_parser("swing", help="swing a shaft on the virtual robot: dynamic loft, launch, carry",
                              description="Flexible-shaft robot downswing (two bending planes and torsion), "
                                          "club-ball impact and ball flight for an EI profile CSV.")
    p.add_argument("profile", metavar="PROFILE.csv", help="EI profile, header position_mm,ei_nm2")
    p.add_argument("--head-speed-mph", type=float, required=True, help="tune the robot to this head speed, mph")
    p.add_argument("--mass-g", type=float, default=65.0, help="shaft mass, g (default 65)")
    p.add_argument("--length-in", type=float, default=45.0, help="shaft length, in (default 45)")
    p.add_argument("--balance-point-in", type=float, default=None, help="shaft balance point from the tip, in")
    p.add_argument("--mapping", choices=("regions", "linear"), default="regions", help="EI between measurements")
    p.add_argument("--torque-deg", type=float, default=4.0, help="shaft torque, deg under 1 ft-lbf (default 4)")
    p.add_argument("--drive", choices=("prescribed", "moments"), default="prescribed",
                   help="prescribed arm motion (default) or the thesis's three moments")
    p.add_argument("--tempo-s", type=float, default=0.28, help="downswing time, s (default 0.28)")
    p.add_argument("--arm-length-m", type=float, default=0.62, help="hub to wrist, m (default 0.62)")
    p.add_argument("--plane-deg", type=float, default=None, help="swing-plane inclination, deg (default: lie)")
    p.add_argument("--wrist-release-s", type=float, default=None, help="wrist release time, s")
    p.add_argument("--n-modes", type=int, default=3, help="clamped shaft modes per bending plane (default 3)")
    p.add_argument("--dt-ms", type=float, default=0.5, help="integration step, ms (default 0.5)")
    p.add_argument("--impact-height-mm", type=float, default=0.0, help="contact above the face centre, mm")
    p.add_argument("--impact-toe-mm", type=float, default=0.0, help="contact toward the toe, mm")
    add_head_arguments(p)
    add_air_arguments(p)
    p.add_argument("--history", action="store_true", help="include the downswing time histories in the JSON")
    p.add_argument("--trajectory", action="store_true", help="include the ball trajectory points in the JSON")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from app.commands.analyze import ProfileArgsError, profile_from_args
    from app.physics.errors import PhysicsInputError
    from app.physics.flight import DEFAULT_COEFFICIENT_SET, Ball
    from app.physics.swing.robot import RobotSwing
    from app.physics.swing.shot import ShotOptions, simulate_shot, tune_swing

    try:
        profile = profile_from_args(args)
    except ProfileArgsError as exc:
        return fail(str(exc))
    try:
        head = head_from_args(args)
        swing = RobotSwing(drive=args.drive, downswing_time_s=args.tempo_s, arm_length_m=args.arm_length_m,
                           plane_angle_deg=args.plane_deg, dt_s=args.dt_ms * 1e-3,
                           roll_open_deg=45.0 if args.drive == "prescribed" else 0.0)
        if args.wrist_release_s is not None:
            swing = replace(swing, wrist_release_s=args.wrist_release_s)
        elif args.drive == "moments":
            swing = replace(swing, wrist_release_s=0.12)
        options = ShotOptions(n_modes=args.n_modes, torque_deg=args.torque_deg,
                              impact_height_mm=args.impact_height_mm, impact_toe_mm=args.impact_toe_mm,
                              coefficient_set=args.coefficient_set or DEFAULT_COEFFICIENT_SET,
                              record_history=args.history)
        tuned = tune_swing(profile, swing, head, head_speed_mph=args.head_speed_mph, options=options)
        shot = simulate_shot(profile, tuned, head, Ball(), air_from_args(args), options)
    except PhysicsInputError as exc:
        return fail(f"{OPTION_OF_FIELD.get(exc.field, exc.field)}: {exc.reason}")
    d = shot.to_dict(include_history=args.history, include_trajectory=args.trajectory)
    d["swing"] = tuned.to_dict()
    d["head"] = head.name
    if args.json:
        print_json(d)
        return 0
    i, la = d["impact"], d["launch"]
    print(f"impact: head {i['head_speed_mph']:.1f} mph, dynamic loft {i['dynamic_loft_deg']:.2f} deg, "
          f"attack {i['attack_deg']:+.2f} deg, face {i['face_angle_deg']:+.2f} deg, path {i['path_deg']:+.2f} deg")
    print(f"shaft:  lead {i['lead_deflection_mm']:+.1f} mm, toe-down {i['toe_down_deflection_mm']:+.1f} mm, "
          f"twist {i['twist_deg']:+.2f} deg; modes {', '.join(f'{f:.1f}' for f in d['shaft_modes_hz'])} Hz")
    print(f"launch: ball {la['ball_speed_mph']:.1f} mph, launch {la['launch_deg']:.2f} deg, spin {la['spin_rpm']:.0f} rpm, "
          f"axis {la['spin_axis_deg']:+.1f} deg")
    print("flight: " + flight_summary(d["flight"]))
    return 0
