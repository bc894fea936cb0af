"""Upload of a CSV with a mass-per-length column: the preview draws the mass per length beside the EI
points in the page's units (g/in, kg/m after the SI toggle), and the saved shaft's page says its mass
per length is tabulated at the file's stations."""

from __future__ import annotations

import pytest

from tests.browser.test_upload import fill_metadata

pytestmark = pytest.mark.browser

POSITIONS_MM = [125.0 + 50.0 * i for i in range(18)]
EI_NM2 = [25.0 + 5.0 * i for i in range(18)]
MASS_G_PER_IN = [2.0 + 0.05 * i for i in range(18)]
LENGTH_IN = 45.0
# The table's weight (g), ends held to tip and butt, so the server's 1 % check passes with 65 -> this.
_X_IN = [p / 25.4 for p in POSITIONS_MM]
MASS_G = round(sum(0.5 * (a + b) * (x1 - x0) for a, b, x0, x1 in zip(MASS_G_PER_IN, MASS_G_PER_IN[1:], _X_IN,
                                                                         _X_IN[1:], strict=False))
               + MASS_G_PER_IN[0] * _X_IN[0] + MASS_G_PER_IN[-1] * (LENGTH_IN - _X_IN[-1]), 1)


def preview_traces(page) -> list[dict]:
    return page.evaluate("""() => {
      const el = document.querySelector('#upload-preview-chart');
      return el.data.map(t => ({name: t.name, y: Array.from(t.y), yaxis: t.yaxis ?? 'y'}));
    }""")


def test_a_mass_column_is_previewed_in_the_pages_units_and_ends_as_the_shafts_mass_table(page, tmp_path, live_server,
                                                                                        shot):
    weighed = tmp_path / "weighed_profile.csv"
    weighed.write_text("position_mm,ei_nm2,mass_g_per_in\n" + "".join(
        f"{p:g},{e:g},{m!r}\n" for p, e, m in zip(POSITIONS_MM, EI_NM2, MASS_G_PER_IN, strict=True)))

    # SI first: the mass per length is drawn in kg/m (1 g/in = 1/25.4 kg/m).
    page.goto("/#/upload")
    page.select_option("#unit-system", "si")
    page.wait_for_selector("#upload-file")
    page.set_input_files("#upload-file", str(weighed))
    page.wait_for_function("document.querySelector('#upload-preview-chart')?.data?.length === 3")
    mass = next(t for t in preview_traces(page) if t["name"] == "Mass per length")
    assert mass["yaxis"] == "y2"
    assert mass["y"] == pytest.approx([m / 25.4 for m in MASS_G_PER_IN], rel=1e-9)
    assert "kg/m" in page.evaluate("document.querySelector('#upload-preview-chart').layout.yaxis2.title.text")

    # Back to fitters' units: the view is drawn again, the file picked again, the mass in g/in.
    page.select_option("#unit-system", "fitter")
    page.wait_for_selector("#upload-file")
    page.set_input_files("#upload-file", str(weighed))
    page.wait_for_function("document.querySelector('#upload-preview-chart')?.data?.length === 3")
    mass = next(t for t in preview_traces(page) if t["name"] == "Mass per length")
    assert mass["y"] == pytest.approx(MASS_G_PER_IN, rel=1e-9)
    assert page.evaluate("document.querySelector('#upload-preview-chart').layout.yaxis2.title.text") == \
        "Mass per length (g/in)"
    # The rows table shows the column as the file has it, with no problem on any row.
    headers = page.locator("#upload-rows-table thead th").all_inner_texts()
    assert "mass_g_per_in" in headers
    assert page.locator("#upload-rows-table td[data-column='mass_g_per_in']").count() == 18
    assert page.locator("#upload-rows-table tr.row-error").count() == 0
    assert "with the mass per length (mass_g_per_in)" in page.inner_text("#upload-source")

    fill_metadata(page, "Weighed upload")
    page.fill("#field-mass_g", str(MASS_G))
    shot(page, "upload-mass-preview", full_page=True)
    page.click("#upload-save")
    page.wait_for_url("**/#/shafts/*")
    page.wait_for_selector("#mass-model")
    assert page.inner_text("#mass-model .value") == "tabulated, 18 stations"
    shaft_id = page.url.rsplit("/", 1)[1]
    with live_server.api() as api:
        stored = api.get(f"/api/v1/shafts/{shaft_id}").json()["mass_profile"]
    assert [s["mass_g_per_in"] for s in stored] == pytest.approx(MASS_G_PER_IN, rel=1e-12)
    assert [s["position_in"] for s in stored] == pytest.approx(_X_IN, rel=1e-12)
    shot(page, "shaft-mass-table", full_page=True)
    assert not page.js_errors
