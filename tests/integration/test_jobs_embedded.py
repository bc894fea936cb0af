"""Jobs on the embedded default: SQLite + kombu's filesystem transport, a real worker subprocess."""

from __future__ import annotations

import pytest
from jobs_harness import (
    backend_context,
    scenario_cancel_queued_and_published_late,
    scenario_cancel_running,
    scenario_chunk_time_limit,
    scenario_kill9_and_resume,
    scenario_library_kinds,
    scenario_success_with_progress,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def embedded_backend(sqlite_url, tmp_path_factory):
    with backend_context("embedded", sqlite_url, tmp_path_factory.mktemp("jobs-embedded")) as backend:
        yield backend


@pytest.fixture()
def backend(embedded_backend):
    embedded_backend.apply()
    yield embedded_backend
    embedded_backend.stop_all()


def test_job_succeeds_with_progress_visible(backend):
    scenario_success_with_progress(backend)


def test_kill9_worker_mid_job_then_new_worker_finishes(backend):
    scenario_kill9_and_resume(backend)


def test_cancel_running_job_within_5_s(backend):
    scenario_cancel_running(backend)


def test_cancel_queued_job_and_late_worker(backend):
    scenario_cancel_queued_and_published_late(backend)


def test_upload_analysis_reanalysis_and_sweep(backend):
    scenario_library_kinds(backend)


def test_chunk_over_its_time_limit_fails_the_job(backend):
    scenario_chunk_time_limit(backend)
