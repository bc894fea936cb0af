"""The heartbeat reaper and dispatcher: a daemon thread in every worker's main process.

Every ``job_reaper_interval_s`` it

1. takes back jobs whose worker stopped heartbeating for ``job_stale_after_s`` (killed, machine
   lost, Redis restarted without persistence ...) and publishes them again, failing a job whose
   chunk has lost its worker ``job_max_attempts`` times;
2. publishes jobs that have no task message: submitted while the broker was down, or whose next
   step could not be published; and, when the broker queue is empty, jobs published long ago and
   still unclaimed (their message was lost, e.g. fetched from the filesystem queue by a worker
   that was then killed).

A thread in the worker, not Celery beat: beat is one more process to deploy and keep single, while
the reaper's transitions are conditional UPDATEs (and ``SKIP LOCKED`` row locks on PostgreSQL), so
one reaper per worker is safe. Duplicate messages it may cause are no-ops: a job is leased by one
worker at a time.
"""

from __future__ import annotations

import logging
import threading

from app.core.settings import get_settings
from app.jobs import service

log = logging.getLogger("shaftlab.reaper")


def broker_queue_depth() -> int | None:
    """Messages waiting in the job queue, or None when the broker cannot be reached."""
    from worker.celery_app import celery_app

    name = get_settings().job_queue
    try:
        with celery_app.connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=2)
            return int(conn.default_channel.queue_declare(queue=name, durable=True, auto_delete=False).message_count)
    except Exception as exc:  # any transport error means "unknown": publish nothing stale this round
        log.info("broker unreachable for the reaper (%s: %s)", type(exc).__name__, exc)
        return None


def reap_once() -> dict[str, list[int]]:
    """One round of the reaper; returns what it did (for logs and tests)."""
    requeued = service.reap_stale()
    depth = broker_queue_depth()
    if depth is None:
        return {"requeued": requeued, "published": []}
    waiting = sorted(set(requeued) | set(service.unpublished(include_stale_published=depth == 0)))
    published = service.publish(waiting) if waiting else []
    if requeued or published:
        log.info("reaper: re-queued %s, published %s", requeued, published)
    return {"requeued": requeued, "published": published}


class Reaper:
    """Runs :func:`reap_once` on a daemon thread until stopped."""

    def __init__(self, interval_s: float | None = None):
        self.interval_s = interval_s or get_settings().job_reaper_interval_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="shaftlab-reaper", daemon=True)

    def start(self) -> Reaper:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                reap_once()
            except Exception:  # the database may be restarting; keep reaping
                log.exception("reaper round failed")
            self._stop.wait(self.interval_s)


_reaper: Reaper | None = None


def install(celery) -> None:  # noqa: ANN001
    """Start a reaper when this process becomes a worker, stop it at shutdown."""
    from celery.signals import worker_ready, worker_shutdown

    @worker_ready.connect(weak=False)
    def _start(**_kwargs) -> None:
        global _reaper
        _reaper = Reaper().start()

    @worker_shutdown.connect(weak=False)
    def _stop(**_kwargs) -> None:
        if _reaper is not None:
            _reaper.stop()
