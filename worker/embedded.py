"""The embedded worker: one worker process started beside ``shaftlab serve``, kept running.

No Redis and no other server: the broker is the filesystem transport under ``<data_dir>/queue``
(:mod:`worker.fs_transport`; see :mod:`worker.celery_app` for what it does and does not guarantee)
and the database is the same SQLite file the API uses. The worker is a separate process, not a
thread of the web server, so a long chunk never competes with request handling for the GIL, and a
crash of either side leaves the other running: a supervisor thread restarts a worker that exits
(with a growing pause, at most 30 s), and the worker dies with ``serve`` (Linux parent-death
signal) if ``serve`` is killed without stopping it.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading

from app.core.settings import Settings, get_settings

log = logging.getLogger("shaftlab.embedded")

MAX_RESTART_PAUSE_S = 30.0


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


class EmbeddedWorker:
    """``shaftlab worker`` as a supervised child process (its own process group)."""

    def __init__(self, concurrency: int = 1, extra_env: dict[str, str] | None = None):
        self.cmd = [sys.executable, "-m", "app.cli", "worker", "--concurrency", str(concurrency)]
        self.env = {**os.environ, **(extra_env or {})}
        self.restarts = 0
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self.proc = self._spawn()
        self._watcher = threading.Thread(target=self._watch, name="embedded-worker-supervisor", daemon=True)
        self._watcher.start()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _spawn(self) -> subprocess.Popen:
        # PR_SET_PDEATHSIG follows the spawning *thread*: serve's main thread for the first worker,
        # the supervisor thread (alive until stop) for restarts; either ends only when serve does.
        return subprocess.Popen(self.cmd, env=self.env, start_new_session=True, preexec_fn=_die_with_parent)

    def _watch(self) -> None:
        while not self._stopping.is_set():
            code = self.proc.wait()
            if self._stopping.is_set():
                return
            pause_s = min(MAX_RESTART_PAUSE_S, 2.0 ** min(self.restarts, 5))
            log.warning("embedded worker exited with %s; restarting in %.0f s", code, pause_s)
            if self._stopping.wait(pause_s):
                return
            with self._lock:
                if self._stopping.is_set():
                    return
                self.restarts += 1
                self.proc = self._spawn()

    def stop(self, timeout_s: float = 15.0) -> int | None:
        """Warm shutdown (SIGTERM: the running chunk finishes, unacked messages go back), then SIGKILL."""
        with self._lock:
            self._stopping.set()
            proc = self.proc
        if proc.poll() is not None:
            return proc.returncode
        try:
            proc.send_signal(signal.SIGTERM)
            return proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            return proc.wait(timeout=5)
        except ProcessLookupError:
            return proc.poll()


def start(concurrency: int = 1, extra_env: dict[str, str] | None = None) -> EmbeddedWorker:
    """Start the supervised embedded worker."""
    return EmbeddedWorker(concurrency, extra_env)


def stop(worker: EmbeddedWorker, timeout_s: float = 15.0) -> int | None:
    return worker.stop(timeout_s)
