"""The shaft library API on SQLite and PostgreSQL: CRUD, lists, measurements, idempotency,
export/import and lab isolation (issue 3)."""

from __future__ import annotations

import json

import pytest

from app.physics.profile import STANDARD_POSITIONS_MM

EI_NM2 = [25.0 + 5.0 * i for i in range(18)]
API = "/api/v1/shafts"


def points(scale: float = 1.0) -> list[dict]:
    return [{"position_mm": p, "ei_nm2": e * scale} for p, e in zip(STANDARD_POSITIONS_MM, EI_NM2, strict=True)]


def csv_text(sep: str = ",", scale: float = 1.0) -> str:
    rows = [f"position_mm{sep}ei_nm2"] + [f"{p:g}{sep}{e * scale:g}" for p, e in zip(STANDARD_POSITIONS_MM, EI_NM2, strict=True)]
    return "\n".join(rows) + "\n"


def shaft_body(name: str = "Ventus Blue 6S", **extra) -> dict:
    body = {"name": name, "manufacturer": "Fujikura", "model": "Ventus", "flex": "S", "length_in": 46.0,
            "mass_g": 65.0, "balance_point_in": 23.5, "tip_diameter_in": 0.335, "butt_diameter_in": 0.62,
            "torque_deg": 3.2, "notes": "demo", "tags": ["driver", "demo"]}
    body.update(extra)
    return body


def create(client, headers, **extra) -> dict:
    r = client.post(API, json=shaft_body(**extra), headers=headers)
    assert r.status_code == 201, r.text
    return r.json()


def test_create_get_update_delete(api_client, lab_key):
    h = lab_key.headers
    shaft = create(api_client, h, measurement={"points": points(), "source": "EI rig 2"})
    assert shaft["tags"] == ["demo", "driver"]
    assert shaft["measurement_count"] == 1 and shaft["latest_measurement_id"] is not None
    for key in ("length_in", "mass_g", "balance_point_in", "tip_diameter_in", "butt_diameter_in", "torque_deg"):
        assert shaft[key] == shaft_body()[key]

    got = api_client.get(f"{API}/{shaft['id']}", headers=h).json()
    assert got == shaft

    r = api_client.patch(f"{API}/{shaft['id']}", json={"flex": "X", "tags": ["fitting"], "torque_deg": None},
                         headers=h)
    assert r.status_code == 200, r.text
    assert r.json()["flex"] == "X" and r.json()["tags"] == ["fitting"] and r.json()["torque_deg"] is None
    assert r.json()["updated_at"] >= shaft["updated_at"]

    assert api_client.delete(f"{API}/{shaft['id']}", headers=h).status_code == 204
    assert api_client.get(f"{API}/{shaft['id']}", headers=h).status_code == 404


def test_delete_removes_measurements_tags_and_analyses(api_client, lab_key, lab_row_counts):
    h = lab_key.headers
    shaft = create(api_client, h, measurement={"points": points()})
    assert api_client.get(f"{API}/{shaft['id']}/analysis", headers=h).status_code == 200
    assert lab_row_counts(lab_key.lab_id)["analyses"] == 1
    assert api_client.delete(f"{API}/{shaft['id']}", headers=h).status_code == 204
    counts = lab_row_counts(lab_key.lab_id)
    assert {k: v for k, v in counts.items() if k != "idempotency_keys"} == {
        "shafts": 0, "shaft_tags": 0, "measurement_sets": 0, "analyses": 0}


def test_upload_csv_creates_shaft_with_measurement(api_client, lab_key):
    h = lab_key.headers
    r = api_client.post(f"{API}/upload", headers=h,
                        files={"file": ("rig.csv", "\ufeff" + csv_text(";"), "text/csv")},
                        data={"name": "Upload", "length_in": "45", "mass_g": "62", "flex": "R",
                              "tags": "rack-a, driver", "external_id": "rig-0001"})
    assert r.status_code == 201, r.text
    shaft = r.json()
    assert shaft["tags"] == ["driver", "rack-a"] and shaft["measurement_count"] == 1
    m = api_client.get(f"{API}/{shaft['id']}/measurements/{shaft['latest_measurement_id']}", headers=h).json()
    assert [p["ei_nm2"] for p in m["points"]] == EI_NM2
    assert m["external_id"] == "rig-0001" and m["source"] == "rig.csv"


