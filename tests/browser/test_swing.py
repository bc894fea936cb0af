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
        t => ({type: t.type, n: t.x.length, maxZ: Math.max(...t.z), maxX: Math.max(...t.x)}))""")
    assert all(t["type"] == "scatter3d" and t["n"] > 10 for t in traj)
    assert all(200 < t["maxX"] < 330 and t["maxZ"] > 5 for t in traj)  # yd, a 100 mph drive
    deflection = page.evaluate("document.querySelector('#swing-deflection-chart').data.map(t => t.name)")
    assert any("lead/lag" in n for n in deflection) and any("toe-down" in n for n in deflection)
    carry = page.inner_text("#swing-carry")
    assert "yd" in carry and "—" not in carry
    assert "°" in page.inner_text("#swing-land-angle")
    shot(page, "swing", full_page=True)
    assert not page.js_errors
