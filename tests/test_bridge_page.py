"""The page in a real browser: Debian's headless Chromium, driven with Selenium (docs/bridge.md).

The test starts the browser itself (a fresh profile in tmp_path) and skips, saying why, where
Chromium, its driver or Selenium is not installed (``apt-get install chromium chromium-driver``,
``pip install selenium``). It checks that the page loads with no console errors and draws the
table, that a typed turn makes the robot highlight a glass and the sphere appears over it, that
the No button answers, that a click on glass 1 points at it and moves the belief, and that the
mouse over the view streams gaze. A screenshot of the highlight is saved in tmp_path.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",  # WebGL in software, for our own page (Chromium asks for the opt-in)
    "--window-size=1280,860",
)
WAIT_S = 20


@pytest.fixture
def browser(tmp_path):
    webdriver = pytest.importorskip("selenium.webdriver", reason="Selenium is not installed (pip install selenium)")
    pytest.importorskip("websockets", reason="the bridge needs websockets (the 'test' extra)")
    for path, package in ((CHROMIUM, "chromium"), (DRIVER, "chromium-driver")):
        if not Path(path).exists():
            pytest.skip(f"{path} is not installed (apt-get install {package})")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={tmp_path / 'profile'}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    driver.set_page_load_timeout(WAIT_S)
    try:
        yield driver
    finally:
        driver.quit()


def until(driver, script, what):
    """Wait until the page's ``script`` (an expression) is truthy; return its value."""
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, WAIT_S, poll_frequency=0.05).until(
        lambda d: d.execute_script(f"return {script}"), message=f"the page never showed {what}"
    )


def console_errors(driver):
    return [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]


def angle(u, v):
    dot = sum(a * b for a, b in zip(u, v, strict=True))
    return math.acos(max(-1.0, min(1.0, dot / math.dist(u, (0, 0, 0)) / math.dist(v, (0, 0, 0)))))


def test_the_page_shows_the_session_and_takes_turns_clicks_and_gaze(browser, tmp_path):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from test_bridge import served

    with served() as (session, events):
        world = session.session.model.world
        browser.get(session.server.page_url)
        until(browser, "window.deixis && window.deixis.state.connected && window.deixis.view.built", "the table")
        assert until(browser, "document.getElementById('title').textContent", "the title") == "Deixis · pvd (table)"
        assert len(browser.find_elements(By.CSS_SELECTOR, "#belief li")) == world.n

        # a typed turn: the robot highlights one of the glasses, and the sphere is over it
        browser.find_element(By.ID, "turn").send_keys("the glass", Keys.ENTER)
        asked = until(browser, "window.deixis.highlighted()", "the highlight sphere")
        assert asked in ("glass_1", "glass_2")
        action = events.wait(
            lambda e: e["event"] == "action" and e["action"]["kind"] == "highlight", what="the highlight"
        )
        assert action["action"]["item"] == asked
        sphere = browser.execute_script("return window.deixis.view.sphere.position.toArray()")
        assert sphere == pytest.approx(list(world.positions[world.index(asked)]))
        shot = tmp_path / "bridge.png"
        browser.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000

        # No: the robot picks the other glass, and a new trial starts with the belief uniform
        browser.find_element(By.ID, "no").click()
        other = ({"glass_1", "glass_2"} - {asked}).pop()
        picked = events.wait(lambda e: e["event"] == "trial" and e["status"] == "picked", what="the pick")
        assert picked["item"] == other
        until(browser, "window.deixis.state.trial && window.deixis.state.trial.trial === 2", "trial 2")
        assert not browser.execute_script("return window.deixis.highlighted()")

        # a click on glass 1 (gaze off, so the click alone moves the belief): a ray from the hand at it
        browser.find_element(By.ID, "gaze").click()
        canvas = browser.find_element(By.ID, "scene")
        x, y = browser.execute_script("const p = window.deixis.screenOf('glass_1'); return [p.x, p.y]")
        box = browser.execute_script(
            "const r = arguments[0].getBoundingClientRect(); return [r.left, r.top, r.width, r.height]", canvas
        )
        dx, dy = x - (box[0] + box[2] / 2), y - (box[1] + box[3] / 2)
        ActionChains(browser).move_to_element_with_offset(canvas, round(dx), round(dy)).click().perform()
        pointed = events.wait(
            lambda e: e["event"] == "observation" and e["observation"]["kind"] == "gesture", what="the pointing"
        )["observation"]
        aims = {
            item: angle(pointed["data"]["direction"], world.positions[i] - pointed["data"]["origin"])
            for i, item in enumerate(world.item_ids)
        }
        assert min(aims, key=aims.get) == "glass_1" and aims["glass_1"] < 0.02  # at the centre, within a pixel or two
        assert pointed["data"]["origin"] == pytest.approx(list(world.hand)) and pointed["source"].startswith("bridge:")
        # glass 2 is 0.09 rad further from the ray than glass 1 (σ = 0.06): glass 1 gets most of the belief
        moved = until(
            browser, "window.deixis.state.belief.glass_1 > 0.5 && window.deixis.state.belief", "the belief move"
        )
        assert max(moved, key=moved.get) == "glass_1"

        # the mouse over the view, with gaze on, streams gaze: the robot plans with it
        browser.find_element(By.ID, "gaze").click()
        ActionChains(browser).move_to_element_with_offset(canvas, round(dx) + 5, round(dy)).perform()
        streaming = events.wait(
            lambda e: e["event"] == "sensors" and e["sensors"]["gaze"] == "streamed", what="gaze streamed"
        )
        assert streaming["sensors"]["language"] == "turns"
        events.wait(lambda e: e["event"] == "observation" and e["observation"]["kind"] == "gaze", what="a gaze ray")
        until(
            browser, "window.deixis.state.trial.status === 'picked' || window.deixis.state.trial.trial > 2", "the pick"
        )

        assert console_errors(browser) == []


def test_the_robots_point_and_look_are_drawn_as_rays_at_the_item(browser):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from test_bridge import served

    with served(feedback=["point", "look"]) as (session, events):
        world = session.session.model.world
        browser.get(session.server.page_url)
        until(browser, "window.deixis && window.deixis.state.connected && window.deixis.view.built", "the table")
        browser.find_element(By.ID, "turn").send_keys("the glass", Keys.ENTER)
        kind = until(
            browser,
            "['point', 'look'].includes(window.deixis.state.action?.kind) && window.deixis.state.action.kind",
            "a question",
        )
        item = browser.execute_script("return window.deixis.state.action.item")
        ray = "pointRay" if kind == "point" else "lookRay"
        visible, end = browser.execute_script(
            f"const r = window.deixis.view.{ray}; const p = r.geometry.attributes.position;"
            " return [r.visible, [p.getX(1), p.getY(1), p.getZ(1)]]"
        )
        assert visible and end == pytest.approx(list(world.positions[world.index(item)]))
        start = browser.execute_script(
            f"const p = window.deixis.view.{ray}.geometry.attributes.position; return [p.getX(0), p.getY(0), p.getZ(0)]"
        )
        if kind == "look":  # from the robot's face (eq. 7.5 measures the look from there)
            assert start == pytest.approx(list(world.face))
        assert not browser.execute_script("return window.deixis.highlighted()")
        assert console_errors(browser) == []
