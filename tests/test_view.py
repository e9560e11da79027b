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


def drawn_columns(page, rgb):
    """Mean pixel column of the 3-D panel where the colour ``rgb`` (0..255) is drawn."""
    from io import BytesIO

    from PIL import Image

    shot = np.asarray(Image.open(BytesIO(page.locator("#g3").screenshot())).convert("RGB")).astype(int)
    hit = np.all(np.abs(shot - np.asarray(rgb)) < 40, axis=-1)
    assert hit.sum() > 10, f"colour {rgb} is not drawn"
    return np.nonzero(hit)[1].mean()


def test_the_3d_view_shows_the_machine_s_right_on_the_right(browser, pages):
    # seen from behind the machine (looking along +x, y up), picks on +z (the right head) are on the right of
    # the picture: the drawing is not the machine's mirror image
    from roadheader.viz.face import PLOT_ORDER

    page, _ = open_page(browser, pages["head72"])
    behind = np.array([-2.5, 0.4, 0.0])[list(PLOT_ORDER)]     # inertial (x, y, z) of the camera, in plot axes
    colours = page.evaluate("""([eye]) => {
        const gd = document.getElementById('g3'), z = [];
        for (let j = 0; j < window.rhView.picks; j++) z.push(window.rhView.pick(0, j)[2]);
        const c = z.map(v => v > 0 ? 'rgb(255,0,0)' : 'rgb(0,0,255)');
        Plotly.restyle(gd, {visible: false}, [0, 1, 2, 3, 4, 5, 7]);
        Plotly.restyle(gd, {'marker.color': [c], 'marker.showscale': false, 'marker.size': 6}, [6]);
        return Plotly.relayout(gd, {'scene.camera.eye': {x: eye[0], y: eye[1], z: eye[2]},
                                    'scene.camera.up': {x: 0, y: 0, z: 1}, showlegend: false})
          .then(() => [z.filter(v => v > 0).length, z.filter(v => v <= 0).length]);
    }""", [behind.tolist()])
    assert colours[0] > 0 and colours[1] > 0
    page.wait_for_timeout(300)
    assert drawn_columns(page, (255, 0, 0)) > drawn_columns(page, (0, 0, 255)) + 20
    page.close()


def test_the_face_panel_shows_the_machine_s_right_on_the_right(browser, pages):
    page, _ = open_page(browser, pages["head72"])
    layout = page.evaluate("document.getElementById('face')._fullLayout.xaxis.range")
    assert layout[0] < layout[1]                                   # u grows to the right
    from roadheader.viz.face import U_LABEL, V_LABEL

    assert page.evaluate("document.getElementById('face')._fullLayout.xaxis.title.text") == U_LABEL
    assert page.evaluate("document.getElementById('face')._fullLayout.yaxis.title.text") == V_LABEL
    z = page.evaluate("window.rhView.o3z()")                      # O3's inertial z in every frame
    at = {}
    for i in (int(np.argmin(z)), int(np.argmax(z))):
        page.evaluate(f"window.rhView.setFrame({i})")
        at[i] = page.locator("#face-dot").bounding_box()["x"]
    assert max(z) - min(z) > 100
    assert at[int(np.argmax(z))] > at[int(np.argmin(z))]         # the dot is further right where O3's z is larger
    page.close()


@pytest.mark.parametrize("which", ["paper", "head72"])
def test_the_3d_axes_fit_in_their_panel(browser, pages, which):
    # the whole box of the 3-D axes, with room for the tick labels and titles outside it, is on the page
    page, _ = open_page(browser, pages[which])
    box = page.locator("#g3").bounding_box()
    for x, y in page.evaluate("window.rhView.boxCorners()"):
        assert box["x"] + 40 < x < box["x"] + box["width"] - 40 and box["y"] + 40 < y < box["y"] + box["height"] - 40
    page.close()


def test_axis_titles_are_inside_their_panels(browser, pages):
    # nothing clipped at the panel edges, and the time axis' title under the lowest panel, not over the middle one
    page, _ = open_page(browser, pages["head72"])
    boxes = page.evaluate("""() => {
        const out = {};
        for (const id of ['ts', 'face']) {
          const b = document.getElementById(id).getBoundingClientRect();
          out[id] = {panel: [b.left, b.top, b.right, b.bottom], titles: [...document.querySelectorAll(
            '#' + id + ' .xtitle, #' + id + ' .ytitle, #' + id + ' .y2title, #' + id + ' .y3title')].map(e => {
              const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })};
        }
        const ts = document.getElementById('ts')._fullLayout;
        out.t_title_top = document.querySelector('#ts .xtitle').getBoundingClientRect().top;
        const top = document.getElementById('ts').getBoundingClientRect().top;
        out.y3_bottom = top + ts.yaxis3._offset + ts.yaxis3._length;
        return out; }""")
    for panel in ("ts", "face"):
        left, top, right, bottom = boxes[panel]["panel"]
        assert len(boxes[panel]["titles"]) >= 2
        for l, t, r, b in boxes[panel]["titles"]:
            assert left - 1 <= l and r <= right + 1 and top - 1 <= t and b <= bottom + 1, (panel, (l, t, r, b))
    assert boxes["t_title_top"] > boxes["y3_bottom"]
    page.close()


#: Every test here drives a browser: slow (left out of the quick loop, run by CI).
pytestmark = pytest.mark.slow
