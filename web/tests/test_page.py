"""The sandbox in a web page, in headless Chromium: it loads and draws, robots follow their
scene's reference, clicks and drags on the floor send goals, keys act, scenes load from the list
and from text pasted or dropped (with file:line:column errors), and no file is written."""

import io
import math
import time

import pytest
from selenium.webdriver.common.action_chains import ActionChains

from conftest import PAGE, Page, make_browser


def dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def robot(state: dict, i: int = 0) -> dict:
    return state["robots"][i]


def test_the_page_draws_the_scene_and_its_panel(page: Page):
    from PIL import Image, ImageStat

    page.open()
    s = page.wait(lambda s: s["t_s"] > 0.5, 30, "half a second of simulated time")
    assert s["scene"] == "playground"
    # One thread: the physics' lanes run on the page's own.
    assert s["threads"] == 1
    png = page.canvas().screenshot_as_png
    img = Image.open(io.BytesIO(png)).convert("RGB")
    w, h = img.size
    assert w > 600 and h > 400, img.size
    # Not blank: the floor, its grid, the panel's text and the robot make many colours.
    colours = img.getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) > 500, f"{len(colours or [])} colours"
    # The robot (its blue chassis) is drawn where the page says its floor point is.
    x, y = page.screen_of(*robot(s)["pose"][:2])
    sx, sy = w / page.canvas().rect["width"], h / page.canvas().rect["height"]
    near = [
        img.getpixel((int(x * sx) + dx, int(y * sy) + dy))
        for dx in range(-6, 7, 2)
        for dy in range(-6, 7, 2)
    ]
    assert any(b > r + 60 and b > 120 for r, g, b in near), near
    # The panel (right) is egui's, drawn in the canvas: darker than the floor.
    panel = img.crop((w - 200, 50, w - 10, 150))
    assert ImageStat.Stat(panel.convert("L")).mean[0] < 110


def test_the_robot_follows_its_scenes_reference(page: Page):
    page.open("?scene=paper-ellipse.ron")
    s0 = page.state()
    assert s0["scene"] == "paper-ellipse"
    start = robot(s0)["pose"]
    s = page.wait(lambda s: s["t_s"] > 6.0, 90, "6 s of simulated time")
    r = robot(s)
    moved = dist(r["pose"], start)
    assert moved > 0.2, f"the robot moved {moved:.3f} m in {s['t_s']:.1f} s"
    # Tracking: within 5 cm of the reference after the transient (the paper's ellipse converges).
    assert dist(r["pose"], r["reference_pose"]) < 0.05, (r["pose"], r["reference_pose"])
    # Adaptation runs: the estimates exist and are finite.
    assert r["estimates"] is not None and all(math.isfinite(v) for v in r["estimates"])
    # Real time from the browser's clock: simulated time keeps up with the wall (software GL
    # at a few tens of frames per second; the physics is not frame-bound).
    wall0, t0 = time.monotonic(), page.state()["t_s"]
    time.sleep(3.0)
    rate = (page.state()["t_s"] - t0) / (time.monotonic() - wall0)
    assert 0.6 < rate < 1.2, f"{rate:.2f} simulated s per wall s"


def test_a_click_on_the_floor_sends_the_robot_there(page: Page):
    page.open()
    target = (0.6, -0.5)
    dx, dy = page.offset_of(*target)
    ActionChains(page.driver).move_to_element_with_offset(page.canvas(), dx, dy).click().perform()
    s = page.wait(lambda s: s["last_goal"] is not None, 10, "the goal")
    goal = s["last_goal"]
    assert dist(goal, target) < 0.03, f"clicked {target}, goal {goal}"
    # The robot's own goal is the clicked point (the run takes it at its next tick).
    page.wait(lambda s: s["robots"][0]["goal"] is not None and dist(robot(s)["goal"], goal) < 1e-9, 10, "the robot's goal")
    s = page.wait(lambda s: dist(robot(s)["pose"], goal) < 0.05, 60, "the robot at its goal")
    assert dist(robot(s)["pose"], goal) < 0.05