def test_measurement_history_is_kept(api_client, lab_key):
    h = lab_key.headers
    shaft = create(api_client, h, measurement={"points": points()})
    r = api_client.post(f"{API}/{shaft['id']}/measurements", json={"points": points(1.1), "source": "re-measure"},
                        headers=h)
    assert r.status_code == 201, r.text
    r2 = api_client.post(f"{API}/{shaft['id']}/measurements", headers=h,
                         files={"file": ("b.csv", csv_text(",", 1.2), "text/csv")}, data={"external_id": "b"})
    assert r2.status_code == 201, r2.text
    history = api_client.get(f"{API}/{shaft['id']}/measurements", headers=h).json()
    assert [m["id"] for m in history] == sorted(m["id"] for m in history) and len(history) == 3
    got = api_client.get(f"{API}/{shaft['id']}", headers=h).json()
    assert got["measurement_count"] == 3 and got["latest_measurement_id"] == r2.json()["id"]
    first = api_client.get(f"{API}/{shaft['id']}/measurements/{history[0]['id']}", headers=h).json()
    assert [p["ei_nm2"] for p in first["points"]] == EI_NM2


def test_analysis_is_computed_once_for_the_latest_measurement(api_client, lab_key, lab_row_counts):
    h = lab_key.headers
    shaft = create(api_client, h, measurement={"points": points()})
    first = api_client.get(f"{API}/{shaft['id']}/analysis", headers=h)
    assert first.status_code == 200, first.text
    body = first.json()
    assert body["measurement_id"] == shaft["latest_measurement_id"]
    zonal = body["result"]["zonal"]
    assert [z["cantilever_mm"] for z in zonal] == [991, 787, 584, 381]
    assert all(z["cpm"] > 0 for z in zonal)
    assert zonal[0]["cpm"] < zonal[-1]["cpm"]  # a shorter free length vibrates faster
    again = api_client.get(f"{API}/{shaft['id']}/analysis", headers=h).json()
    assert again["analysis_id"] == body["analysis_id"]
    assert lab_row_counts(lab_key.lab_id)["analyses"] == 1

    stiffer = api_client.post(f"{API}/{shaft['id']}/measurements", json={"points": points(1.5)}, headers=h).json()
    newer = api_client.get(f"{API}/{shaft['id']}/analysis", headers=h).json()
    assert newer["measurement_id"] == stiffer["id"]
    assert newer["result"]["zonal"][0]["cpm"] > zonal[0]["cpm"]


def test_analysis_of_a_shaft_without_measurements_is_404(api_client, lab_key):
    shaft = create(api_client, lab_key.headers)
    r = api_client.get(f"{API}/{shaft['id']}/analysis", headers=lab_key.headers)
    assert r.status_code == 404 and "measurement" in r.json()["detail"]


def test_list_filters_sort_and_pagination(api_client, lab_key):
    h = lab_key.headers
    create(api_client, h, name="Alpha 60", manufacturer="Fujikura", flex="S", tags=["driver"])
    create(api_client, h, name="Beta 70", manufacturer="Mitsubishi", flex="X", tags=["iron", "rack-b"])
    create(api_client, h, name="Gamma 50", manufacturer="fujikura", flex="r", tags=["driver", "rack-b"])
    create(api_client, h, name="100%_odd", manufacturer="Acme", flex="S", tags=[])

    def names(**params):
        r = api_client.get(API, params=params, headers=h)
        assert r.status_code == 200, r.text
        return [s["name"] for s in r.json()["items"]], r.json()["total"]

    assert names(q="FUJI") == (["Alpha 60", "Gamma 50"], 2)
    assert names(q="a 7") == (["Beta 70"], 1)
    assert names(q="%_") == (["100%_odd"], 1)  # LIKE wildcards are literal
    assert names(manufacturer="FUJIKURA") == (["Alpha 60", "Gamma 50"], 2)
    assert names(flex="R") == (["Gamma 50"], 1)
    assert names(tag="rack-b") == (["Beta 70", "Gamma 50"], 2)
    assert names(tag="driver", flex="s") == (["Alpha 60"], 1)
    assert names(sort="-name")[0] == ["Gamma 50", "Beta 70", "Alpha 60", "100%_odd"]
    assert names(sort="-created_at")[0][0] == "100%_odd"
    page1 = api_client.get(API, params={"page_size": 3, "page": 1}, headers=h).json()
    page2 = api_client.get(API, params={"page_size": 3, "page": 2}, headers=h).json()
    assert (page1["total"], page1["page_size"], len(page1["items"]), len(page2["items"])) == (4, 3, 3, 1)
    assert not {s["id"] for s in page1["items"]} & {s["id"] for s in page2["items"]}


