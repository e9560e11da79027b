"""The interactive view in a real browser: headless Chromium (Debian's), driven by Playwright.

Skipped when /usr/bin/chromium is missing, except under CI (CI=true), where .ci/run installs it and a
missing browser is a failure.
"""

import csv
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from roadheader.cli import main

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]

if not Path(CHROMIUM).exists():
    if os.environ.get("CI"):
        raise RuntimeError("CI needs Debian's chromium for the browser tests: apt-get install chromium")
    pytest.skip("no chromium: apt-get install chromium to run the browser tests", allow_module_level=True)

sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright


def run(*argv):
    with pytest.raises(SystemExit) as info:
        main(list(argv))
    assert info.value.code == 0


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    d = tmp_path_factory.mktemp("view")
    run("simulate", "--out", str(d / "paper"), "--no-figures", "--view")
    run("view", "-m", "transverse-72", "--section", "rect-4.5x3.5", "--out", str(d / "head72.html"))
    return {"paper": d / "paper" / "view.html", "results": d / "paper" / "results.csv", "head72": d / "head72.html"}


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def open_page(browser, path):
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    log = {"errors": [], "requests": []}
    page.on("console", lambda m: log["errors"].append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: log["errors"].append(str(e)))
    page.on("request", lambda r: log["requests"].append(r.url))
    page.goto(Path(path).as_uri())
    page.wait_for_function("window.rhView && window.rhView.ready", timeout=120_000)
    return page, log


@pytest.mark.parametrize("which", ["paper", "head72"])
def test_loads_offline_without_errors(browser, pages, which):
    page, log = open_page(browser, pages[which])
    assert log["errors"] == []
    assert [u for u in log["requests"] if not u.startswith(("file:", "data:", "blob:"))] == []
    assert "states" in page.inner_text("#note")
    page.close()


def test_slider_moves_the_machine_and_the_values_match_the_results(browser, pages):
    page, _ = open_page(browser, pages["paper"])
    before = page.locator("#g3").screenshot()
    page.locator("#slider").fill("700")
    page.wait_for_timeout(300)
    after = page.locator("#g3").screenshot()
    assert before != after
    shown = float(page.inner_text("#time").split()[2])
    with open(pages["results"], newline="") as f:
        rows = list(csv.DictReader(f))
    row = min(rows, key=lambda r: abs(float(r["t"]) - shown))
    assert float(row["t"]) == pytest.approx(shown, abs=5e-4)
    for k in ("H", "l_Y", "l_S", "theta3"):
        assert float(page.inner_text(f"#val-{k}")) == pytest.approx(float(row[k]), abs=6e-4), k
    assert float(page.inner_text("#val-theta2")) == pytest.approx(np.degrees(float(row["theta2"])), abs=6e-4)
    page.close()


def test_hovering_a_pick_shows_its_tooltip(browser, pages):
    page, _ = open_page(browser, pages["head72"])
    page.evaluate("window.rhView.setFrame(100)")
    x, y = page.evaluate("window.rhView.pickScreenXY(5)")
    page.mouse.move(x + 2, y + 1)
    tip = page.locator("#tooltip")
    tip.wait_for(state="visible", timeout=5000)
    text = tip.inner_text()
    assert text.startswith("pick ") and "mm/s" in text and " mm" in text
    page.mouse.move(5, 5)
    page.wait_for_timeout(100)
    assert not tip.is_visible()
    page.close()


def test_face_view_and_playback(browser, pages):
    page, _ = open_page(browser, pages["head72"])
    names = page.evaluate("document.getElementById('face').data.map(d => d.name)")
    assert "design outline" in names and "head envelope" in names
    dot = page.locator("#face-dot")
    assert dot.is_visible()
    where = dot.bounding_box()
    page.locator("#slider").fill("900")
    assert dot.bounding_box() != where  # O3's marker follows the slider in the face view
    cursor = page.locator("#ts-cursor").bounding_box()
    page.locator("#slider").fill("100")
    assert page.locator("#ts-cursor").bounding_box()["x"] < cursor["x"]  # and so does the time-series cursor
    page.click("#play")
    page.wait_for_timeout(1500)
    page.click("#play")
    assert page.evaluate("window.rhView.frame") > 0
    page.close()


def test_paths_of_a_chosen_set_of_picks(browser, pages):
    page, log = open_page(browser, pages["head72"])
    count = "window.document.getElementById('g3').data[7].x.filter(v => v !== null).length"
    n = page.evaluate("window.rhView.frameCount")
    assert page.evaluate(count) == n  # the first pick
    page.fill("#pickset", "L1-P01, L2-")
    page.locator("#pickset").dispatch_event("change")
    assert page.evaluate("window.rhView.chosen().length") == 2 + 24  # L1-P01 of both heads, line 2 of both heads
    assert page.evaluate(count) == 26 * n
    page.select_option("#paths", "all")
    assert page.evaluate(count) == 72 * n
    assert log["errors"] == []
    page.close()


#: Every test here drives a browser: slow (left out of the quick loop, run by CI).
pytestmark = pytest.mark.slow
