"""Optimisation throughput: evaluations per minute with 1 and 2 worker processes, and the ratio.

Production shape: a throw-away PostgreSQL database (migrated, plus the optimisation tables),
Redis on 127.0.0.1:6379 with a private queue name, real ``shaftlab worker`` subprocesses, the
thesis study (18 variables, Table 9 constraints, one 120 mph swing at a 1 ms step).

For each worker count the same study size runs with one lane per worker; the rate counts trials
between the first and the last stored design (the once-per-study robot tuning is reported apart).
The CPU time the worker processes actually got (from /proc) is printed beside it: on a shared
machine, "cores used" tells a scheduler limit from a limit of the engine.
The two runs are side by side in one invocation, so the ratio stays meaningful under load; the
machine load is printed with the figures.

    .venv/bin/python bench/bench_optimisation.py [--trials 120] [--workers 1 2]

Target (issue 6): 2,000 evaluations in under 15 minutes with 2 workers, i.e. >= 133.3 per minute.
"""

from __future__ import annotations

import argparse
import os
import secrets
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PG_ADMIN_URL = os.environ.get("SHAFTLAB_TEST_PG_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/postgres")


def make_database() -> str:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    name = f"shaftlab_bench_{secrets.token_hex(4)}"
    admin = create_engine(PG_ADMIN_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    admin.dispose()
    url = make_url(PG_ADMIN_URL).set(database=name).render_as_string(hide_password=False)
    from app.core.migrate import upgrade

    upgrade(url, "head")
    return url


def drop_database(url: str) -> None:
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    admin = create_engine(PG_ADMIN_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'DROP DATABASE IF EXISTS "{make_url(url).database}" WITH (FORCE)'))
    admin.dispose()


def start_workers(n: int, env: dict[str, str], log_dir: Path) -> list[subprocess.Popen]:
    procs = []
    for k in range(n):
        log = open(log_dir / f"worker-{n}-{k}.log", "wb")  # noqa: SIM115
        procs.append(subprocess.Popen([sys.executable, "-m", "app.cli", "worker", "--concurrency", "1",
                                       "--loglevel", "WARNING"], cwd=ROOT, env=env, stdout=log,
                                      stderr=subprocess.STDOUT, start_new_session=True))
    return procs


def stop_workers(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=20)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def group_cpu_s(pgids: list[int]) -> float:
    """CPU seconds (user + system) used so far by every live process in the given process groups."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        # After the command name: state, ppid, pgrp, ..., utime (12th), stime (13th).
        if int(fields[2]) in pgids:
            total += int(fields[11]) + int(fields[12])
    return total / tick


def run_study(lab_id: int, n_trials: int, lanes: int, pgids: list[int]) -> dict:
    from sqlalchemy import func, select

    from app.core.db import session_scope
    from app.jobs.models import Job
    from app.optimisation import service
    from app.optimisation.models import OptimisationDesign

    body = {"name": f"bench {lanes} worker(s)", "n_trials": n_trials, "lanes": lanes, "trials_per_chunk": 10,
            "swings": [{"head_speed_mph": 120.0, "time_step_ms": 1.0}]}
    t0 = time.monotonic()
    cpu0 = group_cpu_s(pgids)
    with session_scope() as s:
        study = service.create_study(s, lab_id, body)
        study_id, job_ids = study.id, list(study.job_ids)
    while True:
        time.sleep(1.0)
        with session_scope() as s:
            states = set(s.scalars(select(Job.state).where(Job.id.in_(job_ids))))
        if states <= {"succeeded", "failed", "cancelled"}:
            break
    wall_s = time.monotonic() - t0
    worker_cpu_s = group_cpu_s(pgids) - cpu0
    with session_scope() as s:
        first, last, count = s.execute(select(func.min(OptimisationDesign.created_at),
                                              func.max(OptimisationDesign.created_at), func.count())
                                       .where(OptimisationDesign.study_id == study_id)).one()
    span_s = (last - first).total_seconds()
    # n-1 intervals between n completions; scale to n trials.
    rate = (count - 1) / span_s * 60.0 if span_s > 0 else float("nan")
    return {"workers": lanes, "trials": count, "states": sorted(states), "wall_s": wall_s,
            "trial_span_s": span_s, "evaluations_per_min": rate, "setup_s": wall_s - span_s,
            "worker_cores_used": worker_cpu_s / wall_s, "trials_per_worker_cpu_min": count / worker_cpu_s * 60.0}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=120)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()

    url = make_database()
    queue = f"shaftlab-bench-{secrets.token_hex(4)}"
    env = {**os.environ, "DATABASE_URL": url, "BROKER_URL": "redis://127.0.0.1:6379/0", "JOB_QUEUE": queue,
           "EMBEDDED_WORKER": "false", "DATA_DIR": str(ROOT / "test-artifacts" / "bench-optimisation")}
    Path(env["DATA_DIR"]).mkdir(parents=True, exist_ok=True)
    os.environ.update({k: env[k] for k in ("DATABASE_URL", "BROKER_URL", "JOB_QUEUE", "EMBEDDED_WORKER", "DATA_DIR")})
    from app.core.db import reset_engine, session_scope
    from app.labs import service as labs

    reset_engine()
    with session_scope() as s:
        lab_id = labs.create_lab(s, f"bench-{secrets.token_hex(3)}").id
    results = []
    try:
        for n in args.workers:
            procs = start_workers(n, env, Path(env["DATA_DIR"]))
            time.sleep(3.0)
            try:
                results.append(run_study(lab_id, args.trials, n, [p.pid for p in procs]))
            finally:
                stop_workers(procs)
    finally:
        reset_engine()
        drop_database(url)
        import redis

        client = redis.Redis(host="127.0.0.1", port=6379)
        keys = list(client.scan_iter(match=f"{queue}:*"))
        if keys:
            client.delete(*keys)
    load1, load5, _ = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load1:.2f} (1 min) {load5:.2f} (5 min)")
    print(f"{'workers':>7} {'trials':>6} {'eval/min':>9} {'trial span s':>12} {'setup s':>8} {'wall s':>7} "
          f"{'cores used':>10} {'eval/worker-CPU-min':>19}")
    for r in results:
        print(f"{r['workers']:>7} {r['trials']:>6} {r['evaluations_per_min']:>9.1f} {r['trial_span_s']:>12.1f} "
              f"{r['setup_s']:>8.1f} {r['wall_s']:>7.1f} {r['worker_cores_used']:>10.2f} "
              f"{r['trials_per_worker_cpu_min']:>19.1f}  {r['states']}")
    print("cores used = worker CPU seconds / wall seconds: 2 workers on 2 free cores would use about 2.")
    by = {r["workers"]: r["evaluations_per_min"] for r in results}
    if 1 in by and 2 in by:
        print(f"scaling ratio (2 workers / 1 worker): {by[2] / by[1]:.2f}")
        minutes = 2000.0 / by[2]
        print(f"2,000 evaluations with 2 workers: {minutes:.1f} min at this rate "
              f"(target < 15 min: {'met' if minutes < 15 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
