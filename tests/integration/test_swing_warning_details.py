"""A swing's warnings reach the API twice, in the same order: ``golfer.warnings`` (text, lengths in inches)
and ``golfer.warning_details`` (templates with SI values, app/physics/swing/warning_text.py), on SQLite and
PostgreSQL."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.physics.swing.warning_text import render

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _reference_driver(length_in: float) -> dict:
    manifest = json.loads((EXAMPLES / "reference_shafts.json").read_text())["shafts"]["driver"]
    lines = (EXAMPLES / manifest["file"]).read_text().split()[1:]
    points = [{"position_mm": float(p), "ei_nm2": float(e)} for p, e in (line.split(",") for line in lines)]
    return {"points": points, "length_in": length_in, "mass_g": manifest["mass_g"] * length_in / manifest["length_in"]}


def test_a_1_in_longer_shaft_returns_its_warning_as_text_and_as_a_template_with_si_values(api_client, lab_key):
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers,
                        json={"profile": _reference_driver(46.0), "golfer": "pga-tour", "club": "driver"})
    assert r.status_code == 200, r.text
    g = r.json()["golfer"]
    assert g["length_difference_in"] == pytest.approx(1.0)
    assert len(g["warning_details"]) == len(g["warnings"]) >= 1
    for text, detail in zip(g["warnings"], g["warning_details"], strict=True):
        assert render(detail) == text
    (length,) = [d for d in g["warning_details"] if d["code"].startswith("length_")]
    assert length["code"] == "length_re_aimed"
    assert length["template"].startswith("this shaft is {length_difference} longer than the {own_length} shaft")
    assert length["values"] == {
        "length_difference": {"value": pytest.approx(0.0254, abs=1e-9), "unit": "m", "quantity": "length"},
        "own_length": {"value": pytest.approx(1.143, abs=1e-9), "unit": "m", "quantity": "length"}}
    assert g["warnings"][g["warning_details"].index(length)].startswith(
        "this shaft is 1.00 in longer than the 45.00 in shaft the golfer's drive was fitted on: the drive is re-aimed")
    assert "25.4 mm longer than the 1,143.0 mm shaft" in render(length, "si")

    # At the fit's own length: no warnings, and no details either.
    r = api_client.post("/api/v1/simulations/swing", headers=lab_key.headers,
                        json={"profile": _reference_driver(45.0), "golfer": "pga-tour", "club": "driver"})
    assert r.status_code == 200, r.text
    assert r.json()["golfer"]["warnings"] == [] and r.json()["golfer"]["warning_details"] == []
