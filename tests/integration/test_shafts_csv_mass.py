"""A mass-per-length column in the EI CSV (``mass_g_per_in``, ``mass_g_per_mm``, ``mass_kg_per_m``)
through the upload, the measurement route and the CSV export: the file's table becomes the shaft's
``mass_profile``, is checked on store as a JSON-posted one (a bad one a 422 at the file's row and
column, nothing stored), and the CSV export writes it back so the upload reads the same table.
What stores or rolls back runs on SQLite and PostgreSQL; refusals before any SQL on SQLite only."""

from __future__ import annotations

import numpy as np
import pytest

from app.physics.labtests import zonal_frequencies
from app.physics.profile import STANDARD_POSITIONS_MM, profile_from_points

API = "/api/v1/shafts"
on_sqlite = pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
MM_PER_IN = 25.4
LENGTH_IN = 45.0
EI_NM2 = [25.0 + 5.0 * i for i in range(18)]
# Light tip, heavy butt (g/in) at the 18 EI positions.
MASS_G_PER_IN = [2.0 + 0.05 * i for i in range(18)]


def table_mass_g(positions_mm, g_per_in, length_mm) -> float:
    """The table's mass (g): trapezoids between the stations, the end values held to tip and butt."""
    x = np.asarray(positions_mm) / MM_PER_IN
    m = np.asarray(g_per_in)
    return float(np.trapezoid(m, x) + m[0] * x[0] + m[-1] * (length_mm / MM_PER_IN - x[-1]))


MASS_G = round(table_mass_g(STANDARD_POSITIONS_MM, MASS_G_PER_IN, LENGTH_IN * MM_PER_IN), 1)
TABLE = [{"position_in": p / MM_PER_IN, "mass_g_per_in": m} for p, m in zip(STANDARD_POSITIONS_MM, MASS_G_PER_IN,
                                                                            strict=True)]
# The same mass per length in each accepted unit: g/in -> the column's unit.
TO_COLUMN = {"mass_g_per_in": 1.0, "mass_g_per_mm": 1 / MM_PER_IN, "mass_kg_per_m": 1 / MM_PER_IN}


def mass_csv(column: str = "mass_g_per_in", masses=None, extra_header: str = "", extra: str = "") -> str:
    masses = [m * TO_COLUMN[column] for m in MASS_G_PER_IN] if masses is None else masses
    lines = [f"position_mm,ei_nm2,{column}{extra_header}"]
    # Strings are cells as written (a bad one on purpose); numbers are written in full.
    cells = [m if isinstance(m, str) else repr(m) for m in masses]
    lines += [f"{p:g},{e:g},{m}{extra}" for p, e, m in zip(STANDARD_POSITIONS_MM, EI_NM2, cells, strict=True)]
    return "\n".join(lines) + "\n"


def upload(api_client, lab_key, text: str, **form):
    data = {"name": "Weighed upload", "length_in": str(LENGTH_IN), "mass_g": str(MASS_G), **form}
    return api_client.post(f"{API}/upload", headers=lab_key.headers, files={"file": ("weighed.csv", text, "text/csv")},
                           data=data)


@pytest.fixture()
def unchanged(lab_key, lab_row_counts):
    """Asserts after the test that the lab's rows are exactly as before it."""
    before = lab_row_counts(lab_key.lab_id)
    yield
    assert lab_row_counts(lab_key.lab_id) == before


def only_error(r) -> dict:
    assert r.status_code == 422, r.text
    (detail,) = r.json()["detail"]
    assert detail["loc"] == ["body", "file"], detail
    return detail


def physics_cpm_991(table) -> float:
    kw = {} if table is None else dict(mass_position_mm=[p["position_in"] * MM_PER_IN for p in table],
                                       mass_per_length_kg_per_m=[p["mass_g_per_in"] / MM_PER_IN for p in table])
    prof = profile_from_points(STANDARD_POSITIONS_MM, EI_NM2, length_mm=LENGTH_IN * MM_PER_IN, mass_kg=MASS_G / 1e3,
                               **kw)
    return zonal_frequencies(prof, cantilever_mm=(991.0,), tip_mass_kg=0.2)[0].cpm


@pytest.mark.parametrize("column", list(TO_COLUMN))
def test_an_uploaded_mass_column_is_the_shafts_mass_profile_used_by_the_predictions(api_client, lab_key, column):
    r = upload(api_client, lab_key, mass_csv(column))
    assert r.status_code == 201, r.text
    shaft = r.json()
    got = api_client.get(f"{API}/{shaft['id']}", headers=lab_key.headers).json()
    for stored in (shaft["mass_profile"], got["mass_profile"]):
        assert [s["position_in"] for s in stored] == pytest.approx([t["position_in"] for t in TABLE], rel=1e-12)
        assert [s["mass_g_per_in"] for s in stored] == pytest.approx(MASS_G_PER_IN, rel=1e-12)
    if column == "mass_g_per_in":
        assert got["mass_profile"] == TABLE  # read as written: no unit conversion on the way

    r = api_client.get(f"{API}/{shaft['id']}/analysis", headers=lab_key.headers)
    assert r.status_code == 200, r.text
    cpm = next(z["cpm"] for z in r.json()["result"]["zonal"] if z["cantilever_mm"] == 991.0)
    assert cpm == pytest.approx(physics_cpm_991(TABLE), abs=0.05)
    assert abs(cpm - physics_cpm_991(None)) > 0.5


