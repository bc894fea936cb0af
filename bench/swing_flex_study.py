"""The shaft's effect under a fixed drive, and the engine's accuracy (issue 17, docs/notes "Swing engine").

Run: ``.venv/bin/python bench/swing_flex_study.py [--table] [--grid] [--accuracy]`` (all three without
options).  Bounded: the grid is 11 drives x (one tune + three swings), about 30 s of CPU.

``--table``     EI x0.7 / x1.0 / x1.3 under the default ``RobotSwing()``, nothing re-tuned: delivery,
                launch, carry and the lead trace 60 / 40 / 20 / 10 / 0 ms before impact (markdown).
``--grid``      the default drive with its wrist timing scaled with the tempo (0.25, 0.28, 0.32 s) and
                shifted by -10 / 0 / +10 ms, and at 90 and 120 mph; each tuned once at EI x1.0, then
                swung at x0.7 and x1.3 unchanged; which flex trends hold.
``--accuracy``  head speed, loft and lead at impact against a fine reference (4 modes, 4 Gauss points,
                25 mm elements, 0.125 ms) for the old and new engine settings.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.commands.analyze import read_profile_csv
from app.physics import units
from app.physics.impact import MEASURED_DRIVER
from app.physics.profile import profile_from_points
from app.physics.swing.club import build_club
from app.physics.swing.robot import RobotSwing, run_swing
from app.physics.swing.shot import ShotOptions, club_for, simulate_shot, tune_swing

ROOT = Path(__file__).resolve().parents[1]
SCALES = (0.7, 1.0, 1.3)
BEFORE_S = (0.06, 0.04, 0.02, 0.01, 0.0)


def shafts() -> dict:
    positions, eis, *_ = read_profile_csv(str(ROOT / "examples" / "sample_profile.csv"))
    sample = profile_from_points(positions, eis, length_mm=units.in_to_m(45.0) * 1e3, mass_kg=0.065)
    pos = np.arange(125.0, 976.0, 50.0)
    test = profile_from_points(pos, 30.0 + 80.0 * (pos - 125.0) / 850.0, length_mm=1143.0, mass_kg=0.065)
    return {"sample": sample, "test": test}


def lead_trace(run) -> list[float]:
    t = np.array(run.history.t_s)
    lead = 1e3 * np.array(run.history.lead_deflection_m)
    return [float(np.interp(run.impact.time_s - dt, t, lead)) for dt in BEFORE_S]


def table() -> None:
    print("| shaft | EI | head mph | loft deg | attack deg | face deg | lead mm | toe-down mm | shaft lean deg "
          "| launch deg | spin rpm | carry yd | lead at -60/-40/-20/-10/0 ms (mm) |")
    print("| --- " * 13 + "|")
    for name, profile in shafts().items():
        for s in SCALES:
            shot = simulate_shot(profile.scaled(s), RobotSwing(), options=ShotOptions(record_history=True))
            d = shot.swing_impact.to_dict()
            hist = shot.history
            t = np.array(hist.t_s)
            lead = 1e3 * np.array(hist.lead_deflection_m)
            trace = "/".join(f"{np.interp(shot.swing_impact.time_s - x, t, lead):.1f}" for x in BEFORE_S)
            print(f"| {name} | x{s} | {d['head_speed_mph']:.2f} | {d['dynamic_loft_deg']:.2f} | {d['attack_deg']:.2f} "
                  f"| {d['face_angle_deg']:+.2f} | {d['lead_deflection_mm']:.1f} | {d['toe_down_deflection_mm']:.1f} "
                  f"| {d['shaft_lean_deg']:.1f} | {shot.launch.launch_deg:.2f} | {shot.launch.spin_rpm:.0f} "
                  f"| {units.m_to_yd(shot.flight.carry_m):.1f} | {trace} |")


def scaled_drive(tempo_s: float, shift_s: float) -> RobotSwing:
    d = RobotSwing()
    f = tempo_s / d.downswing_time_s
    return replace(d, downswing_time_s=tempo_s, wrist_release_s=d.wrist_release_s * f + shift_s,
                   wrist_release_ramp_s=d.wrist_release_ramp_s * f, wrist_torque_on_s=d.wrist_torque_on_s * f + shift_s,
                   wrist_torque_off_s=d.wrist_torque_off_s * f + shift_s, wrist_torque_edge_s=d.wrist_torque_edge_s * f)


def grid() -> None:
    profile = shafts()["sample"]
    cases = [(t, sh, 110.0) for t in (0.25, 0.28, 0.32) for sh in (-0.01, 0.0, 0.01)]
    cases += [(0.28, 0.0, 90.0), (0.28, 0.0, 120.0)]
    print("| tempo s | shift ms | mph | head speed x0.7/x1.0/x1.3 | loft deg | lead at impact mm | lead at -60 ms "
          "| lead at -20 ms | fails |")
    print("| --- " * 9 + "|")
    options = ShotOptions(record_history=False)
    for tempo, shift, mph in cases:
        drive = tune_swing(profile, scaled_drive(tempo, shift), head_speed_mph=mph, options=options)
        rows = []
        for s in SCALES:
            club = club_for(profile.scaled(s), MEASURED_DRIVER, options)
            run = run_swing(club, drive, MEASURED_DRIVER.lie_deg, record=True)
            rows.append((run.impact, lead_trace(run)))
        v = [units.mps_to_mph(r[0].head_speed_m_s) for r in rows]
        loft = [r[0].dynamic_loft_deg for r in rows]
        lead = [r[1] for r in rows]
        fails = [name for name, ok in (
            ("speed", (max(v) - min(v)) / v[1] < 0.01), ("loft", loft[0] > loft[1] > loft[2]),
            ("lead", lead[0][-1] > lead[1][-1] > lead[2][-1]), ("rise", all(x[-1] > x[2] for x in lead)),
            ("lag", all(x[0] < 0.0 for x in lead))) if not ok]
        print(f"| {tempo} | {shift * 1e3:+.0f} | {mph:.0f} | " + "/".join(f"{x:.2f}" for x in v) + " | "
              + "/".join(f"{x:.2f}" for x in loft) + " | " + "/".join(f"{x[-1]:.1f}" for x in lead) + " | "
              + "/".join(f"{x[0]:.0f}" for x in lead) + " | " + "/".join(f"{x[2]:.0f}" for x in lead) + " | "
              + (", ".join(fails) or "none") + " |", flush=True)


def accuracy() -> None:
    profile = shafts()["sample"]
    drive = RobotSwing()

    def impact(n_modes, gauss, element_mm, dt_s, scale):
        club = build_club(profile.scaled(scale), MEASURED_DRIVER, n_modes=n_modes, gauss_points=gauss,
                          max_element_mm=element_mm)
        return run_swing(club, replace(drive, dt_s=dt_s), MEASURED_DRIVER.lie_deg, record=False).impact, club

    ref = {s: impact(4, 4, 25.0, 1.25e-4, s)[0] for s in SCALES}
    print("| setting | points | head speed % | loft deg | lead mm |   (x0.7, x1.0, x1.3 against the fine reference)")
    print("| --- " * 5 + "|")
    for label, cfg in (("old settings: 3 modes, 3 Gauss points, 0.5 ms", (3, 3, 50.0, 5e-4)),
                       ("new: 3 modes, 1 Gauss point, auto step", (3, 1, 50.0, None)),
                       ("2 modes, 1 Gauss point, auto step", (2, 1, 50.0, None)),
                       ("4 modes, 1 Gauss point, auto step", (4, 1, 50.0, None))):
        dv, dl, dd = [], [], []
        for s in SCALES:
            imp, club = impact(*cfg, s)
            dv.append(100.0 * (imp.head_speed_m_s / ref[s].head_speed_m_s - 1.0))
            dl.append(imp.dynamic_loft_deg - ref[s].dynamic_loft_deg)
            dd.append(1e3 * (imp.lead_deflection_m - ref[s].lead_deflection_m))
        print(f"| {label} | {club.point_mass_kg.size} | " + "/".join(f"{x:+.3f}" for x in dv) + " | "
              + "/".join(f"{x:+.3f}" for x in dl) + " | " + "/".join(f"{x:+.3f}" for x in dd) + " |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--table", action="store_true")
    ap.add_argument("--grid", action="store_true")
    ap.add_argument("--accuracy", action="store_true")
    args = ap.parse_args()
    every = not (args.table or args.grid or args.accuracy)
    if args.table or every:
        table()
    if args.grid or every:
        grid()
    if args.accuracy or every:
        accuracy()


if __name__ == "__main__":
    main()
