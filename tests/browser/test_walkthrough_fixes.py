"""What a new fitter's walk through the product found broken or confusing in the pages (session 7):
each test drives the page the way the fitter did and fails on the page as it was before the fix."""

from __future__ import annotations

import pytest

from tests.browser.seed import EXAMPLES, create_shaft, fitted_player, run_ranking

pytestmark = pytest.mark.browser

SAMPLE_CSV = EXAMPLES / "sample_profile.csv"
TRACKMAN = EXAMPLES / "launch_monitor" / "trackman_driver.csv"


def test_a_corrected_length_saves_on_the_first_click(page, shot):
    """Length -46 is refused; typing 46 and clicking Save (no Tab first) saves the shaft.

    Before: the edit's change event, fired by the click's mouse-down, re-ran the preview and cleared
    the error panel above the button, so the button moved up under the pointer and the click was lost.
    """
    page.goto("/#/upload")
    page.set_input_files("#upload-file", str(SAMPLE_CSV))
    page.wait_for_function("document.querySelector('#upload-preview-chart')?.data?.length === 2")
    page.fill("#field-name", "Walkthrough corrected length")
    page.fill("#field-length_in", "-46")
    page.fill("#field-mass_g", "65")
    page.click("#upload-save")
    page.wait_for_selector("#upload-server-error")
    # The panel by the Save button names the field and the reason, not only "not accepted".
    assert "Length (in): must be more than 0 in" in page.inner_text("#upload-server-error")
    assert page.get_attribute("#field-length_in", "aria-invalid") == "true"
    # As the fitter does it: type the fix and click Save, the page scrolled where the click left it
    # (the shot helper scrolls to the top, so the screenshot comes after).
    page.fill("#field-length_in", "46")
    page.click("#upload-save")
    page.wait_for_url("**/#/shafts/*", timeout=20_000)
    shot(page, "walkthrough-upload-saved-after-fix")
    assert not page.js_errors


def test_a_preset_golfer_hides_the_custom_head_speed(page, live_server, shot):
    """Under "pga-tour" the form showed "Head speed at impact 100.0 mph" (greyed), beside a preset of 113 mph."""
    with live_server.api() as api:
        shaft = create_shaft(api, "Walkthrough swing shaft")
    page.goto(f"/#/swing?shaft={shaft['id']}")
    page.wait_for_selector("#swing-golfer option[value='amateur-14hcp']", state="attached")
    assert page.input_value("#swing-golfer") == "pga-tour"
    assert not page.is_visible("#swing-head-speed") and not page.is_visible("#swing-tempo")
    assert "113.0 mph" in page.inner_text("#swing-golfer-info")
    shot(page, "walkthrough-swing-preset")
    page.select_option("#swing-golfer", "custom")
    assert page.is_visible("#swing-head-speed") and page.is_enabled("#swing-head-speed")
    page.select_option("#swing-golfer", "amateur-14hcp")
    assert not page.is_visible("#swing-head-speed")


def _player_with_fit(live_server) -> tuple[dict, dict, dict]:
    """A player, the TrackMan session imported and the golfer fitted, through the API; the rack of
    three is told apart from other tests' shafts by its masses (66.1-66.9 g)."""
    with live_server.api() as api:
        own = create_shaft(api, "Walkthrough own S", "reference_driver_s.csv", mass_g=66.5)
        # 1 in shorter than the player's: it cannot be cut to length, so the model adds its warnings.
        create_shaft(api, "Walkthrough short S", "reference_driver_s.csv", mass_g=66.3, length_in=44.0)
        create_shaft(api, "Walkthrough long X", "sample_profile.csv", flex="X", mass_g=66.7, length_in=46.0)
        return fitted_player(api, "Walkthrough Player", own["id"])


