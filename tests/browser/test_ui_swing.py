"""Run a swing from the page: the deflection traces, the impact numbers and the 3D trajectory."""

from __future__ import annotations

import pytest

from tests.browser.seed import create_shaft

pytestmark = pytest.mark.browser


def test_swing_two_shafts_shows_traces_numbers_and_trajectory(page, live_server, shot):
    with live_server.api() as api:
        stiff = create_shaft(api, "Swing stiff", "sample_profile.csv", flex="X")
        soft = create_shaft(api, "Swing soft", "sample_profile_soft.csv", flex="R")
    page.goto(f"/#/swing?shaft={stiff['id']}")
    page.wait_for_selector(f"#swing-shaft-b option[value='{soft['id']}']", state="attached")
    page.select_option("#swing-shaft-a", str(stiff["id"]))
    page.select_option("#swing-shaft-b", str(soft["id"]))
    page.fill("#swing-head-speed", "100")
    shot(page, "swing-form")
    page.click("#swing-run")
    page.wait_for_selector("#swing-trajectory-chart[data-rendered], #swing-results .error-panel", timeout=120_000)
    errors = page.locator("#swing-results .error-panel")
    assert errors.count() == 0, errors.first.inner_text()
    page.wait_for_function("document.querySelector('#swing-trajectory-chart')?.data?.length === 2")
    traj = page.evaluate("""document.querySelector('#swing-trajectory-chart').data.map(
        t => ({type: t.type, n: t.x.length, maxZ: Math.max(...t.z), maxX: Math.max(...t.x),
               landing: Math.hypot(t.x[t.x.length - 1], t.y[t.y.length - 1])}))""")
    assert all(t["type"] == "scatter3d" and t["n"] > 10 for t in traj)
    assert all(200 < t["maxX"] < 330 and t["maxZ"] > 5 for t in traj)  # yd, a 100 mph drive
    deflection = page.evaluate("document.querySelector('#swing-deflection-chart').data.map(t => t.name)")
    assert any("lead (+) / lag" in n for n in deflection) and any("toe-down" in n for n in deflection)
    carry_cells = page.locator("#swing-carry td").all_inner_texts()
    assert all(c.endswith(" yd") for c in carry_cells[:2])
    # The 3D path flies the swing's own launch: it lands where the swing's carry says.
    for cell, t in zip(carry_cells[:2], traj, strict=True):
        assert t["landing"] == pytest.approx(float(cell.split()[0]), abs=0.5)
    head_speeds = page.locator("#swing-head-speed td").all_inner_texts()
    assert [float(v.split()[0]) for v in head_speeds[:2]] == pytest.approx([100.0, 100.0], abs=0.5)
    assert "°" in page.inner_text("#swing-land-angle")
    shot(page, "swing", full_page=True)
    assert not page.js_errors