def test_another_labs_shaft_is_404(api_client, lab_key, make_lab_key):
    other = make_lab_key()
    shaft = create(api_client, lab_key.headers, measurement={"points": points()})
    sid = shaft["id"]
    for method, path, kw in [("get", f"{API}/{sid}", {}), ("patch", f"{API}/{sid}", {"json": {"flex": "X"}}),
                             ("delete", f"{API}/{sid}", {}), ("get", f"{API}/{sid}/measurements", {}),
                             ("post", f"{API}/{sid}/measurements", {"json": {"points": points()}}),
                             ("get", f"{API}/{sid}/analysis", {}), ("get", f"{API}/{sid}/export", {}),
                             ("get", f"{API}/{sid}/measurements/{shaft['latest_measurement_id']}", {})]:
        r = getattr(api_client, method)(path, headers=other.headers, **kw)
        assert r.status_code == 404, (method, path, r.status_code)
    assert api_client.get(API, headers=other.headers).json()["total"] == 0
    assert api_client.get(f"{API}/{sid}", headers=lab_key.headers).json()["flex"] == "S"


def test_auth_is_required_and_scopes_apply(api_client, make_lab_key):
    assert api_client.get(API).status_code == 401
    reader = make_lab_key(scopes="read", role="readonly")
    assert api_client.get(API, headers=reader.headers).status_code == 200
    assert api_client.post(API, json=shaft_body(), headers=reader.headers).status_code == 403


def test_idempotency_key_replays_the_original_response(api_client, lab_key, lab_row_counts):
    h = {**lab_key.headers, "Idempotency-Key": "sync-42"}
    body = shaft_body(measurement={"points": points()})
    first = api_client.post(API, json=body, headers=h)
    retry = api_client.post(API, json=body, headers=h)
    assert first.status_code == retry.status_code == 201
    assert retry.json() == first.json() and retry.headers.get("Idempotent-Replayed") == "true"
    assert lab_row_counts(lab_key.lab_id)["shafts"] == 1
    other = api_client.post(API, json=shaft_body(name="Different"), headers=h)
    assert other.status_code == 422
    assert other.json()["detail"][0]["loc"] == ["header", "Idempotency-Key"]
    assert lab_row_counts(lab_key.lab_id)["shafts"] == 1


def test_idempotency_key_on_upload(api_client, lab_key, lab_row_counts):
    h = {**lab_key.headers, "Idempotency-Key": "upload-1"}
    send = {"files": {"file": ("a.csv", csv_text(), "text/csv")}, "data": {"name": "U", "length_in": "45",
                                                                            "mass_g": "60"}}
    first = api_client.post(f"{API}/upload", headers=h, **send)
    retry = api_client.post(f"{API}/upload", headers=h, **send)
    assert first.status_code == 201 and retry.json() == first.json()
    assert lab_row_counts(lab_key.lab_id)["measurement_sets"] == 1


def test_idempotency_keys_are_per_lab(api_client, lab_key, make_lab_key):
    other = make_lab_key()
    a = api_client.post(API, json=shaft_body(), headers={**lab_key.headers, "Idempotency-Key": "k"})
    b = api_client.post(API, json=shaft_body(), headers={**other.headers, "Idempotency-Key": "k"})
    assert a.status_code == b.status_code == 201 and a.json()["id"] != b.json()["id"]


def test_a_failed_request_does_not_burn_its_idempotency_key(api_client, lab_key):
    h = {**lab_key.headers, "Idempotency-Key": "fix-and-retry"}
    bad = shaft_body(measurement={"points": points()[:2]})
    assert api_client.post(API, json=bad, headers=h).status_code == 422
    assert api_client.post(API, json=shaft_body(measurement={"points": points()}), headers=h).status_code == 201


def test_external_id_retry_returns_the_original_measurement(api_client, lab_key, lab_row_counts):
    h = lab_key.headers
    shaft = create(api_client, h)
    url = f"{API}/{shaft['id']}/measurements"
    first = api_client.post(url, json={"points": points(), "external_id": "rig-7"}, headers=h)
    retry = api_client.post(url, json={"points": points(), "external_id": "rig-7"}, headers=h)
    assert first.status_code == 201 and retry.status_code == 200
    assert retry.json()["id"] == first.json()["id"]
    clash = api_client.post(url, json={"points": points(1.1), "external_id": "rig-7"}, headers=h)
    assert clash.status_code == 409 and clash.json()["detail"][0]["loc"] == ["body", "external_id"]
    assert lab_row_counts(lab_key.lab_id)["measurement_sets"] == 1
    # The same machine id on another shaft is another measurement.
    other = create(api_client, h, name="other")
    assert api_client.post(f"{API}/{other['id']}/measurements", json={"points": points(), "external_id": "rig-7"},
                           headers=h).status_code == 201


