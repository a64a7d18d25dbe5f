"""The web page's frame rate in headless Chromium (software WebGL2), per scene: frames per
second, simulated seconds per wall second and the Rust side's work per frame, over 10 s after
5 s of warm-up. Not a test (timings flake); the figures of the web build's notes come from it.

    python web/tests/fps.py [--size 1280x800] [SCENE ...]     (default: playground, paper-ellipse, fleet)

Needs the page built (`bash web/build.sh`), the CLI (target/debug or release, or $OMNIBOT_BIN),
selenium, chromium and chromedriver."""

import argparse
import pathlib
import shutil
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from browser import chromium_options, serve_page  # noqa: E402
from conftest import PAGE, cli_binary  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="*", default=["playground.ron", "paper-ellipse.ron", "fleet.ron"])
    ap.add_argument("--size", default="1280x800", help="the browser window, WxH")
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    cli = cli_binary()
    if cli is None or not (PAGE / "index.html").exists():
        print("error: needs the CLI (cargo build) and the page (bash web/build.sh)", file=sys.stderr)
        return 2
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    with serve_page(cli, PAGE) as url:
        for scene in a.scenes:
            d = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=chromium_options(w, h))
            try:
                d.get(f"{url}?scene={scene}")
                state = lambda: d.execute_script("return window.omnibot && window.omnibot.state ? window.omnibot.state() : null")  # noqa: E731
                end = time.monotonic() + 60
                while time.monotonic() < end and not ((s := state()) and s["ready"] and s["fps"]):
                    time.sleep(0.5)
                time.sleep(5)
                s0, t0 = state(), time.monotonic()
                time.sleep(a.seconds)
                s1, wall = state(), time.monotonic() - t0
                print(
                    f"{scene}: canvas {s1['canvas_px'][0]}x{s1['canvas_px'][1]} px, "
                    f"{(s1['frames'] - s0['frames']) / wall:.1f} frames/s, "
                    f"{(s1['t_s'] - s0['t_s']) / wall:.3f} simulated s per wall s, "
                    f"median {s1['median_frame_ms']:.1f} ms of work a frame, adapter {s1['adapter']}"
                )
            finally:
                d.quit()
    return 0


if __name__ == "__main__":
    sys.exit(main())
