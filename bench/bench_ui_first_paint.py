"""First paint of the Library page with 1,000 shafts against 20, side by side, in Chromium.

Starts ``shaftlab serve`` on loopback with a temporary SQLite database (the browser-test
harness), fills the library through ``POST /api/v1/shafts/bulk``, and opens ``/#/library`` in a
fresh browser context each run (cold HTTP cache).  For each library size it reports the median
over the runs of

* first contentful paint (the browser's own ``paint`` timing), and
* "table rendered": the ``library-rendered`` performance mark the page sets once the first page
  of shafts is in the DOM (navigation start -> filled table, the figure issue 7 asks for);

and the ratio 1,000 / 20.  The page asks for one page (50 rows) whatever the library size, so
the ratio should stay near 1.  Run: ``.venv/bin/python bench/bench_ui_first_paint.py``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, VIEWPORT, running_server  # noqa: E402
from tests.browser.seed import EXAMPLES, read_points  # noqa: E402

RUNS = 5
SMALL, LARGE = 20, 1000


def add_shafts(api, start: int, count: int) -> None:
    points = read_points(EXAMPLES / "sample_profile.csv")
    for first in range(start, start + count, 250):
        batch = [{"name": f"Bench shaft {i:04d}", "manufacturer": f"Maker {i % 7}", "flex": "RSX"[i % 3],
                  "length_in": 44.0 + (i % 10) * 0.2, "mass_g": 55.0 + (i % 30), "tags": [f"t{i % 5}"],
                  "measurements": [{"points": points, "source": "bench"}]}
                 for i in range(first, min(first + 250, start + count))]
        r = api.post("/api/v1/shafts/bulk", json={"shafts": batch})
        r.raise_for_status()


def measure(browser, server) -> dict[str, float]:
    ctx = browser.new_context(viewport=VIEWPORT, base_url=server.base_url)
    ctx.add_cookies([{"name": k, "value": v, "url": server.base_url} for k, v in server.login().items()])
    page = ctx.new_page()
    page.goto("/#/library")
    page.wait_for_selector("#shaft-table tbody tr")
    page.wait_for_function("performance.getEntriesByName('library-rendered').length > 0")
    timing = page.evaluate("""() => ({
        fcp: (performance.getEntriesByType('paint').find(p => p.name === 'first-contentful-paint') || {}).startTime,
        table: performance.getEntriesByName('library-rendered')[0].startTime,
        rows: document.querySelectorAll('#shaft-table tbody tr').length,
        total: document.querySelector('#library-status').textContent,
    })""")
    ctx.close()
    return timing


def main() -> int:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, running_server(Path(tmp)) as server, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        results = {}
        with server.api() as api:
            add_shafts(api, 0, SMALL)
            measure(browser, server)  # warm the server (imports, SQLite page cache), not counted
            results[SMALL] = [measure(browser, server) for _ in range(RUNS)]
            add_shafts(api, SMALL, LARGE - SMALL)
            measure(browser, server)
            results[LARGE] = [measure(browser, server) for _ in range(RUNS)]
        browser.close()

    print(f"Library first paint in Chromium on loopback, median of {RUNS} cold-cache runs")
    print(f"{'shafts':>8} {'rows shown':>10} {'first contentful paint ms':>26} {'table rendered ms':>18}")
    med = {}
    for n, runs in results.items():
        fcp = statistics.median(r["fcp"] for r in runs)
        table = statistics.median(r["table"] for r in runs)
        med[n] = (fcp, table)
        print(f"{n:>8} {runs[0]['rows']:>10} {fcp:>26.0f} {table:>18.0f}   ({runs[0]['total']})")
    print(f"ratio {LARGE}/{SMALL}: first paint {med[LARGE][0] / med[SMALL][0]:.2f}, "
          f"table rendered {med[LARGE][1] / med[SMALL][1]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
