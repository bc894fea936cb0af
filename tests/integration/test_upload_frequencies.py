"""Measured zonal frequencies through the multipart routes (``POST /shafts/upload`` and
``POST /shafts/{id}/measurements``) on SQLite and PostgreSQL: stored as the JSON route stores
them, a malformed field is a 422 naming ``measured_frequencies`` with nothing stored, and the
idempotency fingerprint covers them."""

from __future__ import annotations

import json

import pytest

from app.physics.profile import STANDARD_POSITIONS_MM

API = "/api/v1/shafts"
EI_NM2 = [25.0 + 5.0 * i for i in range(18)]
META = {"name": "Measured upload", "length_in": "45", "mass_g": "65"}
MEASURED = [{"cantilever_mm": 991.0, "cpm": 300.5}, {"cantilever_mm": 787.0, "cpm": 380.0},
            {"cantilever_mm": 584.0, "cpm": 520.0}, {"cantilever_mm": 381.0, "cpm": 860.0}]


def csv_text(scale: float = 1.0) -> str:
    rows = ["position_mm,ei_nm2"] + [f"{p:g},{e * scale:g}" for p, e in zip(STANDARD_POSITIONS_MM, EI_NM2, strict=True)]
    return "\n".join(rows) + "\n"


def upload(client, lab_key, frequencies: str | None, key: str | None = None, **extra):
    data = {**META, **extra}
    if frequencies is not None:
        data["measured_frequencies"] = frequencies
    headers = {**lab_key.headers, **({"Idempotency-Key": key} if key else {})}
    return client.post(f"{API}/upload", headers=headers, data=data,
                       files={"file": ("rig.csv", csv_text(), "text/csv")})


def stored_frequencies(client, lab_key, shaft_id: int, measurement_id: int):
    r = client.get(f"{API}/{shaft_id}/measurements/{measurement_id}", headers=lab_key.headers)
    assert r.status_code == 200, r.text
    return r.json()["measured_frequencies"]


def test_upload_stores_the_measured_frequencies(api_client, lab_key):
    r = upload(api_client, lab_key, json.dumps(MEASURED))
    assert r.status_code == 201, r.text
    shaft = r.json()
    assert stored_frequencies(api_client, lab_key, shaft["id"], shaft["latest_measurement_id"]) == MEASURED
    # What the JSON route would store for the same content.
    body = {"name": "Same as JSON", "length_in": 45, "mass_g": 65, "measurement": {
        "points": [{"position_mm": p, "ei_nm2": e} for p, e in zip(STANDARD_POSITIONS_MM, EI_NM2, strict=True)],
        "measured_frequencies": MEASURED}}
    js = api_client.post(API, json=body, headers=lab_key.headers).json()
    assert stored_frequencies(api_client, lab_key, js["id"], js["latest_measurement_id"]) == MEASURED


@pytest.mark.parametrize("blank", [None, "", "  "])
def test_upload_without_frequencies_stores_none(api_client, lab_key, blank):
    r = upload(api_client, lab_key, blank)
    assert r.status_code == 201, r.text
    assert stored_frequencies(api_client, lab_key, r.json()["id"], r.json()["latest_measurement_id"]) is None


BAD = [
    ("not json", "[{cantilever_mm: 991}", ["body", "measured_frequencies"]),
    ("an object", json.dumps({"cantilever_mm": 991, "cpm": 300}), ["body", "measured_frequencies"]),
    ("negative cpm", json.dumps([{"cantilever_mm": 991, "cpm": -3}]), ["body", "measured_frequencies", "0", "cpm"]),
    ("NaN", '[{"cantilever_mm": 991, "cpm": 300}, {"cantilever_mm": 787, "cpm": NaN}]',
     ["body", "measured_frequencies", "1", "cpm"]),
    ("missing cpm", json.dumps([{"cantilever_mm": 991}]), ["body", "measured_frequencies", "0", "cpm"]),
    ("unknown key", json.dumps([{"cantilever_mm": 991, "cpm": 300, "hz": 5}]),
     ["body", "measured_frequencies", "0", "hz"]),
    ("too many", json.dumps([{"cantilever_mm": 100 + i, "cpm": 300} for i in range(33)]),
     ["body", "measured_frequencies"]),
    ("deeply nested", "[" * 4000 + "]" * 4000, ["body", "measured_frequencies"]),  # json.loads' recursion limit
    ("too long", json.dumps(MEASURED) + " " * 9000, ["body", "measured_frequencies"]),
]


