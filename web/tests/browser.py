"""Headless Chromium for the web page (the tests' and `fps.py`'s): Debian's `chromium` and
`chromedriver`, software WebGL2 through SwiftShader; and the page served by `omnibot serve`."""

import contextlib
import re
import shutil
import subprocess


@contextlib.contextmanager
def serve_page(cli: str, page):
    """`omnibot serve PAGE --port 0` for the duration: yields the page's base URL."""
    proc = subprocess.Popen([cli, "serve", str(page), "--port", "0"], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"at (http://127\.0\.0\.1:\d+/)", line)
        if not m:
            raise RuntimeError(f"omnibot serve printed {line!r}")
        yield m.group(1)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def chromium_options(width=1280, height=800):
    from selenium import webdriver

    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for a in [
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--no-first-run",
        "--disable-quic",
        # This machine's network is closed: Chromium's own connections would only be refused.
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--window-size={width},{height}",
        # No GPU: WebGL2 on SwiftShader, Chromium's software rasteriser.
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist",
    ]:
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return opts