def test_a_drag_on_the_floor_sets_the_goals_heading(page: Page):
    page.open()
    at, towards = (-0.4, 0.5), (-0.4, 0.9)  # due +y: heading π/2
    ax, ay = page.offset_of(*at)
    bx, by = page.offset_of(*towards)
    (
        ActionChains(page.driver)
        .move_to_element_with_offset(page.canvas(), ax, ay)
        .click_and_hold()
        .move_by_offset((bx - ax) // 2, (by - ay) // 2)
        .move_by_offset(bx - ax - (bx - ax) // 2, by - ay - (by - ay) // 2)
        .release()
        .perform()
    )
    s = page.wait(lambda s: s["last_goal"] is not None, 10, "the goal")
    x, y, heading = s["last_goal"]
    assert dist((x, y), at) < 0.03, s["last_goal"]
    assert abs(math.remainder(heading - math.pi / 2, 2 * math.pi)) < 0.1, heading
    s = page.wait(
        lambda s: abs(math.remainder(robot(s)["pose"][2] - heading, 2 * math.pi)) < 0.05
        and dist(robot(s)["pose"], (x, y)) < 0.05,
        60,
        "the robot at its goal, turned",
    )


def test_keys_drop_payloads_and_switch_the_view(page: Page):
    page.open()
    page.canvas().click()  # focus (a click is also a goal: fine)
    m0 = robot(page.state())["mass_kg"]
    ActionChains(page.driver).send_keys("p").perform()
    s = page.wait(lambda s: robot(s)["payloads"] == 1, 10, "a payload on the robot")
    assert robot(s)["mass_kg"] == pytest.approx(m0 + 10.0)
    ActionChains(page.driver).key_down("\ue008").send_keys("p").key_up("\ue008").perform()
    page.wait(lambda s: robot(s)["payloads"] == 0, 10, "the payload off")
    top = page.state()["camera"]["top"]
    ActionChains(page.driver).send_keys("t").perform()
    page.wait(lambda s: s["camera"]["top"] != top, 10, "the other view")
    ActionChains(page.driver).send_keys(" ").perform()
    s = page.wait(lambda s: s["paused"], 10, "the pause")
    t = s["t_s"]
    time.sleep(0.5)
    assert page.state()["t_s"] == t
    # F9 writes a recording natively; the page writes no files and says so.
    ActionChains(page.driver).send_keys("\ue039").perform()
    s = page.wait(lambda s: s["notice"] is not None, 10, "the notice")
    assert "writes no files" in s["notice"]


@pytest.mark.parametrize("name", ["fleet.ron", "compare.ron", "payload-change.ron", "paper-line"])
def test_shipped_scenes_load_from_the_page(page: Page, name: str):
    page.open()
    assert name.removesuffix(".ron") + ".ron" in page.call("return window.omnibot.scenes()")
    assert page.call("return window.omnibot.loadScene(arguments[0])", name) is None
    s = page.wait(lambda s: s["scene"] == name.removesuffix(".ron"), 10, f"{name} loaded")
    t0 = s["t_s"]
    page.wait(lambda s: s["t_s"] > t0 + 1.0, 30, "a second of it")
    assert len(s["robots"]) >= 1


def test_an_unknown_scene_in_the_address_starts_the_playground_and_says_why(page: Page):
    page.open("?scene=nowhere.ron")
    assert page.state()["scene"] == "playground"
    shown = page.call("const e = document.getElementById('scene-error'); return e.hidden ? null : e.textContent")
    assert shown.startswith("no shipped scene is called `nowhere.ron` (the shipped scenes: "), shown
    # The page works on: another scene loads.
    assert page.call("return window.omnibot.loadScene('fleet.ron')") is None


def test_the_scene_list_follows_the_running_scene(page: Page):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    def listed(want: str):
        end = time.monotonic() + 5
        while (v := page.call("return document.getElementById('scene').value")) != want:
            assert time.monotonic() < end, f"the list shows {v!r}, not {want!r}"
            time.sleep(0.1)

    page.open("?scene=fleet")
    listed("fleet.ron")
    # Key 4 loads the fourth shipped scene (figure-eight): the list shows it.
    page.canvas().click()
    ActionChains(page.driver).send_keys("4").perform()
    page.wait(lambda s: s["scene"] == "figure-eight", 10, "figure-eight from key 4")
    listed("figure-eight.ron")
    # Choosing fleet again from the list loads it again.
    Select(page.driver.find_element(By.ID, "scene")).select_by_value("fleet.ron")
    page.wait(lambda s: s["scene"] == "fleet", 10, "fleet from the list")
    # A scene of one's own: the list says so.
    page.call("return window.omnibot.loadSceneText(arguments[0], 'mine.ron')", SCENE)
    page.wait(lambda s: s["scene"] == "pasted", 10, "the pasted scene")
    listed("")


def test_without_webgl2_the_page_says_it_cannot_draw(tmp_path, server):
    driver = make_browser(tmp_path / "profile", "--disable-webgl", "--disable-webgl2")
    try:
        driver.get(server)
        text = Page(driver, server).failure()
        assert text.startswith("omnibot stopped: cannot draw in this page: "), text
        assert "xvfb" not in text
    finally:
        driver.quit()


def test_a_folder_without_the_module_says_so_instead_of_loading_forever(tmp_path):
    import shutil
    import subprocess
    import sys

    for f in ["index.html", "omnibot.js", "omnibot.css"]:
        shutil.copy(PAGE / f, tmp_path / f)
    http = subprocess.Popen(
        [sys.executable, "-u", "-m", "http.server", "0", "--bind", "127.0.0.1", "-d", str(tmp_path)],
        stdout=subprocess.PIPE,
        text=True,
    )
    driver = make_browser(tmp_path / "profile")
    try:
        port = http.stdout.readline().split(" port ")[1].split(" ")[0]
        url = f"http://127.0.0.1:{port}/"
        driver.get(url)
        text = Page(driver, url).failure()
        assert text.startswith("omnibot could not start: the page's module (omnibot_web.js, omnibot_web_bg.wasm) did not load: "), text
        assert text.endswith("is this folder the output of `bash web/build.sh`?"), text
    finally:
        driver.quit()
        http.terminate()
        http.wait(timeout=10)


def test_an_unknown_scene_is_refused_with_the_list(page: Page):
    page.open()
    why = page.call("return window.omnibot.loadScene('nope.ron')")
    assert why.startswith("no shipped scene is called `nope.ron` (the shipped scenes: paper-stabilize.ron,")
    assert page.state()["scene"] == "playground"


SCENE = """Scene(
    name: "pasted",
    duration_s: 30.0,
    robots: [
        (name: "a", start: (x: 0.0, y: 0.0, theta: 0.0), controller: Adaptive(),
         reference: Goal(pose: (x: 0.5, y: 0.3, theta: 0.0))),
        (name: "b", start: (x: -1.0, y: 0.5, theta: 0.0), controller: Adaptive(),
         reference: Goal(pose: (x: -0.5, y: 0.5, theta: 1.0))),
    ],
)
"""


def test_a_pasted_scene_runs_and_a_broken_one_names_its_line_and_column(page: Page):
    page.open()
    assert page.call("return window.omnibot.loadSceneText(arguments[0], 'mine.ron')", SCENE) is None
    s = page.wait(lambda s: s["scene"] == "pasted", 10, "the pasted scene")
    assert [r["name"] for r in s["robots"]] == ["a", "b"]
    page.wait(lambda s: dist(robot(s)["pose"], (0.5, 0.3)) < 0.05, 60, "robot a at its goal")
    broken = SCENE.replace("Goal(pose: (x: -0.5,", "Goal(pose: (x: -0.5 +,")
    why = page.call("return window.omnibot.loadSceneText(arguments[0], 'mine.ron')", broken)
    assert why is not None and why.startswith("mine.ron:8:"), why
    # The running scene is kept, and the page shows why.
    assert page.state()["scene"] == "pasted"
    shown = page.call("const e = document.getElementById('scene-error'); return e.hidden ? null : e.textContent")
    assert shown == why


def test_a_scene_file_dropped_on_the_page_loads(page: Page):
    page.open()
    page.call(
        """const dt = new DataTransfer();
        dt.items.add(new File([arguments[0]], 'dropped.ron', {type: 'text/plain'}));
        document.body.dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));""",
        SCENE.replace('name: "pasted"', 'name: "dropped"'),
    )
    s = page.wait(lambda s: s["scene"] == "dropped", 10, "the dropped scene")
    assert len(s["robots"]) == 2
