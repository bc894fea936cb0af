"""Schemathesis against our own OpenAPI schema, in process over ASGI, with a valid admin key.

Every operation gets a bounded number of generated requests (valid and invalid, and with path
parameters drawn from ids that really exist), and none may answer 5xx. Afterwards the database
must pass :func:`app.audit.integrity.integrity_problems`.

``SHAFTLAB_SCHEMATHESIS_EXAMPLES`` sets the examples per operation and generation mode (default 15,
about a minute on two busy cores).
"""

from __future__ import annotations

import os
import re
import secrets

import pytest
import schemathesis
from fastapi import routing as fastapi_routing
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode
from sqlalchemy import func, select, update

from app.audit.integrity import integrity_problems
from app.core.db import reset_engine, session_scope
from app.labs import service
from app.labs.models import ApiKey

pytestmark = pytest.mark.slow
EXAMPLES = int(os.environ.get("SHAFTLAB_SCHEMATHESIS_EXAMPLES", "15"))
POINTS = [{"position_mm": float(x), "ei_nm2": 25.0 + 0.04 * x} for x in range(0, 1101, 100)]
# Logging in and out is about browser cookies; the key-authenticated run has nothing to find there
# that test_auth_session.py does not cover, and a flood of logins only trips the login limit.
SKIP = {("POST", "/api/v1/auth/login"), ("POST", "/api/v1/auth/logout")}


@pytest.fixture()
def app(app_env, monkeypatch):
    """The real app on the migrated session database of tests/conftest.py (SQLite and PostgreSQL)."""
    # Rate limits are tested elsewhere; here they would only turn the run into 429s.
    monkeypatch.setenv("WRITE_RATE_PER_MINUTE", "1000000")
    monkeypatch.setenv("JOB_RATE_PER_MINUTE", "1000000")
    reset_engine()
    from app.main import create_app

    return create_app()


def seed(client: TestClient, headers: dict[str, str]) -> dict[str, list[int]]:
    """A few real resources, so generated path parameters can hit existing rows."""
    ids: dict[str, list[int]] = {"shaft_id": [], "measurement_id": [], "job_id": [], "user_id": [],
                                 "api_key_id": []}
    for i in range(3):
        r = client.post("/api/v1/shafts", headers=headers, json={
            "name": f"seed {i}", "length_in": 45.0, "mass_g": 60.0 + i, "tags": ["seed"],
            "measurement": {"points": POINTS}})
        assert r.status_code == 201, r.text
        ids["shaft_id"].append(r.json()["id"])
        ids["measurement_id"].append(r.json()["latest_measurement_id"])
    r = client.post("/api/v1/jobs", headers=headers, json={"kind": "probe", "params": {}})
    if r.status_code == 202:
        ids["job_id"].append(r.json()["id"])
    r = client.post("/api/v1/lab/users", headers=headers, json={"username": f"seed-{secrets.token_hex(4)}",
                                                                 "password": "a long password"})
    ids["user_id"].append(r.json()["id"])
    r = client.post("/api/v1/lab/api-keys", headers=headers, json={"scopes": ["read"]})
    ids["api_key_id"].append(r.json()["id"])
    return ids


def operation_strategy(operation, ids: dict[str, list[int]]) -> st.SearchStrategy:
    strategies = [operation.as_strategy(GenerationMode.POSITIVE), operation.as_strategy(GenerationMode.NEGATIVE)]
    names = [p.name for p in operation.path_parameters]
    if names and all(ids.get(n) for n in names):
        strategies.append(st.fixed_dictionaries({n: st.sampled_from(ids[n]) for n in names}).flatmap(
            lambda params: operation.as_strategy(GenerationMode.POSITIVE, path_parameters=params)))
    return st.one_of(strategies)


