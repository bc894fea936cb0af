"""Seeding the live server's library through its API (what a lab's import would do)."""

from __future__ import annotations

import csv
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def read_points(csv_path: Path) -> list[dict[str, float]]:
    with open(csv_path, newline="", encoding="utf-8-sig") as f:
        return [{"position_mm": float(r["position_mm"]), "ei_nm2": float(r["ei_nm2"])} for r in csv.DictReader(f)]


def create_shaft(api: httpx.Client, name: str, csv_name: str = "sample_profile.csv", *, flex: str = "S",
                 measured_frequencies: list[dict[str, float]] | None = None, **fields) -> dict:
    measurement = {"points": read_points(EXAMPLES / csv_name), "source": csv_name}
    if measured_frequencies:
        measurement["measured_frequencies"] = measured_frequencies
    body = {"name": name, "manufacturer": "Seed Co", "flex": flex, "length_in": 45.0, "mass_g": 65.0,
            "measurement": measurement, **fields}
    r = api.post("/api/v1/shafts", json=body)
    assert r.status_code == 201, r.text
    return r.json()
