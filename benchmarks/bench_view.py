"""Size and frame rate of the interactive view (paper scenario, 1 pick and the 72-pick head), and a screenshot.

    python benchmarks/bench_view.py [--screenshot docs/images/view.png] [--short]

Builds the pages with the CLI, opens them in headless Chromium (Debian's, with software WebGL) and prints
each page's size and the frames it draws per second when every animation frame shows the next state.
"""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from bench_kernel import machine_info  # noqa: E402
from test_view import ARGS, CHROMIUM, open_page, sync_playwright  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--screenshot", type=Path, default=None)
    ap.add_argument("--short", action="store_true", help="a quick run (CI): 1 s of drawing per page")
    args = ap.parse_args()
    print(f"machine: {machine_info()}")
    work = Path(tempfile.mkdtemp(prefix="rh-view-"))
    pages = {"1 pick (paper-2016)": (work / "v1.html", ["-m", "paper-2016"]),
             "72 picks (transverse-72, with a section)": (work / "v72.html",
                                                          ["-m", "transverse-72", "--section", "rect-4.5x3.5"])}
    for path, extra in pages.values():
        subprocess.run([sys.executable, "-m", "roadheader", "view", *extra, "--out", str(path)], check=True,
                       capture_output=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        for name, (path, _) in pages.items():
            page, log = open_page(browser, path)
            fps = page.evaluate(f"window.rhView.measureFps({1000 if args.short else 5000})")
            frames = page.evaluate("window.rhView.frameCount")
            print(f"{name}: {path.stat().st_size / 1e6:.1f} MB, {frames} frames, {fps:.1f} frames/s drawn "
                  f"(headless Chromium, software WebGL), console errors: {len(log['errors'])}")
            if args.screenshot is not None and "72" in name:
                page.evaluate("window.rhView.setFrame(400)")
                page.wait_for_timeout(500)
                page.screenshot(path=str(args.screenshot), full_page=True)
            page.close()
        browser.close()


if __name__ == "__main__":
    main()