def test_players_fit_labels_import_and_rack_checks(page, live_server, shot, screenshots_dir, tmp_path):
    player, session, fit = _player_with_fit(live_server)
    page.goto(f"/#/players/{player['id']}?session={session['id']}&fit={fit['id']}")
    page.wait_for_selector("#fit-summary tbody tr", timeout=60_000)

    # The fitted drive and the own-shaft check in words, not the API's names (attack_deg, spin_rpm).
    fit_text = page.inner_text("#fit-summary") + page.inner_text("#own-check")
    for words in ("attack (°)", "dynamic loft (°)", "face to path (°)", "launch (°)", "spin (rpm)", "head speed (mph)"):
        assert words in fit_text
    assert "_deg" not in fit_text and "_rpm" not in fit_text

    # Preview with no file chosen: a message naming the field, not nothing.
    page.click("#import-preview-button")
    page.wait_for_selector("#import-error")
    assert "Launch-monitor export: choose" in page.inner_text("#import-error")
    # A file with no launch-monitor header: the server's reason without a "Row 0" (its row 0 is the file).
    junk = tmp_path / "notes.csv"
    junk.write_text("Club,Ball Speed (mph)\nDriver,abc\n")
    page.set_input_files("#import-file", str(junk))
    page.click("#import-preview-button")
    page.wait_for_selector("#import-error:has-text('no header line')")
    assert "row 0" not in page.inner_text("#import-error").lower()

    # A launch window the page cannot read is refused by name; it used to be dropped without a word.
    page.fill("#rank-mass-min", "66.1")
    page.fill("#rank-mass-max", "66.9")
    page.fill("#rank-launch-window", "10 to 14")
    page.click("#rank-button")
    page.wait_for_selector("#rank-error")
    message = page.inner_text("#rank-error")
    assert 'Launch window (deg): "10 to 14" is not a window' in message
    assert page.get_attribute("#rank-launch-window", "aria-invalid") == "true"
    assert page.locator("#rank-table").count() == 0
    # Crossed ends are refused too.
    page.fill("#rank-launch-window", "")
    page.fill("#rank-mass-min", "70")
    page.fill("#rank-mass-max", "60")
    page.click("#rank-button")
    page.wait_for_selector("#rank-error:has-text('Mass (g)')")

    page.fill("#rank-mass-min", "66.1")
    page.fill("#rank-mass-max", "66.9")
    page.fill("#rank-launch-window", "9-15")
    assert run_ranking(page) == 3
    # The table fits the 1280 px page: before, the differences beside each value and the model's
    # warnings in the last column pushed it ~300 px past the panel, rows hundreds of px tall.
    width, room = page.evaluate("(() => { const t = document.querySelector('#rank-table');"
                                " return [t.scrollWidth, t.parentElement.clientWidth]; })()")
    assert width <= room + 1, (width, room)
    heights = page.evaluate("[...document.querySelectorAll('#rank-table tbody tr')].map(r => r.offsetHeight)")
    assert max(heights) < 140, heights
    # The short shaft's warnings are listed once under the table, and its row points to them.
    notes = page.inner_text("#rank-notes")
    assert "shorter than the 45.00 in shaft the golfer's drive was fitted on" in notes
    short_row = page.locator("#rank-table tbody tr", has_text="Walkthrough short S").inner_text()
    assert "see model note" in short_row and "golfer's drive was fitted on" not in short_row
    assert "current shaft" in page.inner_text("#rank-table")
    page.locator("#rank-panel").screenshot(path=str(screenshots_dir / "walkthrough-ranked-table.png"))
    assert not page.js_errors