def test_a_table_that_does_not_weigh_the_shaft_is_a_422_at_the_mass_column_and_stores_nothing(
        api_client, lab_key, unchanged):
    detail = only_error(upload(api_client, lab_key, mass_csv(), mass_g="65"))
    assert (detail.get("row"), detail.get("column")) == (None, "mass_g_per_in")
    assert "integrates to" in detail["msg"] and "65.0 g" in detail["msg"]


def test_a_balance_point_against_the_files_table_names_the_form_field(api_client, lab_key, unchanged):
    r = upload(api_client, lab_key, mass_csv(), balance_point_in="15")
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "balance_point_in"]


def test_points_in_the_wrong_unit_get_the_unit_hint_before_the_tables_sum(api_client, lab_key, unchanged):
    # Positions in inches under position_mm: the table would not weigh the shaft either, but the
    # hint on the positions is what the fitter needs.
    lines = ["position_mm,ei_nm2,mass_g_per_in"] + [f"{p / MM_PER_IN:.3f},{e:g},{m!r}" for p, e, m in
                                                    zip(STANDARD_POSITIONS_MM, EI_NM2, MASS_G_PER_IN, strict=True)]
    r = upload(api_client, lab_key, "\n".join(lines) + "\n")
    assert r.status_code == 422, r.text
    first = r.json()["detail"][0]
    assert first["column"] == "position_mm" and "use the `position_in` header" in first["msg"], first


@on_sqlite
@pytest.mark.parametrize("cell, words", [("", "empty cell"), ("heavy", "not a number"),
                                         ("-0.2", "must be >= 0 g/in"), ("inf", "finite"),
                                         ("75", "more than 50 g/in")])
def test_a_bad_mass_cell_is_a_422_naming_the_row_and_column(api_client, lab_key, unchanged, cell, words):
    masses = [repr(m) for m in MASS_G_PER_IN]
    masses[4] = cell
    detail = only_error(upload(api_client, lab_key, mass_csv(masses=masses)))
    assert (detail.get("row"), detail.get("column")) == (5, "mass_g_per_in"), detail
    assert words in detail["msg"]


@on_sqlite
def test_every_bad_mass_row_is_listed_at_once(api_client, lab_key, unchanged):
    masses = [repr(m) for m in MASS_G_PER_IN]
    masses[1], masses[6] = "", "-1"
    r = upload(api_client, lab_key, mass_csv(masses=masses))
    assert r.status_code == 422, r.text
    assert [(d["row"], d["column"]) for d in r.json()["detail"]] == [(2, "mass_g_per_in"), (7, "mass_g_per_in")]


@on_sqlite
def test_two_mass_columns_are_ambiguous(api_client, lab_key, unchanged):
    detail = only_error(upload(api_client, lab_key, mass_csv(extra_header=",mass_kg_per_m", extra=",0.1")))
    assert (detail.get("row"), detail.get("column")) == (0, "mass_kg_per_m")
    assert "ambiguous" in detail["msg"]


@on_sqlite
def test_more_stations_than_a_mass_profile_holds_names_the_first_row_past_the_limit(api_client, lab_key, unchanged):
    positions = [100.0 + 2.0 * i for i in range(501)]
    lines = ["position_mm,ei_nm2,mass_g_per_in"] + [f"{p:g},40,2.5" for p in positions]
    detail = only_error(upload(api_client, lab_key, "\n".join(lines) + "\n"))
    assert (detail.get("row"), detail.get("column")) == (501, "mass_g_per_in")
    assert "at most 500" in detail["msg"]


def test_the_csv_export_writes_the_table_and_reads_back_the_same(api_client, lab_key):
    first = upload(api_client, lab_key, mass_csv("mass_kg_per_m"))
    assert first.status_code == 201, first.text
    shaft = first.json()
    text = api_client.get(f"{API}/{shaft['id']}/export?format=csv", headers=lab_key.headers).text
    assert text.splitlines()[0] == "position_mm,ei_nm2,mass_g_per_in"
    again = upload(api_client, lab_key, text)
    assert again.status_code == 201, again.text
    assert again.json()["mass_profile"] == shaft["mass_profile"]
    # The export of the copy is the export of the original: nothing lost on the way round.
    copy_text = api_client.get(f"{API}/{again.json()['id']}/export?format=csv", headers=lab_key.headers).text
    assert copy_text == text
    # Re-posted as a measurement set of the same shaft: the table is the shaft's, so it is accepted.
    r = api_client.post(f"{API}/{shaft['id']}/measurements", headers=lab_key.headers,
                        files={"file": ("export.csv", text, "text/csv")})
    assert r.status_code == 201, r.text


