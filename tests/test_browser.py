"""The workstation in a real browser: Debian's chromium driven by Playwright, software WebGL. The teacher's
page at 1280 x 800 (the game window, Darwin in the 3D view, the control panel), the tablet device page
on a phone with touch, and the 3D tablet's own drags. Screenshots go to logs/screenshots/ (or to
$TEACHPAD_SCREENSHOTS, e.g. docs/screenshots) to be looked at; frame rates are not asserted. Playwright
is required (a missing one fails); only Debian's chromium, which pip cannot install, may be absent
(skip)."""
from __future__ import annotations

import math
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import viser
from playwright import sync_api  # a required test dependency (the [test] extra); only chromium may be absent
from PIL import Image

from app import tablet_space
from app.layout import GAME_WINDOW_WIDTH
from app.scene import HEAD_CENTRE_TORSO
from app.server import Workstation
from app.session import Settings
from web_tablet.screen import DRAG_RADIUS_PX

CHROMIUM = Path("/usr/bin/chromium")
REPO = Path(__file__).resolve().parent.parent
SHOTS = Path(os.environ.get("TEACHPAD_SCREENSHOTS") or REPO / "logs" / "screenshots")
DESK = {"width": 1280, "height": 800}
PHONE = {"width": 390, "height": 844}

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
                                    "--disable-component-update", "--disable-sync", "--no-first-run",
                                    "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        yield b
        b.close()


@pytest.fixture
def station(make_station):
    return make_station(1.0)


def wait(cond, timeout=60.0, what=""):
    """Wait for a condition of the server's state, polling (the browser runs in its own process)."""
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def open_page(browser, ws, viewport=DESK, touch=False, url=None):
    """The teacher's page, connected, its scene drawn."""
    context = browser.new_context(viewport=viewport, has_touch=touch)
    context.set_default_timeout(120_000)   # two shared cores: the page may answer slowly
    page = context.new_page()
    page.goto(url or ws.url)
    page.wait_for_selector("canvas", timeout=60_000)
    page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=60_000)
    wait(lambda: ws.server.get_clients(), what="the browser registering")
    page.wait_for_function("""() => { const m = window.__viserMutable; return m && m.nodeRefFromName &&
        m.nodeRefFromName['/tablet/screen'] && Object.keys(m.nodeRefFromName).some(n => n.startsWith('/darwin/')); }""",
                           timeout=60_000)
    # hidden, not clicked: on a loaded machine a click waits for frames software WebGL is slow to draw
    page.add_style_tag(content=".mantine-Notification-root { display: none !important; }")
    return context, page


def game_frame(page, ws):
    """The game window's frame (the tablet page inside the teacher's page), once it has drawn."""
    # Playwright's own wait: its sync API learns of new frames only inside its calls, never while we poll
    frame = page.wait_for_selector('iframe[title="The tablet"]', state="attached", timeout=60_000).content_frame()
    frame.wait_for_url(lambda url: f":{ws.tablet_page.port}/" in url, timeout=60_000)   # srcdoc, then the page
    frame.wait_for_function("() => Number(document.body.dataset.seq) > 0", timeout=60_000)
    return frame


def game_box(page, frame) -> tuple[float, float, float]:
    """Where the game's pixel (0, 0) is on the page, and page pixels per tablet pixel."""
    outer = page.locator('iframe[title="The tablet"]').bounding_box()
    d = frame.evaluate("() => document.body.dataset")
    return outer["x"] + float(d["gameX"]), outer["y"] + float(d["gameY"]), float(d["gameScale"])


def client_of(ws):
    (client,) = ws.server.get_clients().values()
    return client


def page_point(page, ws, world) -> tuple[float, float]:
    """Where a world point appears on the page, from the camera the browser reported (OpenCV pinhole)."""
    box = page.locator("canvas").first.bounding_box()
    cam = client_of(ws).camera
    R = viser.transforms.SO3(np.asarray(cam.wxyz)).as_matrix()
    p = R.T @ (np.asarray(world) - np.asarray(cam.position))
    f = 0.5 * cam.image_height / math.tan(cam.fov / 2)
    x, y = cam.image_width / 2 + f * p[0] / p[2], cam.image_height / 2 + f * p[1] / p[2]
    return box["x"] + x * box["width"] / cam.image_width, box["y"] + y * box["height"] / cam.image_height


def wait_renders(page, n=3):
    """Wait until the browser has drawn `n` more 3D frames (what just arrived is on screen)."""
    frame = "(window.__viserTestpoints?.rendererInfo?.render?.frame ?? 0)"
    start = page.evaluate(f"() => {frame}")
    page.wait_for_function(f"() => {frame} >= {start + n}", timeout=60_000)


def shot(page, name):
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / name))
    return SHOTS / name


def frozen(ws):
    """Stop the session's clock (for a screenshot of a moment); returns a function that restarts it."""
    scale, ws.time_scale = ws.time_scale, 0.0
    return lambda: setattr(ws, "time_scale", scale)


