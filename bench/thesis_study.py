"""The thesis study (3.3) reproduced as one documented run on real workers.

Thesis problem: the 18-variable tube (Table 8), constraints of Table 9, minimise backspin, one
120 mph swing. Production shape as in bench/bench_optimisation.py (throw-away PostgreSQL database,
Redis, ``shaftlab worker`` subprocesses). Prints the Table-10-style summary and how the best EI
profiles differ from the baseline, and writes the full summary and profiles as JSON.

    .venv/bin/python bench/thesis_study.py [--trials 1000] [--workers 2] [--out test-artifacts/thesis-study.json]
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_optimisation import drop_database, make_database, start_workers, stop_workers  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=2004)
    parser.add_argument("--out", default=str(ROOT / "test-artifacts" / "thesis-study.json"))
    parser.add_argument("--max-mass-g", type=float, help="beyond the thesis: a mass ceiling, g")
    parser.add_argument("--max-stress-mpa", type=float, help="beyond the thesis: allowable bending stress, MPa")
    args = parser.parse_args()

    url = make_database()
    queue = f"shaftlab-thesis-{secrets.token_hex(4)}"
    data_dir = ROOT / "test-artifacts" / "thesis-study"
    data_dir.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "DATABASE_URL": url, "BROKER_URL": "redis://127.0.0.1:6379/0", "JOB_QUEUE": queue,
           "EMBEDDED_WORKER": "false", "DATA_DIR": str(data_dir)}
    os.environ.update({k: env[k] for k in ("DATABASE_URL", "BROKER_URL", "JOB_QUEUE", "EMBEDDED_WORKER", "DATA_DIR")})
    from sqlalchemy import select

    from app.core.db import reset_engine, session_scope
    from app.jobs.models import Job
    from app.labs import service as labs
    from app.optimisation import service

    reset_engine()
    with session_scope() as s:
        lab_id = labs.create_lab(s, f"thesis-{secrets.token_hex(3)}").id
    procs = start_workers(args.workers, env, data_dir)
    t0 = time.monotonic()
    try:
        with session_scope() as s:
            body = {"name": "thesis 3.3: minimise backspin, Table 9 constraints", "n_trials": args.trials,
                    "lanes": args.workers, "trials_per_chunk": 25, "seed": args.seed, "n_startup_trials": 30,
                    "swings": [{"head_speed_mph": 120.0, "time_step_ms": 1.0}]}
            if args.max_mass_g is not None:
                body["constraints"] = [{"response": "launch_deg", "lower": 7.0, "upper": 15.0},
                                       {"response": "dispersion_deg", "upper": 15.0},
                                       {"response": "ball_speed_mph", "lower": 140.0},
                                       {"response": "y_rotation_rad_s", "upper": 200.0},
                                       {"response": "mass_g", "upper": args.max_mass_g}]
            if args.max_stress_mpa is not None:
                body["max_stress_mpa"] = args.max_stress_mpa
            study = service.create_study(s, lab_id, body)
            study_id, job_ids = study.id, list(study.job_ids)
        while True:
            time.sleep(5.0)
            with session_scope() as s:
                jobs = list(s.scalars(select(Job).where(Job.id.in_(job_ids))))
                states = {j.state for j in jobs}
                print(f"{time.monotonic() - t0:7.0f} s  " + " | ".join(j.message for j in jobs), flush=True)
            if states <= {"succeeded", "failed", "cancelled"}:
                break
        wall_s = time.monotonic() - t0
        with session_scope() as s:
            summary = service.summary(s, lab_id, study_id, top=7)
            profiles = service.profiles(s, lab_id, study_id, top=5)
            best = service.best_designs(s, lab_id, study_id, limit=7)
            stored = service.study_to_dict(s, service.get_study(s, lab_id, study_id))
    finally:
        stop_workers(procs)
        reset_engine()
        drop_database(url)
        import redis

        client = redis.Redis(host="127.0.0.1", port=6379)
        keys = list(client.scan_iter(match=f"{queue}:*"))
        if keys:
            client.delete(*keys)

    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"summary": summary, "profiles": profiles, "best": best,
                                          "baseline": stored["baseline"], "wall_s": wall_s,
                                          "states": sorted(states)}, allow_nan=False, default=str))
    load1, load5, _ = os.getloadavg()
    print(f"\n{summary['trials_done']} trials ({summary['feasible_trials']} feasible) in {wall_s / 60:.1f} min "
          f"with {args.workers} workers; load average {load1:.2f} / {load5:.2f}; states {sorted(states)}")
    print(f"{'design':>12} {'ball mph':>8} {'disp deg':>8} {'launch':>7} {'spin rpm':>8} {'y-rot':>7} {'carry yd':>8}"
          f" {'mass g':>7}")
    for r in summary["rows"]:
        def f(v, w=8, p=1):
            return f"{v:>{w}.{p}f}" if isinstance(v, (int, float)) else f"{'-':>{w}}"
        print(f"{r['design']:>12} {f(r['ball_speed_mph'])} {f(r['dispersion_deg'], 8, 2)} {f(r['launch_deg'], 7, 2)} "
              f"{f(r['backspin_rpm'], 8, 0)} {f(r['y_rotation_rad_s'], 7, 0)} {f(r['carry_yd'])} {f(r['mass_g'], 7, 1)}")
    print("\nthesis Table 10 (LS-DYNA, 140 evaluations):")
    for t in summary["thesis_table10"]:
        print(f"{t['evaluation']:>12} {t['ball_speed_mph']:>8.1f} {t['direction_deg']:>8.2f} {t['launch_deg']:>7.2f} "
              f"{t['backspin_rpm']:>8.0f}")
    base = profiles["baseline"]
    print("\nEI (N m^2) along the shaft, baseline vs best designs (position in from the tip):")
    idx = [i for i, x in enumerate(base["position_in"]) if abs(x - round(x)) < 1e-6 and round(x) % 4 == 0]
    print(f"{'in':>6} {'baseline':>9} " + " ".join(f"{p['label']:>10}" for p in profiles["best"]))
    for i in idx:
        print(f"{base['position_in'][i]:>6.1f} {base['ei_nm2'][i]:>9.1f} "
              + " ".join(f"{p['ei_nm2'][i]:>10.1f}" for p in profiles["best"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
