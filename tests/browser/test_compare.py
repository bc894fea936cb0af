"""Compare two shafts: two EI traces, in every scale, and the difference table."""

from __future__ import annotations

import pytest

from tests.browser.seed import create_shaft

pytestmark = pytest.mark.browser


def test_compare_two_shafts_draws_two_traces_and_the_differences(page, live_server, shot):
    with live_server.api() as api:
        stiff = create_shaft(api, "Compare stiff", "sample_profile.csv", flex="X")
        soft = create_shaft(api, "Compare soft", "sample_profile_soft.csv", flex="R")
    page.goto(f"/#/compare?ids={stiff['id']},{soft['id']}")
    page.wait_for_function("document.querySelector('#compare-ei-chart')?.data?.length === 2")
    names = page.evaluate("document.querySelector('#compare-ei-chart').data.map(t => t.name)")
    assert names == ["Compare stiff", "Compare soft"]
    absolute = page.evaluate("document.querySelector('#compare-ei-chart').data.map(t => Math.max(...t.y))")
    assert absolute[0] > absolute[1]  # the stiff shaft's butt EI is the larger
    page.wait_for_selector("#compare-table tbody tr")
    header = page.inner_text("#compare-table thead")
    assert "Compare stiff (reference)" in header and "Compare soft" in header
    table = page.inner_text("#compare-table tbody")
    assert "cpm" in table and "%" in table
    shot(page, "compare", full_page=True)

    page.click("button[data-mode=normalised]")
    page.wait_for_function("document.querySelector('#compare-ei-chart').layout.yaxis.title.text.includes('mean')")
    normalised = page.evaluate("document.querySelector('#compare-ei-chart').data.map(t => t.y)")
    assert len(normalised) == 2 and all(0.2 < v < 5 for y in normalised for v in y)

    page.click("button[data-mode=relative]")
    page.wait_for_function("document.querySelector('#compare-ei-chart').layout.yaxis.title.text.includes('reference')")
    relative = page.evaluate("document.querySelector('#compare-ei-chart').data.map(t => t.y)")
    assert all(abs(v) < 1e-9 for v in relative[0])  # the reference against itself
    assert any(v < 0 for v in relative[1])
    shot(page, "compare-relative")
    assert not page.js_errors


def test_library_selects_two_shafts_and_opens_compare(page, live_server, shot):
    with live_server.api() as api:
        a = create_shaft(api, "Pick A", "sample_profile.csv")
        b = create_shaft(api, "Pick B", "sample_profile_soft.csv")
    page.goto("/#/library?q=Pick")
    page.wait_for_selector("#shaft-table tbody tr")
    for shaft in (a, b):
        page.check(f"tr[data-shaft-id='{shaft['id']}'] input[type=checkbox]")
    assert page.inner_text("#compare-selected") == "Compare selected (2)"
    shot(page, "library")
    page.click("#compare-selected")
    page.wait_for_function("document.querySelector('#compare-ei-chart')?.data?.length === 2")


def test_compare_with_from_a_shaft_page_preselects_it_in_the_library(page, live_server):
    with live_server.api() as api:
        shaft = create_shaft(api, "Start here")
    page.goto(f"/#/shafts/{shaft['id']}")
    page.click("#compare-with")
    page.wait_for_selector("#shaft-table tbody tr")
    assert page.inner_text("#compare-selected") == "Compare selected (1)"
    page.goto("/#/compare")
    page.wait_for_selector(".empty-state")
    assert "Pick at least two shafts" in page.inner_text(".empty-state")
