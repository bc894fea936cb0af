"""Queue overhead: small analysis jobs per second through the API and one worker, next to the physics.

Measured side by side in one run (so the ratio holds under the shared machine's load):

1. physics alone: ``profile_of`` + ``run_lab_suite`` for N measurement sets, in this process;
2. end to end: N ``POST /api/v1/jobs {"kind": "analysis"}`` through the real application (in-process
   ASGI client), each a new lab-suite configuration so the worker really computes, published to the
   broker, run by one worker subprocess, until every job reads ``succeeded`` in the jobs table.

Usage::

    .venv/bin/python bench/bench_jobs.py                 # embedded default: SQLite + filesystem queue
    .venv/bin/python bench/bench_jobs.py --redis         # PostgreSQL (temporary database) + Redis :6379
    .venv/bin/python bench/bench_jobs.py --jobs 100
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "integration"))
sys.path.insert(0, str(ROOT / "tests"))

POINTS = [{"position_mm": 125.0 + 50.0 * i, "ei_nm2": 20.0 + 8.0 * i} for i in range(18)]


def physics_rate(profiles, tip_masses_g) -> float:
    from app.physics.labtests import LabSuiteConfig, run_lab_suite

    t0 = time.perf_counter()
    for profile, tip_mass_g in zip(profiles, tip_masses_g, strict=True):
        run_lab_suite(profile, LabSuiteConfig(tip_mass_g=tip_mass_g)).to_dict()
    return len(profiles) / (time.perf_counter() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=60)
    parser.add_argument("--shafts", type=int, default=10)
    parser.add_argument("--redis", action="store_true", help="PostgreSQL + Redis instead of the embedded default")
    args = parser.parse_args()

    from jobs_harness import api_for_new_lab, backend_context, wait_for

    data_dir = Path(tempfile.mkdtemp(prefix="bench-jobs-"))
    pg_url = None
    if args.redis:
        from conftest import _create_pg_database

        pg_url = _create_pg_database()
        url = pg_url
    else:
        url = f"sqlite:///{data_dir / 'bench.db'}"
    os.environ["DATABASE_URL"] = url
    # The per-key submission budget (60/min by default) would turn a long bench into 429s.
    os.environ["JOB_RATE_PER_MINUTE"] = str(max(60, 2 * args.jobs))
    from app.core.migrate import upgrade

    upgrade(url, "head")
    try:
        with backend_context("redis" if args.redis else "embedded", url, data_dir) as backend:
            backend.start_worker()
            with api_for_new_lab() as api:
                measurement_ids = []
                for i in range(args.shafts):
                    r = api.client.post("/api/v1/shafts", headers=api.headers, json={
                        "name": f"bench-{i}", "length_in": 45.0, "mass_g": 60.0 + i,
                        "measurement": {"points": POINTS}})
                    r.raise_for_status()
                    measurement_ids.append(r.json()["latest_measurement_id"])
                # Let the upload-triggered analyses drain before timing.
                wait_for(lambda: api.client.get("/api/v1/jobs", params={"state": "queued"}, headers=api.headers)
                         .json()["total"] == 0 and api.client.get("/api/v1/jobs", params={"state": "running"},
                                                                  headers=api.headers).json()["total"] == 0,
                         120, "upload analyses")

                plan = [(measurement_ids[i % len(measurement_ids)], 100.0 + 0.5 * i) for i in range(args.jobs)]
                from app.core.db import session_scope
                from app.shafts.models import MeasurementSet, Shaft
                from app.shafts.service import profile_of

                with session_scope() as s:
                    profiles = [profile_of(s.get(Shaft, s.get(MeasurementSet, m).shaft_id), s.get(MeasurementSet, m))
                                for m, _ in plan]
                physics_before = physics_rate(profiles, [g + 0.25 for _, g in plan])

                t0 = time.perf_counter()
                ids = [api.submit("analysis", measurement_id=m, config={"tip_mass_g": g})["id"] for m, g in plan]
                submitted_s = time.perf_counter() - t0

                def all_done() -> bool:
                    r = api.client.get("/api/v1/jobs", params={"kind": "analysis", "state": "succeeded",
                                                               "page_size": 1}, headers=api.headers)
                    return r.json()["total"] >= args.shafts + len(ids)

                wait_for(all_done, 600, "bench jobs", interval_s=0.05)
                e2e_s = time.perf_counter() - t0
                failed = api.client.get("/api/v1/jobs", params={"state": "failed"}, headers=api.headers).json()
                physics_after = physics_rate(profiles, [g + 0.125 for _, g in plan])
    finally:
        if pg_url:
            from conftest import _drop_pg_database

            from app.core.db import reset_engine

            reset_engine()
            _drop_pg_database(pg_url)

    physics = 0.5 * (physics_before + physics_after)
    e2e = len(ids) / e2e_s
    load = os.getloadavg()
    print(f"backend: {'PostgreSQL + Redis' if args.redis else 'embedded (SQLite + filesystem queue)'}; "
          f"{len(ids)} analysis jobs, one worker (concurrency 1); load average {load[0]:.2f}")
    print(f"physics alone (in process):   {physics:8.1f} analyses/s  (before {physics_before:.1f}, after "
          f"{physics_after:.1f})")
    print(f"through API + queue + worker: {e2e:8.1f} jobs/s      (submitting took {submitted_s:.2f} s, "
          f"all done after {e2e_s:.2f} s; failed: {failed['total']})")
    print(f"ratio physics / end-to-end:   {physics / e2e:8.1f}x  (queue, database and process overhead per job "
          f"{1000.0 * (1.0 / e2e - 1.0 / physics):.1f} ms)")
    return 0 if failed["total"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
