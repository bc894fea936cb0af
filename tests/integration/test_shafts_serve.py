"""`shaftlab serve` as the README starts it: migrates an empty data directory, bootstraps the first
lab, serves /docs and accepts the sample CSV upload (issue 3)."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_on_an_empty_data_dir(tmp_path):
    port = _free_port()
    env = {k: v for k, v in os.environ.items()
           if k.removeprefix("SHAFTLAB_") not in ("DATABASE_URL", "BROKER_URL", "ADMIN_PASSWORD", "ADMIN_API_KEY")}
    env.update({"DATA_DIR": str(tmp_path / "data"), "EMBEDDED_WORKER": "false", "PYTHONUNBUFFERED": "1"})
    log = (tmp_path / "serve.log").open("w+")
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port)], cwd=tmp_path, env=env,
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/api/v1/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.3)
            assert proc.poll() is None, Path(log.name).read_text()
        assert httpx.get(f"{base}/docs").status_code == 200
        output = Path(log.name).read_text()
        key = re.search(r"slk_[0-9a-f]{12}_\S+", output)
        assert key, output
        r = httpx.post(f"{base}/api/v1/shafts/upload", headers={"Authorization": f"Bearer {key.group(0)}"},
                       files={"file": ("sample_profile.csv", (ROOT / "examples" / "sample_profile.csv").read_bytes())},
                       data={"name": "Sample", "length_in": "46", "mass_g": "65"})
        assert r.status_code == 201, r.text
        assert r.json()["measurement_count"] == 1
        assert (tmp_path / "data" / "shaftlab.db").is_file()
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
        log.close()
