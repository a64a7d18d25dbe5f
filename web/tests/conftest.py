"""Fixtures of the web page's browser tests: the page served by `omnibot serve`, and headless
Chromium (Debian's `chromium` and `chromium-driver`, software WebGL through SwiftShader) on it.

Without a built page, a browser or the CLI the tests skip, unless OMNIBOT_WEB_REQUIRED=1 (CI),
where they fail instead."""

import os
import pathlib
import shutil
import time

import pytest

from browser import chromium_options, serve_page

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAGE = pathlib.Path(os.environ.get("OMNIBOT_WEB_PAGE", ROOT / "target" / "web-page"))
REQUIRED = os.environ.get("OMNIBOT_WEB_REQUIRED") == "1"


def missing(why: str):
    if REQUIRED:
        pytest.fail(why)
    pytest.skip(why)


def cli_binary() -> str | None:
    env = os.environ.get("OMNIBOT_BIN")
    if env:
        return env
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "omnibot"
        if p.exists():
            return str(p)
    return shutil.which("omnibot")


@pytest.fixture(scope="session")
def server():
    """`omnibot serve PAGE --port 0`: the page's base URL."""
    cli = cli_binary()
    if cli is None:
        missing("the omnibot CLI is not built (cargo build) and OMNIBOT_BIN is not set")
    if not (PAGE / "index.html").exists():
        missing(f"{PAGE} has no web page: build it with `bash web/build.sh`")
    with serve_page(cli, PAGE) as url:
        yield url


def make_browser(profile_dir, *extra_args):
    """Headless Chromium with its own profile folder (and `extra_args`)."""
    if shutil.which("chromedriver") is None or shutil.which("chromium") is None:
        missing("chromium and chromedriver are not installed (apt-get install chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = chromium_options()
    opts.add_argument(f"--user-data-dir={profile_dir}")
    for a in extra_args:
        opts.add_argument(a)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)
    driver.set_script_timeout(30)
    return driver


@pytest.fixture
def browser(tmp_path):
    driver = make_browser(tmp_path / "profile")
    yield driver
    driver.quit()


class Page:
    """The sandbox's page in the browser: its state (`window.omnibot.state()`) and its canvas."""

    def __init__(self, driver, base: str):
        self.driver = driver
        self.base = base

    def open(self, query: str = "") -> "Page":
        self.driver.get(self.base + query)
        self.wait(lambda s: s["ready"] and s["fps"] is not None, 60, "the first frames")
        return self

    def failure(self, timeout_s: float = 30) -> str:
        """The error the page shows once it has failed (`<body data-omnibot="failed">`)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            text = self.driver.execute_script(
                "return document.body.dataset.omnibot === 'failed'"
                " ? document.getElementById('omnibot-error').textContent : null"
            )
            if text:
                return text
            time.sleep(0.2)
        pytest.fail(f"the page did not fail within {timeout_s} s")

    def state(self) -> dict | None:
        return self.driver.execute_script("return window.omnibot ? window.omnibot.state() : null")

    def call(self, script: str, *args):
        return self.driver.execute_script(script, *args)

    def wait(self, pred, timeout_s: float, what: str) -> dict:
        end = time.monotonic() + timeout_s
        last = None
        while time.monotonic() < end:
            failed = self.driver.execute_script(
                "return document.body.dataset.omnibot === 'failed'"
                " ? document.getElementById('omnibot-error').textContent : null"
            )
            if failed:
                pytest.fail(failed)
            last = self.state()
            if last and last.get("error"):
                pytest.fail(f"the sandbox stopped: {last['error']}")
            if last and pred(last):
                return last
            time.sleep(0.2)
        logs = "\n".join(e["message"] for e in self.driver.get_log("browser")[-20:])
        brief = {k: last.get(k) for k in ("t_s", "scene", "fps", "notice", "last_goal")} if last else None
        pytest.fail(f"waited {timeout_s} s for {what}; state {brief}\nbrowser log:\n{logs}")

    def canvas(self):
        from selenium.webdriver.common.by import By

        return self.driver.find_element(By.ID, "omnibot-canvas")

    def screen_of(self, x: float, y: float) -> list[float]:
        p = self.call("return window.omnibot.screenOf(arguments[0], arguments[1])", x, y)
        assert p is not None, f"({x}, {y}) is not in view"
        return p

    def offset_of(self, x: float, y: float) -> tuple[int, int]:
        """Selenium's pointer offset (from the canvas's centre) of the floor point (x, y)."""
        px, py = self.screen_of(x, y)
        rect = self.canvas().rect
        return round(px - rect["width"] / 2), round(py - rect["height"] / 2)


@pytest.fixture
def page(browser, server) -> Page:
    return Page(browser, server)
