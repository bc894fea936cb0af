"""Browser-test harness: a live ShaftLab server on loopback and Debian's Chromium via Playwright.

The server is the real one, ``shaftlab serve`` started as a subprocess against a temporary data
directory (SQLite file and embedded job queue), so the page talks to the same API a lab would:
it migrates, bootstraps the lab and admin from ``SHAFTLAB_ADMIN_*`` (app/labs/bootstrap.py) and
runs the embedded job worker.  Without ``app/commands/serve.py`` it falls back to plain uvicorn
with the database prepared here, and the job test fails for want of a worker.

Screenshots go to ``$SHAFTLAB_ARTIFACTS/screenshots`` (default ``./test-artifacts/screenshots``).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 800}
ADMIN_USERNAME = "fitter-admin"
ADMIN_PASSWORD = "browser-tests-password-1"
LAB_NAME = "Browser test lab"
SERVER_START_TIMEOUT_S = 60.0
SERVE_COMMAND = ROOT / "app" / "commands" / "serve.py"

pytestmark = pytest.mark.browser


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _server_env(data_dir: Path, port: int) -> dict[str, str]:
    env = dict(os.environ)
    db_url = f"sqlite:///{data_dir / 'shaftlab.db'}"
    for prefix in ("", "SHAFTLAB_"):
        env[f"{prefix}DATA_DIR"] = str(data_dir)
        env[f"{prefix}DATABASE_URL"] = db_url
        env[f"{prefix}HOST"] = "127.0.0.1"
        env[f"{prefix}PORT"] = str(port)
    env["SHAFTLAB_ADMIN_USERNAME"] = ADMIN_USERNAME
    env["SHAFTLAB_ADMIN_PASSWORD"] = ADMIN_PASSWORD
    env["SHAFTLAB_LAB_NAME"] = LAB_NAME
    env["SHAFTLAB_ADMIN_LAB"] = LAB_NAME
    env.pop("BROKER_URL", None)
    env.pop("SHAFTLAB_BROKER_URL", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


# Run in a subprocess, with the server's environment, so this pytest process never caches
# settings or an engine for the temporary database.
_PREPARE_DB = """
from sqlalchemy import select
from app.core.migrate import upgrade
from app.core.db import session_scope
from app.labs import service
from app.labs.models import Lab, User
import os
upgrade(os.environ["DATABASE_URL"])
with session_scope() as s:
    if s.scalar(select(User).where(User.username == os.environ["SHAFTLAB_ADMIN_USERNAME"])) is None:
        lab = s.scalar(select(Lab).where(Lab.name == os.environ["SHAFTLAB_LAB_NAME"]))
        lab = lab or service.create_lab(s, os.environ["SHAFTLAB_LAB_NAME"])
        service.create_user(s, lab.id, os.environ["SHAFTLAB_ADMIN_USERNAME"], os.environ["SHAFTLAB_ADMIN_PASSWORD"], "admin")
"""


def _server_command(port: int) -> list[str]:
    if SERVE_COMMAND.exists():
        return [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port)]
    return [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1", "--port", str(port),
            "--log-level", "warning"]


@dataclass
class LiveServer:
    base_url: str
    data_dir: Path
    username: str
    password: str
    log_path: Path

    session_cookies: dict[str, str] | None = None

    def login(self) -> dict[str, str]:
        """Sign in once; the cookies are shared by every test (the API limits logins per minute)."""
        if self.session_cookies is None:
            r = httpx.post(f"{self.base_url}/api/v1/auth/login",
                           json={"username": self.username, "password": self.password}, timeout=60.0)
            r.raise_for_status()
            self.session_cookies = dict(r.cookies)
        return self.session_cookies

    def api(self) -> httpx.Client:
        """An API client signed in as the test lab's admin (session cookie + CSRF header)."""
        cookies = self.login()
        return httpx.Client(base_url=self.base_url, timeout=60.0, cookies=cookies,
                            headers={"X-CSRF-Token": cookies["shaftlab_csrf"]})

    def log_tail(self, chars: int = 4000) -> str:
        return self.log_path.read_text(errors="replace")[-chars:] if self.log_path.exists() else ""


@contextmanager
def running_server(data_dir: Path):
    """Start ShaftLab on a free loopback port with its data in ``data_dir``; yield a LiveServer."""
    port = _free_port()
    env = _server_env(data_dir, port)
    if not SERVE_COMMAND.exists():
        # Plain uvicorn neither migrates nor bootstraps, so do both here.
        prep = subprocess.run([sys.executable, "-c", _PREPARE_DB], cwd=ROOT, env=env, capture_output=True, text=True)
        if prep.returncode != 0:
            raise RuntimeError(f"could not prepare the test database:\n{prep.stderr[-3000:]}")
    log_path = data_dir / "server.log"
    log = open(log_path, "w")  # noqa: SIM115 - held open for the server's life
    proc = subprocess.Popen(_server_command(port), cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    server = LiveServer(f"http://127.0.0.1:{port}", data_dir, ADMIN_USERNAME, ADMIN_PASSWORD, log_path)
    try:
        deadline = time.monotonic() + SERVER_START_TIMEOUT_S
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"the server exited with {proc.returncode}:\n{server.log_tail()}")
            try:
                if httpx.get(f"{server.base_url}/api/v1/health", timeout=2.0).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"the server did not answer within {SERVER_START_TIMEOUT_S:g} s:\n{server.log_tail()}")
            time.sleep(0.2)
        yield server
    finally:
        # SIGTERM lets `shaftlab serve` stop its embedded worker before it exits.
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=40)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()


@pytest.fixture(scope="session")
def live_server(tmp_path_factory) -> LiveServer:
    try:
        with running_server(tmp_path_factory.mktemp("shaftlab-data")) as server:
            yield server
    except RuntimeError as err:
        pytest.fail(str(err))


@pytest.fixture(scope="session")
def screenshots_dir() -> Path:
    base = Path(os.environ.get("SHAFTLAB_ARTIFACTS", ROOT / "test-artifacts"))
    path = base / "screenshots"
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium package (apt-get install chromium)")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture()
def context(browser, live_server):
    """A fresh browser context at 1280x800, carrying the shared session cookies."""
    ctx = browser.new_context(viewport=VIEWPORT, base_url=live_server.base_url)
    ctx.add_cookies([{"name": name, "value": value, "url": live_server.base_url}
                     for name, value in live_server.login().items()])
    yield ctx
    ctx.close()


@pytest.fixture()
def page(context):
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.js_errors = errors
    yield page
    page.close()


@pytest.fixture()
def shot(screenshots_dir):
    """shot(page, name, full_page=False): save the 1280x800 viewport (and optionally the whole page)."""

    def take(page, name: str, *, full_page: bool = False) -> Path:
        path = screenshots_dir / f"{name}.png"
        page.evaluate("() => { document.activeElement?.blur(); window.scrollTo(0, 0); }")
        page.wait_for_timeout(300)  # let Plotly's transitions settle
        page.screenshot(path=str(path))
        if full_page:
            page.screenshot(path=str(screenshots_dir / f"{name}-full.png"), full_page=True)
        return path

    return take