def test_concurrent_retries_store_one_measurement(api_client, lab_key, lab_row_counts):
    from concurrent.futures import ThreadPoolExecutor

    h = {**lab_key.headers, "Idempotency-Key": "race"}
    shaft = create(api_client, lab_key.headers)
    url = f"{API}/{shaft['id']}/measurements"
    with ThreadPoolExecutor(6) as pool:
        results = list(pool.map(lambda _: api_client.post(url, json={"points": points(), "external_id": "e"},
                                                          headers=h), range(6)))
    assert {r.status_code for r in results} <= {200, 201}, [r.text for r in results]
    assert len({r.json()["id"] for r in results}) == 1
    assert lab_row_counts(lab_key.lab_id)["measurement_sets"] == 1


def test_bulk_import_and_json_export_round_trip(api_client, lab_key, make_lab_key):
    h = lab_key.headers
    rack = {"shafts": [
        {**shaft_body(f"rack-{i}", tags=["rack"]),
         "measurements": [{"points": points(1 + i / 10), "external_id": f"m{i}a"},
                          {"points": points(1.05 + i / 10), "external_id": f"m{i}b",
                           "measured_frequencies": [{"cantilever_mm": 991, "cpm": 250 + i}]}]}
        for i in range(5)]}
    r = api_client.post(f"{API}/bulk", json=rack, headers=h)
    assert r.status_code == 201, r.text
    assert r.json()["created"] == 5 and all(s["measurement_count"] == 2 for s in r.json()["items"])

    export = api_client.get(f"{API}/export", params={"format": "json"}, headers=h).json()
    assert export["format"] == "shaftlab.library.v1" and len(export["shafts"]) == 5

    other = make_lab_key()
    r2 = api_client.post(f"{API}/bulk", json=export, headers=other.headers)
    assert r2.status_code == 201, r2.text
    again = api_client.get(f"{API}/export", params={"format": "json"}, headers=other.headers).json()
    assert again["shafts"] == export["shafts"]

    one = api_client.get(f"{API}/{r.json()['items'][0]['id']}/export", headers=h).json()
    assert one["shafts"] == export["shafts"][:1]


def test_csv_exports(api_client, lab_key):
    h = lab_key.headers
    shaft = create(api_client, h, measurement={"points": points()})
    r = api_client.get(f"{API}/{shaft['id']}/export", params={"format": "csv"}, headers=h)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    reup = api_client.post(f"{API}/{shaft['id']}/measurements", headers=h,
                           files={"file": ("export.csv", r.content, "text/csv")})
    assert reup.status_code == 201, reup.text
    assert [p["ei_nm2"] for p in reup.json()["points"]] == EI_NM2

    lib = api_client.get(f"{API}/export", params={"format": "csv"}, headers=h)
    lines = lib.text.strip().splitlines()
    assert lines[0].startswith("id,name,manufacturer") and len(lines) == 2
    assert "demo|driver" in lines[1]


def test_openapi_documents_the_routes(api_client):
    spec = api_client.get("/api/v1/openapi.json").json()
    for path in ("/api/v1/shafts", "/api/v1/shafts/upload", "/api/v1/shafts/bulk", "/api/v1/shafts/export",
                 "/api/v1/shafts/{shaft_id}", "/api/v1/shafts/{shaft_id}/measurements",
                 "/api/v1/shafts/{shaft_id}/analysis", "/api/v1/shafts/{shaft_id}/export"):
        assert path in spec["paths"], path
    assert api_client.get("/docs").status_code == 200
    json.dumps(spec)


@pytest.mark.parametrize("sort", ["name", "-mass_g", "created_at"])
def test_sort_keys_are_accepted(api_client, lab_key, sort):
    assert api_client.get(API, params={"sort": sort}, headers=lab_key.headers).status_code == 200


def test_idempotency_keys_expire_after_a_day(api_client, lab_key):
    from datetime import UTC, datetime, timedelta

    from sqlalchemy import update

    from app.core.db import session_scope
    from app.shafts.models import IdempotencyKey

    h = {**lab_key.headers, "Idempotency-Key": "old"}
    assert api_client.post(API, json=shaft_body(), headers=h).status_code == 201
    assert api_client.post(API, json=shaft_body(name="other"), headers=h).status_code == 422
    with session_scope() as s:
        s.execute(update(IdempotencyKey).where(IdempotencyKey.lab_id == lab_key.lab_id)
                  .values(created_at=datetime.now(UTC) - timedelta(hours=25)))
    r = api_client.post(API, json=shaft_body(name="other"), headers=h)
    assert r.status_code == 201 and r.json()["name"] == "other"
