"""Simulations API (issue 5) on SQLite and PostgreSQL: flight, impact, swing by shaft_id or inline points."""

from __future__ import annotations

import numpy as np
import pytest

POS_MM = np.arange(125.0, 976.0, 50.0)
POINTS = [{"position_mm": float(x), "ei_nm2": float(30.0 + 80.0 * (x - 125.0) / 850.0)} for x in POS_MM]
PROFILE = {"points": POINTS, "length_in": 45.0, "mass_g": 65.0}


def test_flight_and_impact(api_client, lab_key):
    r = api_client.post("/api/v1/simulations/flight", headers=lab_key.headers,
                        json={"ball_speed_mph": 167, "launch_deg": 10.9, "spin_rpm": 2686, "include_trajectory": False})
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["carry_yd"] == pytest.approx(275.0, rel=0.03) and "trajectory" not in d
    r = api_client.post("/api/v1/simulations/impact", headers=lab_key.headers,
                        json={"club_speed_mph": 113, "dynamic_loft_deg": 11.4, "attack_deg": -1.3,
                              "impact_height_mm": 8})
    assert r.status_code == 200, r.text
    assert r.json()["ball_speed_mph"] == pytest.approx(167.0, rel=0.03)


def test_bad_bodies_are_422_naming_the_field(api_client, lab_key):
    r = api_client.post("/api/v1/simulations/flight", headers=lab_key.headers,
                        json={"ball_speed_mph": 167, "launch_deg": 10.9, "spin_rpm": 2686, "coefficient_set": "nope"})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "coefficient_set"]
    r = api_client.post("/api/v1/simulations/impact", headers=lab_key.headers,
                        json={"club_speed_mph": 113, "dynamic_loft_deg": 11, "head": {"cor": 0.9}})
    assert r.status_code == 422
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers, json={"head_speed_mph": 110})
    assert r.status_code == 422  # neither shaft_id nor profile


def test_swing_inline_and_by_shaft_id_agree_and_other_lab_404(api_client, lab_key, make_lab_key):
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers,
                        json={"profile": PROFILE, "head_speed_mph": 105})
    assert r.status_code == 200, r.text
    inline = r.json()
    assert inline["impact"]["head_speed_mph"] == pytest.approx(105.0, abs=0.1)
    assert {"impact", "launch", "flight", "swing"} <= set(inline)
    assert "trajectory" not in inline["flight"]  # only when asked
    r = api_client.post("/api/v1/shafts", headers=lab_key.headers,
                        json={"name": "sim shaft", "length_in": 45.0, "mass_g": 65.0, "butt_diameter_in": 0.6,
                              "measurement": {"points": POINTS}})
    assert r.status_code == 201, r.text
    shaft_id = r.json()["id"]
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers,
                        json={"shaft_id": shaft_id, "head_speed_mph": 105})
    assert r.status_code == 200, r.text
    assert r.json()["impact"]["dynamic_loft_deg"] == pytest.approx(inline["impact"]["dynamic_loft_deg"], abs=1e-9)
    other = make_lab_key()
    r = api_client.post("/api/v1/simulations/swing", headers=other.headers,
                        json={"shaft_id": shaft_id, "head_speed_mph": 105})
    assert r.status_code == 404


def test_swing_trajectory_when_asked_lands_at_its_carry(api_client, lab_key):
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers,
                        json={"profile": PROFILE, "head_speed_mph": 105, "include_trajectory": True})
    assert r.status_code == 200, r.text
    shot = r.json()
    tr = shot["flight"]["trajectory"]
    # Same shape as the flight route's: fly the swing's own launch there and compare.
    launch = shot["launch"]
    r = api_client.post("/api/v1/simulations/flight", headers=lab_key.headers,
                        json={k: launch[k] for k in ("ball_speed_mph", "launch_deg", "spin_rpm", "spin_axis_deg",
                                                     "direction_deg")}
                        | {"coefficient_set": shot["flight"]["coefficient_set"]})
    assert r.status_code == 200, r.text
    flown = r.json()["trajectory"]
    assert set(tr) == set(flown) == {"t_s", "downrange_yd", "right_yd", "height_yd"}
    n = len(tr["t_s"])
    assert n > 10 and all(len(v) == n for v in tr.values())
    assert tr["downrange_yd"][-1] == pytest.approx(flown["downrange_yd"][-1], abs=1e-6)
    carry_yd = shot["flight"]["carry_yd"]
    assert tr["downrange_yd"][-1] == pytest.approx(carry_yd, abs=0.1)  # a near-straight shot
    assert np.hypot(tr["downrange_yd"][-1], tr["right_yd"][-1]) == pytest.approx(carry_yd, abs=1e-9)
    assert tr["height_yd"][0] == pytest.approx(0.0, abs=1e-9) and max(tr["height_yd"]) == pytest.approx(shot["flight"]["apex_yd"], abs=0.05)


def test_swing_include_trajectory_must_be_a_boolean(api_client, lab_key):
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers,
                        json={"profile": PROFILE, "head_speed_mph": 105, "include_trajectory": "maybe"})
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "include_trajectory"] and err["type"] == "bool_parsing"


def test_needs_a_credential(api_client):
    r = api_client.post("/api/v1/simulations/flight", json={"ball_speed_mph": 167, "launch_deg": 10.9, "spin_rpm": 2686})
    assert r.status_code == 401
