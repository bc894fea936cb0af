"""app.core.db.run_write: a request's sync write work runs on a thread, at most
settings.write_concurrency at a time per process, in arrival order."""

from __future__ import annotations

import asyncio
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from app.core import db
from app.core.settings import get_settings


def _run_writes(monkeypatch, concurrency: int, count: int) -> tuple[list[int], int, list[int]]:
    """``count`` writes of 20 ms queued one after another; returns (results, peak concurrency, start order)."""
    monkeypatch.setenv("WRITE_CONCURRENCY", str(concurrency))
    get_settings.cache_clear()
    lock = threading.Lock()
    active, peak, started = [0], [0], []

    def write(n: int) -> int:
        with lock:
            active[0] += 1
            peak[0] = max(peak[0], active[0])
            started.append(n)
        time.sleep(0.02)
        with lock:
            active[0] -= 1
        return n * 10

    async def many() -> list[int]:
        tasks = []
        for n in range(count):
            tasks.append(asyncio.create_task(db.run_write(write, n)))
            await asyncio.sleep(0)  # each queues before the next is made
        return await asyncio.gather(*tasks)

    try:
        # On a thread of its own: the browser tests' Playwright keeps an event loop in the main thread.
        with ThreadPoolExecutor(1) as pool:
            results = pool.submit(asyncio.run, many()).result()
    finally:
        get_settings.cache_clear()
    return results, peak[0], started


@pytest.mark.parametrize("concurrency", [1, 3])
def test_writes_run_at_most_write_concurrency_at_once(monkeypatch, concurrency):
    results, peak, _started = _run_writes(monkeypatch, concurrency, 8)
    assert results == [n * 10 for n in range(8)]
    assert peak == concurrency


def test_queued_writes_start_in_arrival_order(monkeypatch):
    # One slot: each write starts only after the one before it ended, so the start order is the
    # order the slot was granted in.
    _results, _peak, started = _run_writes(monkeypatch, 1, 8)
    assert started == list(range(8))
