"""The embedded worker: one worker process started beside ``shaftlab serve``.

No Redis and no other server: the broker is kombu's filesystem transport under
``<data_dir>/queue`` (see :mod:`worker.celery_app` for what that transport does and does not
guarantee) and the database is the same SQLite file the API uses. The worker is a separate
process, not a thread of the web server, so a long chunk never competes with request handling for
the GIL, and a crash of either side leaves the other running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from app.core.settings import Settings, get_settings


def should_embed(settings: Settings | None = None) -> bool:
    """True when ``serve`` should run its own worker: enabled, and no external broker configured."""
    settings = settings or get_settings()
    return settings.embedded_worker and not settings.broker_url


def _die_with_parent() -> None:
    """Linux: the worker gets SIGTERM if ``serve`` dies without stopping it (e.g. SIGKILL)."""
    if sys.platform.startswith("linux"):
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)


def start(concurrency: int = 1, extra_env: dict[str, str] | None = None) -> subprocess.Popen:
    """Start ``shaftlab worker`` as a child process (its own process group, so it can be stopped whole)."""
    env = {**os.environ, **(extra_env or {})}
    cmd = [sys.executable, "-m", "app.cli", "worker", "--concurrency", str(concurrency)]
    return subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=_die_with_parent)


def stop(proc: subprocess.Popen, timeout_s: float = 15.0) -> int | None:
    """Warm shutdown (SIGTERM: the running chunk finishes, unacked messages go back), then SIGKILL."""
    if proc.poll() is not None:
        return proc.returncode
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        return proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.wait(timeout=5)
    except ProcessLookupError:
        return proc.poll()
