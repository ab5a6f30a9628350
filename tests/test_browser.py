"""The workstation in a real browser: Debian's chromium driven by Playwright, software WebGL. Screenshots
go to logs/screenshots/ to be looked at; frame rates are not asserted (software rendering). Playwright is
required (a missing one fails); only Debian's chromium, which pip cannot install, may be absent (skip)."""
from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import viser
from playwright import sync_api  # a required test dependency (the [test] extra); only chromium may be absent

from app import tablet_space
from app.server import Workstation
from app.session import Settings

CHROMIUM = Path("/usr/bin/chromium")
SHOTS = Path(__file__).resolve().parent.parent / "logs" / "screenshots"
VIEWPORT = {"width": 1100, "height": 700}

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,  # software WebGL on two cores: a page takes seconds to draw
    pytest.mark.skipif(not CHROMIUM.exists() and not shutil.which("chromium"),
                       reason="Debian chromium is not installed (apt-get install -y chromium)"),
]


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM if CHROMIUM.exists() else shutil.which("chromium")),
                              args=["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                                    "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        yield b
        b.close()


@pytest.fixture
def station(tmp_path):
    ws = Workstation(port=0, library_path=tmp_path / "library.sqlite", time_scale=2.0,
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    yield ws
    ws.stop()


def wait(cond, timeout=30.0, what=""):
    """Wait for a condition of the server's state, polling (the browser runs in its own process)."""
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def open_page(browser, ws, touch=False, url=None):
    context = browser.new_context(viewport=VIEWPORT, has_touch=touch)
    page = context.new_page()
    page.goto(url or ws.url)
    page.wait_for_selector("canvas", timeout=30_000)
    page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=30_000)
    wait(lambda: ws.server.get_clients(), what="the browser registering")
    page.wait_for_function("""() => { const m = window.__viserMutable; return m && m.nodeRefFromName &&
        m.nodeRefFromName['/tablet/screen'] && Object.keys(m.nodeRefFromName).some(n => n.startsWith('/darwin/')); }""",
                           timeout=30_000)
    _dismiss_notifications(page)
    return context, page


def _dismiss_notifications(page):
    # hidden, not clicked: on a loaded machine a click waits for frames software WebGL is slow to draw
    page.add_style_tag(content=".mantine-Notification-root { display: none !important; }")


def client_of(ws):
    (client,) = ws.server.get_clients().values()
    return client


def tablet_view(page, ws):
    page.get_by_role("button", name="Tablet view").click()
    want, _, _ = ws.tablet_view(client_of(ws))
    wait(lambda: np.allclose(client_of(ws).camera.position, want, atol=1e-3),
         what=f"the browser's tablet view at {want}, camera at {client_of(ws).camera.position}")


def page_point(box, ws, world) -> tuple[float, float]:
    """Where a world point appears on the page (`box`: the canvas), from the camera the browser
    reported (OpenCV pinhole)."""
    cam = client_of(ws).camera
    R = viser.transforms.SO3(np.asarray(cam.wxyz)).as_matrix()
    p = R.T @ (np.asarray(world) - np.asarray(cam.position))
    f = 0.5 * cam.image_height / math.tan(cam.fov / 2)
    x, y = cam.image_width / 2 + f * p[0] / p[2], cam.image_height / 2 + f * p[1] / p[2]
    return box["x"] + x * box["width"] / cam.image_width, box["y"] + y * box["height"] / cam.image_height


def drag_path(page, ws, pull=(-85.0, 40.0), steps=5):
    pose = ws.scene.pose
    bird = np.array(ws.session.tablet.screen.bird_px())
    box = page.locator("canvas").first.bounding_box()
    return [page_point(box, ws, tablet_space.px_to_world(pose, bird + np.array(pull) * i / steps))
            for i in range(steps + 1)]


def wait_renders(page, n=3):
    """Wait until the browser has drawn `n` more frames (what just arrived is on screen)."""
    frame = "(window.__viserTestpoints?.rendererInfo?.render?.frame ?? 0)"
    start = page.evaluate(f"() => {frame}")
    page.wait_for_function(f"() => {frame} >= {start + n}", timeout=60_000)


def shot(page, name):
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / name))


