"""Issue 13 item 5: the printable fitting sheet, for one shaft and for a comparison, printed to PDF
by Chromium (page.pdf, the print stylesheet) on A4 and on Letter: one page each, carrying the
profile chart, the frequencies, kickpoints, flex and the swing result.

The PDF's page count is read from its bytes (the /Type /Page objects); its text with pdftotext
when that is installed, else the text the print-media page lays out."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from tests.browser.seed import create_shaft

pytestmark = pytest.mark.browser


def _pages(pdf: bytes) -> int:
    return len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", pdf))


def _pdf_text(pdf: bytes, tmp_path) -> str | None:
    if shutil.which("pdftotext") is None:
        return None
    path = tmp_path / "sheet.pdf"
    path.write_bytes(pdf)
    return subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, text=True, check=True).stdout


@pytest.fixture(scope="module")
def two_shafts(live_server):
    with live_server.api() as api:
        return (create_shaft(api, "Sheet stiff", "sample_profile.csv", flex="X"),
                create_shaft(api, "Sheet soft", "sample_profile_soft.csv", flex="R"))


@pytest.mark.parametrize("which", ["shaft", "comparison"])
def test_the_fitting_sheet_prints_on_one_page(page, live_server, two_shafts, shot, screenshots_dir, tmp_path, which):
    stiff, soft = two_shafts
    ids = f"{stiff['id']}" if which == "shaft" else f"{stiff['id']},{soft['id']}"
    page.goto(f"/#/sheet?ids={ids}")
    page.wait_for_selector("#fitting-sheet[data-ready]", timeout=180_000)
    page.wait_for_function("() => document.querySelector('#sheet-ei-chart svg.main-svg') !== null")
    shot(page, f"ui_b_sheet_{which}", full_page=True)
    page.emulate_media(media="print")
    text = page.inner_text("#fitting-sheet")
    visible_buttons = page.evaluate("() => [...document.querySelectorAll('button, .topbar')]"
                                    ".filter(b => b.offsetParent !== null).length")
    shot(page, f"ui_b_sheet_{which}_print_media", full_page=True)
    counts = {}
    for paper in ("A4", "Letter"):
        pdf = page.pdf(format=paper, print_background=True)
        (screenshots_dir / f"ui_b_sheet_{which}_{paper}.pdf").write_bytes(pdf)
        assert pdf.startswith(b"%PDF")
        counts[paper] = _pages(pdf)
        pdf_text = _pdf_text(pdf, tmp_path)
        if pdf_text is not None:
            text = pdf_text
    page.emulate_media(media="screen")
    assert counts == {"A4": 1, "Letter": 1}, counts
    assert visible_buttons == 0
    for needed in ("Sheet stiff", "EI profile", "Frequency", "cpm", "Buckling kickpoint", "Static kickpoint",
                   "Flex from the frequency", "Ball speed", "Carry", "yd", "mph"):
        assert needed in text, (needed, text[:2000])
    if which == "comparison":
        assert "Sheet soft" in text
    assert "—" not in text.split("Robot swing")[1].split("\n", 2)[-1][:400], text  # the swing ran
    assert page.evaluate("() => document.querySelector('#sheet-ei-chart').data.length") == (1 if which == "shaft" else 2)


def test_the_shaft_page_and_compare_link_to_the_sheet(page, two_shafts):
    stiff, soft = two_shafts
    page.goto(f"/#/shafts/{stiff['id']}")
    page.wait_for_selector("#shaft-sheet")
    assert page.get_attribute("#shaft-sheet", "href") == f"#/sheet?ids={stiff['id']}"
    page.goto(f"/#/compare?ids={stiff['id']},{soft['id']}")
    page.wait_for_selector("#compare-sheet")
    assert page.get_attribute("#compare-sheet", "href") == f"#/sheet?ids={stiff['id']},{soft['id']}"
    page.click("#compare-sheet")
    page.wait_for_selector("#fitting-sheet[data-ready]", timeout=180_000)
    assert "Sheet soft" in page.inner_text("#sheet-swing")


def test_a_unit_switch_redraws_the_sheet_without_swinging_again(page, live_server, two_shafts):
    """The sheet swings each shaft once (POST /simulations/swing); a unit switch drew the route again and
    swung them all again.  Now it is drawn again in the new units from what it loaded."""
    stiff, soft = two_shafts
    page.goto("/")
    page.wait_for_selector("#view section.view")
    page.evaluate("() => localStorage.setItem('shaftlab.units', 'fitter')")
    swings: list[str] = []
    page.on("request", lambda r: swings.append(r.url) if "/simulations/swing" in r.url and r.method == "POST" else None)
    page.goto(f"/#/sheet?ids={stiff['id']},{soft['id']}")
    page.wait_for_selector("#fitting-sheet[data-ready]", timeout=180_000)
    assert len(swings) == 2 and " yd" in page.inner_text("#sheet-swing")
    page.select_option("#unit-system", "si")
    page.wait_for_function("() => document.querySelector('#sheet-swing')?.innerText.includes(' m/s')", timeout=30_000)
    page.wait_for_selector("#fitting-sheet[data-ready]")
    assert len(swings) == 2, swings
