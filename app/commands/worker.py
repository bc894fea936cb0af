"""``shaftlab worker``: a production Celery worker for the job queue (with its reaper)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "worker", help="run a job worker (Redis when BROKER_URL is set, else the embedded filesystem queue)",
        description="Run a Celery worker for the job queue. Each worker process also runs the heartbeat "
                    "reaper, which re-queues jobs whose worker died and publishes jobs the broker missed.")
    parser.add_argument("--concurrency", type=int, default=1, help="pool processes (default 1)")
    parser.add_argument("--loglevel", default="INFO", help="Celery log level (default INFO)")
    parser.add_argument("--name", default=None, help="worker node name (default shaftlab-<pid>@<host>)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import os

    from app.commands._common import fail
    from app.core.settings import get_settings

    if args.concurrency < 1 or args.concurrency > 64:
        return fail(f"--concurrency must be between 1 and 64, got {args.concurrency}")
    from worker.celery_app import celery_app

    settings = get_settings()
    argv = ["worker", "--queues", settings.job_queue, "--concurrency", str(args.concurrency),
            "--pool", "prefork", "--loglevel", args.loglevel, "--without-gossip", "--without-mingle",
            "--without-heartbeat", "--hostname", args.name or f"shaftlab-{os.getpid()}@%h"]
    celery_app.worker_main(argv)
    return 0