def test_a_failed_study_says_why(page, live_server, shot):
    """A study whose lane job failed showed "No trials finished yet. Charts appear as soon as ...",
    with the reason only on the lane job's own page.

    The failure is a real one: the thesis robot cannot be tuned to 140 mph over a 0.6 s downswing on
    the thesis tube, which only the worker finds out (it tunes the robot on the study's first chunk;
    a golfer swing that cannot reach the ball is refused at submission since session 7).
    """
    with live_server.api() as api:
        r = api.post("/api/v1/optimisation", json={
            "name": "walkthrough untunable study", "objectives": [{"name": "backspin_rpm"}],
            "swings": [{"head_speed_mph": 140.0, "downswing_s": 0.6}], "n_trials": 5, "lanes": 1,
            "trials_per_chunk": 5})
    assert r.status_code in (200, 201, 202), r.text
    study = r.json()
    page.goto(f"/#/studies/{study['id']}")
    page.wait_for_selector("#study-status[data-state=failed]", timeout=180_000)
    page.wait_for_selector("#study-failure")
    failure = page.inner_text("#study-failure")
    assert "The study failed." in failure and f"Lane job #{study['job_ids'][0]}" in failure
    assert "could not be tuned" in failure
    body = page.inner_text("#study-body")
    assert "No trials were evaluated" in body and "Charts appear as soon as" not in body
    shot(page, "walkthrough-study-failed")
    assert not page.js_errors


def test_the_players_shaft_lists_follow_the_unit_toggle(page, live_server):
    """Under SI the "Current shaft" lists read "45 in" (the API's inches, whatever the toggle said)."""
    with live_server.api() as api:
        shaft = create_shaft(api, "Walkthrough SI shaft", "reference_driver_s.csv", length_in=45.0)
        player = api.post("/api/v1/players", json={"name": "Walkthrough SI player", "club": "driver"}).json()
    page.goto("/#/players")
    page.wait_for_selector(f"#player-shaft option[value='{shaft['id']}']", state="attached")
    assert page.inner_text(f"#player-shaft option[value='{shaft['id']}']") == "Walkthrough SI shaft (S, 45.00 in)"
    page.select_option("#unit-system", "si")
    page.wait_for_selector(f"#player-shaft option[value='{shaft['id']}']:has-text('mm')", state="attached")
    assert page.inner_text(f"#player-shaft option[value='{shaft['id']}']") == "Walkthrough SI shaft (S, 1,143.0 mm)"
    page.goto(f"/#/players/{player['id']}")
    page.wait_for_selector(f"#player-current-shaft option[value='{shaft['id']}']", state="attached")
    assert "1,143.0 mm" in page.inner_text(f"#player-current-shaft option[value='{shaft['id']}']")


def test_compare_shows_a_zero_difference_without_a_minus(page, live_server):
    """The reference driver S (45 in) against the sample profile (46 in): the same kickpoints to
    1e-6 in, shown as "−0.0 in (−0.0 %)"."""
    with live_server.api() as api:
        ref = create_shaft(api, "Walkthrough compare ref", "reference_driver_s.csv", length_in=45.0)
        other = create_shaft(api, "Walkthrough compare other", "sample_profile.csv", length_in=46.0)
    page.goto(f"/#/compare?ids={ref['id']},{other['id']}")
    page.wait_for_selector("#compare-table tbody tr:has-text('Buckling kickpoint')", timeout=60_000)
    table = page.inner_text("#compare-table")
    assert "−0.0" not in table and "-0.0" not in table, table
    buckling = page.locator("#compare-table tbody tr", has_text="Buckling kickpoint").inner_text()
    assert "+0.0 in (+0.0 %)" in buckling, buckling