def red_blob_diameter(png: Path, centre, radius=30) -> float:
    """The diameter (px) of the bird-red blob around `centre` in a screenshot, from its area."""
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    x, y = int(round(centre[0])), int(round(centre[1]))
    patch = img[max(y - radius, 0):y + radius, max(x - radius, 0):x + radius]
    red = (patch[..., 0] > 150) & (patch[..., 1] < 90) & (patch[..., 2] < 90)
    return 2.0 * math.sqrt(red.sum() / math.pi)


def inside(point, box) -> bool:
    return box["x"] <= point[0] <= box["x"] + box["width"] and box["y"] <= point[1] <= box["y"] + box["height"]


def test_the_default_view_shows_the_game_large_and_darwin_beside_it(browser, station):
    """At 1280 x 800: the bird at least 10 px across (measured in the screenshot), a full pull at least
    60 px, the HUD upright in the game window, and Darwin's head and reaching hand in the 3D view,
    under neither the game window nor the control panel."""
    context, page = open_page(browser, station)
    try:
        frame = game_frame(page, station)
        wait_renders(page)
        png = shot(page, "default-view.png")
        gx, gy, scale = game_box(page, frame)
        screen = station.session.tablet.screen
        bird = screen.bird_px()
        on_page = (gx + bird[0] * scale, gy + bird[1] * scale)
        radius_px = next(d.circle[2] for d in station.session.tablet.game.drawables()
                         if d.kind == "bird" and d.state == "ready") * screen.scale
        measured = red_blob_diameter(png, on_page)
        assert measured >= 10.0 and abs(measured - 2 * radius_px * scale) < 3.0, measured
        assert DRAG_RADIUS_PX * scale >= 60.0
        assert scale * 1024 >= 0.95 * GAME_WINDOW_WIDTH
        window = page.locator('iframe[title="The tablet"]').bounding_box()
        button = page.get_by_role("button", name="Darwin, your turn").bounding_box()
        said = page.get_by_text("Nothing said yet.").bounding_box()
        panel = {"x": button["x"] - 12, "y": 0, "width": DESK["width"], "height": said["y"] + said["height"] + 12}
        room = station.scene.room
        for what, world in [("head", room.torso_to_world(HEAD_CENTRE_TORSO)),
                            ("hand", tablet_space.px_to_world(station.scene.pose, bird, 0.01))]:
            p = page_point(page, station, world)
            assert 0 <= p[0] <= DESK["width"] and 0 <= p[1] <= DESK["height"], (what, p)
            assert not inside(p, window) and not inside(p, panel), (what, p, window, panel)
        # the orbit stays, gentler than viser's default (camera-controls' speed 1)
        page.wait_for_function("() => window.__viserMutable.cameraControl.azimuthRotateSpeed < 0.5")
    finally:
        context.close()


def test_a_mouse_drag_in_the_game_window_shows_the_aim_and_fires(browser, station):
    context, page = open_page(browser, station)
    try:
        frame = game_frame(page, station)
        gx, gy, scale = game_box(page, frame)
        bird = np.array(station.session.tablet.screen.bird_px())
        page.mouse.move(gx + bird[0] * scale, gy + bird[1] * scale)
        page.mouse.down()
        for i in range(1, 6):
            x, y = bird + np.array([-80.0, 40.0]) * i / 5
            page.mouse.move(gx + x * scale, gy + y * scale)
        frame.wait_for_function("() => document.body.dataset.aim === '1'", timeout=60_000)
        shot(page, "mid-pull.png")
        page.mouse.up()
        wait(lambda: station.session.tablet.game.attempt == 1, what="the bird fired by the mouse drag")
        wait(lambda: station.session.learner.library.count("demonstration") == 1, what="the case")
    finally:
        context.close()


def test_darwin_thinks_then_drags_in_view(browser, station):
    s = station.session
    context, page = open_page(browser, station)
    try:
        game_frame(page, station)
        bird = s.tablet.screen.bird_px()
        assert s.teacher_drag_start(bird) and s.teacher_drag_end((bird[0] - 85.0, bird[1] + 40.0))
        wait(lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming" and s.learner.library.count(
            "demonstration") == 1, what="the teacher's shot resolved")
        page.get_by_role("button", name="Darwin, your turn").click()
        wait(lambda: s.phase == "thinking" and s.body._gesture is not None and s.body._gesture_t > 0.5,
             what="Darwin thinking")
        go = frozen(station)
        wait_renders(page)
        shot(page, "darwin-thinking.png")
        go()
        wait(lambda: s.body.finger_on_screen() and s.frame().game.aim is not None, what="Darwin's finger pulling")
        go = frozen(station)
        wait_renders(page)
        shot(page, "darwin-drag.png")
        go()
        wait(lambda: s.learner.library.count("trial") == 1, what="his trial")
        page.get_by_role("tab", name="Learner").click()
        page.wait_for_function("() => [...document.querySelectorAll('img')].filter(i => i.naturalWidth > 100).length >= 3")
        shot(page, "learner-tab.png")
    finally:
        context.close()