def test_page_shows_darwin_at_the_tablet(browser, station):
    context, page = open_page(browser, station)
    try:
        page.wait_for_function("() => document.body.innerText.includes('your turn')", timeout=30_000)
        names = page.evaluate("() => Object.keys(window.__viserMutable.nodeRefFromName)")
        assert "/tablet/screen" in names and "/room/table_top" in names
        assert any(n.startswith("/darwin/") for n in names) and any(n.startswith("/tablet/game/batch") for n in names)
        wait_renders(page)
        shot(page, "workstation.png")
        tablet_view(page, station)
        wait_renders(page)
        shot(page, "tablet-view.png")
    finally:
        context.close()


def test_mouse_drag_on_the_tablet_fires_a_shot(browser, station):
    context, page = open_page(browser, station)
    try:
        tablet_view(page, station)
        path = drag_path(page, station)
        page.mouse.move(*path[0])
        page.mouse.down()
        for point in path[1:]:
            page.mouse.move(*point)
        shot(page, "mouse-pull.png")
        page.mouse.up()
        wait(lambda: station.session.tablet.game.attempt == 1, what="the bird fired by the mouse drag")
        wait(lambda: station.session.learner.library.count("demonstration") == 1, what="the case")
        shot(page, "mouse-shot.png")
    finally:
        context.close()


def test_touch_drag_on_the_tablet_fires_a_shot(browser, station):
    context, page = open_page(browser, station, touch=True)
    try:
        tablet_view(page, station)
        path = drag_path(page, station, pull=(-70.0, 55.0))
        cdp = context.new_cdp_session(page)
        cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": path[0][0], "y": path[0][1]}]})
        for x, y in path[1:]:
            cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [{"x": x, "y": y}]})
        cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
        wait(lambda: station.session.tablet.game.attempt == 1, what="the bird fired by the touch drag")
        (case,) = wait_cases(station)
        assert 'source="teacher"' in case.solution_xml
    finally:
        context.close()


def wait_cases(ws, n=1):
    wait(lambda: ws.session.learner.library.count("demonstration") == n, what=f"{n} case(s)")
    return ws.session.learner.library.cases("demonstration")


def test_spec_editor_applies(browser, station):
    context, page = open_page(browser, station)
    try:
        page.get_by_role("tab", name="Spec").click()
        editor = page.locator("textarea").first
        text = editor.input_value()
        assert "<taskSpec" in text
        start = text.index('<feature name="birdsLeft"')
        end = text.index("</feature>", start) + len("</feature>")
        editor.fill(text[:start] + text[end:])
        page.get_by_role("button", name="Apply").click()
        wait(lambda: "birdsLeft" not in [f.name for f in station.session.learner.spec.problem],
             what="the spec applied")
        page.wait_for_function("() => document.body.innerText.includes('cases re-encoded')", timeout=30_000)
        editor.fill("<taskSpec>")
        page.get_by_role("button", name="Apply").click()
        page.wait_for_function("() => document.body.innerText.includes('The spec has errors')", timeout=30_000)
        shot(page, "spec-error.png")
        assert "birdsLeft" not in [f.name for f in station.session.learner.spec.problem]
    finally:
        context.close()


def test_on_the_network_the_token_url_opens_the_page_and_the_bare_url_does_not(browser, tmp_path):
    ws = Workstation(host="0.0.0.0", port=0, library_path=tmp_path / "library.sqlite",
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    try:
        context = browser.new_context(viewport=VIEWPORT)
        refused = context.new_page().goto(ws.url)
        assert refused.status == 403 and "token" in refused.text()
        context.close()
        assert not ws.server.get_clients()
        context, page = open_page(browser, ws, url=ws.token_url)   # the page connects with the cookie
        assert ws.access.token not in page.url, "the token leaves the address bar"
        assert ws.access.token not in page.content()
        page.get_by_role("button", name="Darwin, your turn").wait_for(timeout=30_000)   # the panel is there
        assert len(ws.server.get_clients()) == 1
        shot(page, "token-url.png")
        context.close()
    finally:
        ws.stop()