def test_the_baseline_trial_is_named_in_the_study_results(page, live_server):
    """Trial 0 evaluates the baseline's own variables (enqueue_baseline): its row repeated the
    baseline's numbers with nothing to say so."""
    with live_server.api() as api:
        r = api.post("/api/v1/optimisation", json={
            "name": "walkthrough baseline trial", "objectives": [{"name": "backspin_rpm"}],
            "swings": [{"head_speed_mph": 110}], "n_trials": 3, "lanes": 1, "trials_per_chunk": 3})
    assert r.status_code in (200, 201, 202), r.text
    study = r.json()
    page.goto(f"/#/studies/{study['id']}")
    page.wait_for_selector("#study-status[data-state=succeeded]", timeout=300_000)
    page.wait_for_selector("#study-body[data-trials-drawn='3']", timeout=60_000)
    rows = page.locator("#study-summary tbody tr")
    assert rows.nth(0).locator("th").inner_text() == "baseline"
    trial0 = page.locator("#study-summary tbody tr", has=page.locator("button.save-design[data-trial='0']"))
    # The baseline's variables meet the default study's constraints (it is the point they are set
    # around), so trial 0 is among the feasible designs the table lists.
    assert trial0.count() == 1, rows.locator("th").all_inner_texts()
    assert "trial 0 (the baseline's variables)" in trial0.locator("th").inner_text()
    others = [t for t in rows.locator("th").all_inner_texts() if t.startswith("trial") and not t.startswith("trial 0")]
    assert all("baseline" not in t for t in others), others
    # "Save as shaft" keeps to one line.
    heights = page.evaluate("[...document.querySelectorAll('#study-summary button.save-design')].map(b => b.offsetHeight)")
    assert heights and max(heights) < 45, heights


def test_the_player_page_reports_what_its_shaft_choice_and_shot_boxes_did(page, live_server):
    """The current-shaft choice was stored in silence, and a refused one (or a refused shot toggle)
    was an unhandled promise rejection: the page said nothing and the box stayed as clicked."""
    with live_server.api() as api:
        shaft = create_shaft(api, "Walkthrough choice shaft", "reference_driver_s.csv")
        player = api.post("/api/v1/players", json={"name": "Walkthrough choice player", "club": "driver"}).json()
        with open(TRACKMAN, "rb") as f:
            r = api.post(f"/api/v1/players/{player['id']}/sessions",
                         files={"file": (TRACKMAN.name, f, "text/csv")}, data={"club": "driver"})
        assert r.status_code in (200, 201), r.text
        session = r.json()
    page.goto(f"/#/players/{player['id']}?session={session['id']}")
    page.wait_for_selector("#shots-table input[data-row='1']", timeout=60_000)
    page.select_option("#player-current-shaft", str(shaft["id"]))
    page.wait_for_selector("#player-shaft-status:has-text('Saved')")
    with live_server.api() as api:
        assert api.get(f"/api/v1/players/{player['id']}").json()["shaft_id"] == shaft["id"]
        # Another fitter deletes the session while this page shows it.
        assert api.delete(f"/api/v1/players/{player['id']}/sessions/{session['id']}").status_code == 204
    # A click, not uncheck(): the refusal puts the box back, sometimes before uncheck() would look at it
    # ("Clicking the checkbox did not change its state", a fresh-clone CI run of session 7).
    page.click("#shots-table input[data-row='1']")
    page.wait_for_selector("#shots-error")
    assert page.is_checked("#shots-table input[data-row='1']")
    with live_server.api() as api:
        assert api.delete(f"/api/v1/players/{player['id']}").status_code == 204
    page.select_option("#player-current-shaft", "")
    page.wait_for_selector("#player-shaft-error")
    assert "Not found" in page.inner_text("#player-shaft-error")
    assert not page.js_errors


def test_a_blank_study_setting_is_named_before_anything_is_sent(page):
    """A blank Trials box was sent as 0 and came back as "number of trials: must be at least 1"."""
    posts: list[str] = []
    page.on("request", lambda req: posts.append(req.url) if req.method == "POST" else None)
    page.goto("/#/jobs")
    page.select_option("#job-kind", "study")
    page.wait_for_selector("#job-n_trials")
    page.fill("#job-n_trials", "")
    page.click("#job-start")
    page.wait_for_selector("#job-form .error-panel")
    assert "Trials: enter a number (the box is empty)" in page.inner_text("#job-form .error-panel")
    page.fill("#job-n_trials", "20")
    page.fill("#job-head_speed", "fast")
    page.click("#job-start")
    page.wait_for_selector("#job-form .error-panel:has-text('is not a number')")
    assert 'Head speed (mph): "fast" is not a number' in page.inner_text("#job-form .error-panel")
    assert not [url for url in posts if "/api/v1/optimisation" in url]