def test_a_table_at_other_stations_stays_out_of_the_csv_and_in_the_json_export(api_client, lab_key):
    table = [{"position_in": 0.0, "mass_g_per_in": 2.4}, {"position_in": LENGTH_IN, "mass_g_per_in": 2.4}]
    r = api_client.post(API, headers=lab_key.headers, json={
        "name": "Table elsewhere", "length_in": LENGTH_IN, "mass_g": 2.4 * LENGTH_IN, "mass_profile": table,
        "measurement": {"points": [{"position_mm": p, "ei_nm2": e} for p, e in zip(STANDARD_POSITIONS_MM, EI_NM2,
                                                                                   strict=True)]}})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    text = api_client.get(f"{API}/{sid}/export?format=csv", headers=lab_key.headers).text
    assert text.splitlines()[0] == "position_mm,ei_nm2"
    assert len(text.splitlines()) == 19
    doc = api_client.get(f"{API}/{sid}/export", headers=lab_key.headers).json()
    assert doc["shafts"][0]["mass_profile"] == table


@pytest.fixture()
def weighed_shaft(api_client, lab_key) -> dict:
    r = upload(api_client, lab_key, mass_csv())
    assert r.status_code == 201, r.text
    return r.json()


def test_a_measurement_file_with_another_table_is_refused_and_stores_nothing(api_client, lab_key, lab_row_counts,
                                                                            weighed_shaft):
    before = lab_row_counts(lab_key.lab_id)
    other = mass_csv(masses=[m + (0.3 if i == 9 else 0.0) for i, m in enumerate(MASS_G_PER_IN)])
    r = api_client.post(f"{API}/{weighed_shaft['id']}/measurements", headers=lab_key.headers,
                        files={"file": ("remeasure.csv", other, "text/csv")})
    detail = only_error(r)
    assert (detail.get("row"), detail.get("column")) == (10, "mass_g_per_in")
    assert "PATCH the shaft's mass_profile" in detail["msg"]
    assert lab_row_counts(lab_key.lab_id) == before

    plain = api_client.post(API, headers=lab_key.headers, json={
        "name": "No table", "length_in": LENGTH_IN, "mass_g": MASS_G,
        "measurement": {"points": [{"position_mm": p, "ei_nm2": e} for p, e in zip(STANDARD_POSITIONS_MM, EI_NM2,
                                                                                   strict=True)]}}).json()
    before = lab_row_counts(lab_key.lab_id)
    r = api_client.post(f"{API}/{plain['id']}/measurements", headers=lab_key.headers,
                        files={"file": ("weighed.csv", mass_csv(), "text/csv")})
    detail = only_error(r)
    assert (detail.get("row"), detail.get("column")) == (0, "mass_g_per_in")
    assert "has no mass_profile" in detail["msg"]
    assert lab_row_counts(lab_key.lab_id) == before
    assert api_client.get(f"{API}/{plain['id']}", headers=lab_key.headers).json()["mass_profile"] is None


def test_the_export_of_an_inch_file_posts_back_to_its_own_shaft(api_client, lab_key):
    """A position_in file's stations are off the export's 0.01 mm grid (4.92 in = 124.968 mm, exported as
    124.97): its export, posted back as a measurement set of the same shaft, still matches the table."""
    lines = ["position_in,ei_nm2,mass_g_per_in"]
    lines += [f"{p / MM_PER_IN!r},{e:g},{m!r}" for p, e, m in zip([p + 0.0437 for p in STANDARD_POSITIONS_MM],
                                                                   EI_NM2, MASS_G_PER_IN, strict=True)]
    first = upload(api_client, lab_key, "\n".join(lines) + "\n")
    assert first.status_code == 201, first.text
    sid = first.json()["id"]
    text = api_client.get(f"{API}/{sid}/export?format=csv", headers=lab_key.headers).text
    assert text.splitlines()[0] == "position_mm,ei_nm2,mass_g_per_in"
    r = api_client.post(f"{API}/{sid}/measurements", headers=lab_key.headers,
                        files={"file": ("export.csv", text, "text/csv")})
    assert r.status_code == 201, r.text
    # A file 0.1 mm off the table's stations is another table: refused, saying where.
    shifted = "\n".join([text.splitlines()[0]] + [
        f"{float(p) + (0.1 if i == 4 else 0.0)!r},{e},{m}"
        for i, (p, e, m) in enumerate(line.split(",") for line in text.strip().splitlines()[1:])]) + "\n"
    r = api_client.post(f"{API}/{sid}/measurements", headers=lab_key.headers,
                        files={"file": ("shifted.csv", shifted, "text/csv")})
    detail = only_error(r)
    assert "where this file's row 5 is at" in detail["msg"], detail


def test_a_file_of_too_few_points_names_the_points_before_the_mass_table(api_client, lab_key, unchanged):
    """Two rows with a mass column: the EI's "at least 3 measurements", not the table's "at least 2 items"."""
    text = "position_mm,ei_nm2,mass_g_per_in\n125,30,2.0\n"
    r = upload(api_client, lab_key, text)
    assert r.status_code == 422, r.text
    messages = " ".join(d["msg"] for d in r.json()["detail"])
    assert "at least 3" in messages and "at least 2" not in messages, messages