@pytest.mark.parametrize(("text", "loc"), [(t, loc) for _, t, loc in BAD], ids=[name for name, _, _ in BAD])
def test_malformed_frequencies_are_a_422_and_store_nothing(api_client, lab_key, lab_row_counts, text, loc):
    before = lab_row_counts(lab_key.lab_id)
    r = upload(api_client, lab_key, text, key="bad-frequencies")
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc
    assert lab_row_counts(lab_key.lab_id) == before  # no shaft, no measurement set, no idempotency key


def test_idempotent_retry_replays_and_other_frequencies_are_refused(api_client, lab_key, lab_row_counts):
    first = upload(api_client, lab_key, json.dumps(MEASURED), key="upload-freq-1")
    assert first.status_code == 201, first.text
    counts = lab_row_counts(lab_key.lab_id)
    # Same content with other JSON layout: the parsed frequencies are what is fingerprinted.
    again = upload(api_client, lab_key, json.dumps(MEASURED, indent=2), key="upload-freq-1")
    assert again.status_code == 201 and again.headers.get("Idempotent-Replayed") == "true"
    assert again.json() == first.json()
    other = [{**MEASURED[0], "cpm": 301.0}, *MEASURED[1:]]
    refused = upload(api_client, lab_key, json.dumps(other), key="upload-freq-1")
    assert refused.status_code == 422
    assert refused.json()["detail"][0]["loc"] == ["header", "Idempotency-Key"]
    dropped = upload(api_client, lab_key, None, key="upload-freq-1")
    assert dropped.status_code == 422
    assert lab_row_counts(lab_key.lab_id) == counts


def test_measurement_multipart_takes_frequencies_too(api_client, lab_key, lab_row_counts):
    shaft = upload(api_client, lab_key, None).json()
    url = f"{API}/{shaft['id']}/measurements"
    files = {"file": ("again.csv", csv_text(1.2), "text/csv")}
    headers = {**lab_key.headers, "Idempotency-Key": "measure-freq-1"}
    r = api_client.post(url, headers=headers, files=files, data={"measured_frequencies": json.dumps(MEASURED)})
    assert r.status_code == 201, r.text
    assert r.json()["measured_frequencies"] == MEASURED
    assert stored_frequencies(api_client, lab_key, shaft["id"], r.json()["id"]) == MEASURED
    counts = lab_row_counts(lab_key.lab_id)
    replay = api_client.post(url, headers=headers, files=files, data={"measured_frequencies": json.dumps(MEASURED)})
    assert replay.status_code == 201 and replay.headers.get("Idempotent-Replayed") == "true"
    other = api_client.post(url, headers=headers, files=files,
                            data={"measured_frequencies": json.dumps(MEASURED[:2])})
    assert other.status_code == 422 and other.json()["detail"][0]["loc"] == ["header", "Idempotency-Key"]
    bad = api_client.post(url, headers=lab_key.headers, files=files, data={"measured_frequencies": "[1, 2"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "measured_frequencies"]
    assert lab_row_counts(lab_key.lab_id) == counts


def test_external_id_retry_with_other_frequencies_is_a_conflict(api_client, lab_key):
    shaft = upload(api_client, lab_key, None).json()
    url = f"{API}/{shaft['id']}/measurements"
    files = {"file": ("again.csv", csv_text(1.2), "text/csv")}
    first = api_client.post(url, headers=lab_key.headers, files=files,
                            data={"external_id": "rig-77", "measured_frequencies": json.dumps(MEASURED)})
    assert first.status_code == 201, first.text
    same = api_client.post(url, headers=lab_key.headers, files=files,
                           data={"external_id": "rig-77", "measured_frequencies": json.dumps(MEASURED)})
    assert same.status_code == 200 and same.json()["id"] == first.json()["id"]
    other = api_client.post(url, headers=lab_key.headers, files=files,
                            data={"external_id": "rig-77", "measured_frequencies": json.dumps(MEASURED[:1])})
    assert other.status_code == 409
