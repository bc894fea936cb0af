"""Bench for the swing engine (issues 5 and 17): one swing + impact + flight, old engine against new.

Run: ``.venv/bin/python bench/bench_swing.py [--runs 31]``.  Prints, measured side by side in one run
(old and new shots alternate, so load changes hit both alike), the median and the spread (min-max
and the interquartile range) of wall and CPU time per shot, with the load average before and after.
No assertions: the target (one shot under 15 ms median) is read off the output.

"old" is the swing engine of commit ``OLD_COMMIT`` (before issue 17: RK4 at 0.5 ms, three Gauss
mass points per element, LAPACK solve, the old default drive), loaded from git into a temporary
package; "new" is the working tree.  Both shots use the working tree's impact and flight, the
sample driver shaft of examples/ and the measured driver head, without histories.
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from app.commands.analyze import read_profile_csv
from app.physics import units
from app.physics.flight import simulate_flight
from app.physics.impact import MEASURED_DRIVER, Delivery, simulate_impact
from app.physics.profile import profile_from_points
from app.physics.swing import reference
from app.physics.swing.robot import RobotSwing, SwingSystem
from app.physics.swing.shot import ShotOptions, club_for, simulate_shot, tune_swing

ROOT = Path(__file__).resolve().parents[1]
OLD_COMMIT = "776710a"
OLD_FILES = ("__init__", "kernel", "club", "robot")


def load_old_engine():
    """The swing package of ``OLD_COMMIT`` as ``_oldswing`` (its numba cache kept in the temp dir)."""
    base = Path(tempfile.gettempdir()) / f"shaftlab_bench_swing_{OLD_COMMIT}"
    pkg = base / "_oldswing"
    if not (pkg / "robot.py").exists():
        pkg.mkdir(parents=True, exist_ok=True)
        for name in OLD_FILES:
            text = subprocess.run(["git", "-C", str(ROOT), "show", f"{OLD_COMMIT}:app/physics/swing/{name}.py"],
                                  check=True, capture_output=True, text=True).stdout
            (pkg / f"{name}.py").write_text(text.replace("app.physics.swing", "_oldswing"))
    sys.path.insert(0, str(base))
    return importlib.import_module("_oldswing.club"), importlib.import_module("_oldswing.robot")


def old_shot(old_club, old_robot, profile, swing):
    """The old engine's downswing (3 modes, its defaults), then the current impact and flight."""
    club = old_club.build_club(profile, MEASURED_DRIVER, n_modes=3)
    run = old_robot.run_swing(club, swing, MEASURED_DRIVER.lie_deg, record=False)
    imp = run.impact
    delivery = Delivery(club_speed_mph=units.mps_to_mph(imp.head_speed_m_s), attack_deg=imp.attack_deg,
                        path_deg=imp.path_deg, dynamic_loft_deg=imp.dynamic_loft_deg,
                        face_angle_deg=imp.face_angle_deg,
                        head_angular_velocity_rad_s=tuple(float(x) for x in imp.head_angular_velocity_rad_s))
    launch = simulate_impact(delivery, MEASURED_DRIVER)
    return simulate_flight(launch.launch())


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def summary(xs) -> str:
    q = statistics.quantiles(xs, n=4)
    return (f"median {statistics.median(xs) * 1e3:7.2f} ms  IQR {q[0] * 1e3:6.2f}-{q[2] * 1e3:6.2f}"
            f"  min-max {min(xs) * 1e3:6.2f}-{max(xs) * 1e3:6.2f}")


def load() -> str:
    a = os.getloadavg()
    return f"load average {a[0]:.2f} {a[1]:.2f} {a[2]:.2f} on {os.cpu_count()} cores"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=31)
    args = ap.parse_args()
    positions, eis, *_ = read_profile_csv(str(ROOT / "examples" / "sample_profile.csv"))
    profile = profile_from_points(positions, eis, length_mm=units.in_to_m(45.0) * 1e3, mass_kg=0.065)
    options = ShotOptions(record_history=False)
    new_swing = RobotSwing()
    old_club, old_robot = load_old_engine()
    old_swing = old_robot.RobotSwing(arm_rate_rad_s=15.5)  # about the new default's 110 mph
    t0 = time.perf_counter()
    old_shot(old_club, old_robot, profile, old_swing)  # compiles or loads the old kernel
    simulate_shot(profile, new_swing, options=options)
    print(f"warm-up (numba load/compile of both kernels) {time.perf_counter() - t0:.1f} s")
    print(load())
    res = {"old": ([], []), "new": ([], [])}
    for _ in range(args.runs):
        for name, fn in (("old", lambda: old_shot(old_club, old_robot, profile, old_swing)),
                         ("new", lambda: simulate_shot(profile, new_swing, options=options))):
            w, c = timed(fn)
            res[name][0].append(w)
            res[name][1].append(c)
    print(load())
    print(f"one swing + impact + flight, sample driver shaft, {args.runs} runs each, alternating:")
    for name in ("old", "new"):
        print(f"  {name}  wall {summary(res[name][0])}")
        print(f"  {name}  CPU  {summary(res[name][1])}")
    ow, nw = statistics.median(res["old"][0]), statistics.median(res["new"][0])
    oc, nc = statistics.median(res["old"][1]), statistics.median(res["new"][1])
    print(f"  ratio old/new: wall {ow / nw:.2f}x, CPU {oc / nc:.2f}x   target: new median < 15 ms")
    shot = simulate_shot(profile, new_swing, options=options).swing_impact
    print(f"  new default at impact: {units.mps_to_mph(shot.head_speed_m_s):.2f} mph, "
          f"loft {shot.dynamic_loft_deg:.2f} deg, lead {shot.lead_deflection_m * 1e3:.1f} mm")

    # Where the new shot's time goes, and the tune a golfer fit repeats.
    club = club_for(profile, MEASURED_DRIVER, options)
    build = statistics.median(timed(lambda: club_for(profile, MEASURED_DRIVER, options))[1] for _ in range(21))
    print(f"  new: club model build (modes, mass points) CPU median {build * 1e3:.2f} ms")
    w, c = timed(lambda: tune_swing(profile, RobotSwing(), head_speed_mph=110.0))
    print(f"  new: tune to 110 mph (warm) wall {w:.3f} s, CPU {c:.3f} s")
    sys_ = SwingSystem(club, new_swing, MEASURED_DRIVER.lie_deg)
    q = np.zeros(sys_.n)
    q[:3] = (0.3, -0.5, 0.2)
    qd = np.full(sys_.n, 2.0)
    ev = statistics.median(timed(lambda: sys_.mass_and_force(q, qd))[1] for _ in range(2001))
    ev_ref = statistics.median(timed(lambda: reference.mass_and_force(sys_, q.copy(), qd.copy()))[1]
                               for _ in range(201))
    print(f"  equations, one evaluation ({club.point_mass_kg.size} mass points, {sys_.n} coordinates): compiled "
          f"{ev * 1e6:.1f} us, numpy reference {ev_ref * 1e6:.1f} us (CPU, incl. the Python call)")
    print(load())


if __name__ == "__main__":
    main()