def exercise(operation, ids, headers, key_id, server_errors: list[str], calls: dict[str, int],
             statuses: dict[str, set[int]]) -> None:
    """Run the generated requests of one operation, collecting 5xx answers."""

    @settings(max_examples=EXAMPLES * 2, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(case=operation_strategy(operation, ids))
    def run(case) -> None:
        calls["n"] += 1
        try:
            response = case.call(headers=headers)
        except Exception as exc:  # noqa: BLE001 - an unhandled exception is what a 500 is made of
            server_errors.append(f"{case.method} {case.formatted_path} -> unhandled {exc.__class__.__name__}: "
                                 f"{str(exc)[:300]}\n  {case.as_curl_command()[:500]}")
            return
        statuses.setdefault(f"{operation.method.upper()} {operation.path}", set()).add(response.status_code)
        if response.status_code >= 500:
            server_errors.append(f"{case.method} {case.formatted_path} -> {response.status_code}: "
                                 f"{response.text[:300]}\n  {case.as_curl_command()[:500]}")
        # The run may revoke its own key through the admin API; undo that so it keeps testing.
        if operation.path.endswith("/revoke"):
            with session_scope() as s:
                s.execute(update(ApiKey).where(ApiKey.id == key_id).values(revoked_at=None))

    run()


def test_no_5xx_for_generated_requests_and_the_database_stays_consistent(app):
    client = TestClient(app)
    with session_scope() as s:
        lab = service.create_lab(s, f"fuzzed-{secrets.token_hex(4)}")
        key_row, key = service.create_api_key(s, lab.id, "read,write,jobs", "admin", "schemathesis")
        key_id = key_row.id
        other = service.create_lab(s, f"bystander-{secrets.token_hex(4)}")
        service.create_api_key(s, other.id, "read", "fitter")
    headers = {"Authorization": f"Bearer {key}"}
    ids = seed(client, headers)

    schema = schemathesis.openapi.from_asgi("/api/v1/openapi.json", app)
    server_errors: list[str] = []
    calls = {"n": 0}
    statuses: dict[str, set[int]] = {}
    operations = 0
    for result in schema.get_all_operations():
        operation = result.ok()
        if (operation.method.upper(), operation.path) in SKIP:
            continue
        operations += 1

        exercise(operation, ids, headers, key_id, server_errors, calls, statuses)
    assert operations >= 10, f"only {operations} operations in the schema"
    assert not server_errors, f"{len(server_errors)} server errors in {calls['n']} calls:\n" + "\n".join(
        server_errors[:20])
    assert calls["n"] >= operations * 5
    print(f"schemathesis: {calls['n']} calls over {operations} operations")
    for label, seen in sorted(statuses.items()):
        print(f"  {label}: {sorted(seen)}")
    # The key really authenticated: no operation only ever refused it, and many succeeded at least once
    # (random bodies rarely make a valid swing or calibration, so not all do).
    refused = [label for label, seen in statuses.items() if seen <= {401, 403}]
    assert not refused, refused
    succeeded = [label for label, seen in statuses.items() if any(200 <= c < 300 for c in seen)]
    assert len(succeeded) >= 0.4 * operations, statuses

    with session_scope() as s:
        problems = integrity_problems(s)
        assert not problems, problems
        # Nothing leaked into the bystander lab.
        from app.shafts.models import Shaft

        assert s.scalar(select(func.count()).select_from(Shaft).where(Shaft.lab_id == other.id)) == 0
    # What the API reports agrees with the database.
    page = client.get("/api/v1/shafts", headers=headers, params={"page_size": 200}).json()
    with session_scope() as s:
        from app.shafts.models import MeasurementSet, Shaft

        assert page["total"] == s.scalar(select(func.count()).select_from(Shaft).where(Shaft.lab_id == lab.id))
        for shaft in page["items"]:
            count = s.scalar(select(func.count()).select_from(MeasurementSet)
                             .where(MeasurementSet.shaft_id == shaft["id"]))
            assert shaft["measurement_count"] == count, shaft



HOSTILE_IDS = ("9223372036854775808", "18446744073709551616", "-1", "0", "abc", "1e3", "%00", "1.5")
HOSTILE_BODIES = (b"\xff\xfe{\"a\": 1}", b"}\xac\x01\x17", b"null", b"[]", b"\"text\"", b"{\"a\":",
                  b"[" * 5000 + b"]" * 5000, b"{\"points\": [{\"position_mm\": 1e400, \"ei_nm2\": NaN}]}")


HUGE = 2**63
# Integer ids inside bodies reach the database as they are.
HOSTILE_JSON = {
    "/api/v1/jobs": [{"kind": "analysis", "params": {"measurement_id": HUGE}},
                     {"kind": "sweep", "params": {"shaft_id": HUGE, "tip_mass_g": [200.0]}},
                     {"kind": "reanalysis", "params": {"shaft_ids": [HUGE, -HUGE - 2]}}],
}


def _routes(app) -> list[tuple[str, str]]:
    iter_contexts = getattr(fastapi_routing, "iter_route_contexts", None)
    found = []
    for route in (iter_contexts(app.routes) if iter_contexts else app.routes):
        path = getattr(route, "path", "")
        if path.startswith("/api/") and (method_set := getattr(route, "methods", None)):
            found += [(m, path) for m in sorted(method_set - {"HEAD", "OPTIONS"})]
    return found


def test_hostile_ids_and_bodies_never_give_5xx(app):
    """Deterministic edge cases that random generation may or may not reach, on every route."""
    client = TestClient(app, raise_server_exceptions=False)
    with session_scope() as s:
        lab = service.create_lab(s, f"hostile-{secrets.token_hex(4)}")
        _, key = service.create_api_key(s, lab.id, "read,write,jobs", "admin")
    headers = {"Authorization": f"Bearer {key}"}
    ids = seed(client, headers)
    problems = []
    for method, path in _routes(app):
        if path.endswith("/events") or (method, path) in SKIP:
            continue
        names = re.findall(r"{([^}]+)}", path)
        urls = [path.format(**{n: bad for n in names}) for bad in HOSTILE_IDS] if names else []
        real = path.format(**{n: (ids.get(n) or [1])[0] for n in names})
        for url in urls:
            r = client.request(method, url, headers=headers)
            if r.status_code >= 500:
                problems.append(f"{method} {url} -> {r.status_code} {r.text[:200]}")
        if method in ("POST", "PUT", "PATCH"):
            for body in HOSTILE_BODIES:
                r = client.request(method, real, headers={**headers, "Content-Type": "application/json"},
                                   content=body)
                if r.status_code >= 500:
                    problems.append(f"{method} {real} body {body[:30]!r} -> {r.status_code} {r.text[:200]}")
    for path, bodies in HOSTILE_JSON.items():
        for body in bodies:
            r = client.post(path, headers=headers, json=body)
            if r.status_code >= 500:
                problems.append(f"POST {path} {body} -> {r.status_code} {r.text[:200]}")
    assert not problems, "\n".join(problems)
    with session_scope() as s:
        assert not integrity_problems(s)