def test_the_tablet_page_on_a_phone_with_touch(browser, station):
    context = browser.new_context(viewport=PHONE, has_touch=True, is_mobile=True, device_scale_factor=2)
    context.set_default_timeout(120_000)
    page = context.new_page()
    try:
        page.goto(station.tablet_url)
        page.wait_for_function("() => Number(document.body.dataset.seq) > 0", timeout=60_000)
        assert page.locator("#turn").inner_text() == "Your turn"
        d = page.evaluate("() => document.body.dataset")
        gx, gy, scale = float(d["gameX"]), float(d["gameY"]), float(d["gameScale"])
        assert abs(scale * 1024 - PHONE["width"]) < 1, "the game fills the phone's width"
        bird = np.array(station.session.tablet.screen.bird_px())
        points = [(gx + x * scale, gy + y * scale) for x, y in
                  (bird + np.array([-70.0, 55.0]) * i / 6 for i in range(7))]
        cdp = context.new_cdp_session(page)
        cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [{"x": points[0][0], "y": points[0][1]}]})
        for x, y in points[1:]:
            cdp.send("Input.dispatchTouchEvent", {"type": "touchMove", "touchPoints": [{"x": x, "y": y}]})
        page.wait_for_function("() => document.body.dataset.aim === '1'", timeout=60_000)
        shot(page, "tablet-phone.png")
        cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
        wait(lambda: station.session.tablet.game.attempt == 1, what="the bird fired by the touch")
        (case,) = wait_cases(station)
        assert 'source="teacher"' in case.solution_xml
        page.wait_for_function("() => document.getElementById('turn').innerText !== 'Your turn'", timeout=60_000)
    finally:
        context.close()


def wait_cases(ws, n=1):
    wait(lambda: ws.session.learner.library.count("demonstration") == n, what=f"{n} case(s)")
    return ws.session.learner.library.cases("demonstration")


def tablet_view(page, ws):
    page.get_by_role("button", name="Tablet view").click()
    want, _, _ = ws.tablet_view(client_of(ws))
    wait(lambda: np.allclose(client_of(ws).camera.position, want, atol=1e-3),
         what=f"the browser's tablet view at {want}, camera at {client_of(ws).camera.position}")
    page.wait_for_function("() => !document.querySelector('iframe[title=\"The tablet\"]')?.offsetParent",
                           timeout=60_000)


def drag_path(page, ws, pull=(-85.0, 40.0), steps=5):
    pose = ws.scene.pose
    bird = np.array(ws.session.tablet.screen.bird_px())
    return [page_point(page, ws, tablet_space.px_to_world(pose, bird + np.array(pull) * i / steps))
            for i in range(steps + 1)]


def test_a_mouse_drag_on_the_3d_tablet_fires_a_shot(browser, station):
    context, page = open_page(browser, station)
    try:
        tablet_view(page, station)
        path = drag_path(page, station)
        page.mouse.move(*path[0])
        page.mouse.down()
        for point in path[1:]:
            page.mouse.move(*point)
        page.mouse.up()
        wait(lambda: station.session.tablet.game.attempt == 1, what="the bird fired by the mouse drag")
        wait_cases(station)
        wait_renders(page)
        shot(page, "tablet-view.png")
    finally:
        context.close()


def test_a_touch_drag_on_the_3d_tablet_fires_a_shot(browser, station):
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
        page.wait_for_function("() => document.body.innerText.includes('cases re-encoded')", timeout=60_000)
        editor.fill("<taskSpec>")
        page.get_by_role("button", name="Apply").click()
        page.wait_for_function("() => document.body.innerText.includes('The spec has errors')", timeout=60_000)
        shot(page, "spec-error.png")
        assert "birdsLeft" not in [f.name for f in station.session.learner.spec.problem]
    finally:
        context.close()


def test_on_the_network_the_token_url_opens_the_page_and_the_bare_url_does_not(browser, tmp_path):
    ws = Workstation(host="0.0.0.0", port=0, library_path=tmp_path / "library.sqlite",
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    try:
        context = browser.new_context(viewport=DESK)
        refused = context.new_page().goto(ws.url)
        assert refused.status == 403 and "token" in refused.text()
        refused = context.new_page().goto(ws.tablet_url)
        assert refused.status == 403 and "token" in refused.text(), "the tablet page asks for it too"
        context.close()
        assert not ws.server.get_clients()
        context, page = open_page(browser, ws, url=ws.token_url)   # the page connects with the cookie
        assert ws.access.token not in page.url, "the token leaves the address bar"
        assert ws.access.token not in page.content()
        game_frame(page, ws)                      # the game window's page: the same cookie lets it in
        page.get_by_role("button", name="Darwin, your turn").wait_for(timeout=30_000)   # the panel is there
        assert len(ws.server.get_clients()) == 1
        shot(page, "token-url.png")
        context.close()
    finally:
        ws.stop()
