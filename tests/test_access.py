"""Who may use the page (app.access): only same-origin websockets; beyond loopback only holders of the
token, loopback peers included. Against a real workstation server, over real HTTP and websockets."""
from __future__ import annotations

import pytest
import websockets.exceptions
from websockets.datastructures import Headers
from websockets.http11 import Request

from app.access import Access, is_loopback, same_origin, url_with_token
from app.server import Workstation
from app.session import Settings
from viser_client import ViserTestClient, http_get, token_cookie

EVIL = "http://evil.example"


def request(path="/", websocket=False, **headers) -> Request:
    h = Headers([(k.replace("_", "-"), v) for k, v in headers.items()])
    if websocket:
        h["Upgrade"] = "websocket"
    return Request(path, h)


@pytest.fixture
def loopback(tmp_path):
    ws = Workstation(port=0, library_path=tmp_path / "library.sqlite",
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    yield ws
    ws.stop()


@pytest.fixture
def lan(tmp_path):
    ws = Workstation(host="0.0.0.0", port=0, library_path=tmp_path / "library.sqlite",
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    yield ws
    ws.stop()


def test_a_cross_site_websocket_is_refused_before_any_message(loopback):
    ws = loopback
    with ViserTestClient(ws.port) as teacher:   # the workstation's own page is there and usable
        teacher.gui_uuid("Clear library")
    for origin in (EVIL, f"http://127.0.0.1:{ws.port + 1}", f"http://localhost:{ws.port}"):
        with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
            ViserTestClient(ws.port, origin=origin)
        assert refused.value.response.status_code == 403, origin
    assert ws.access.refused == 3
    assert not ws.server.get_clients() or len(ws.server.get_clients()) <= 1


def test_a_same_origin_websocket_is_accepted(loopback):
    with ViserTestClient(loopback.port, origin=f"http://127.0.0.1:{loopback.port}") as page:
        assert page.gui_uuid("Clear library")


def test_a_page_rebound_by_dns_to_loopback_is_refused(loopback):
    status, _, body = http_get("127.0.0.1", loopback.port, "/", {"Host": f"evil.example:{loopback.port}"})
    assert status == 403 and b"loopback" in body
    status, _, _ = http_get("127.0.0.1", loopback.port, "/")
    assert status == 200


def test_on_the_network_a_client_without_the_token_is_refused(lan):
    token = lan.access.token
    assert token and len(token) >= 32 and token in lan.token_url and token not in lan.url
    status, _, body = http_get("127.0.0.1", lan.port, "/")
    assert status == 403 and b"token" in body            # loopback peers need it too
    status, _, _ = http_get("127.0.0.1", lan.port, "/?token=" + "x" * len(token))
    assert status == 403
    with pytest.raises(websockets.exceptions.InvalidStatus) as refused:
        ViserTestClient(lan.port)
    assert refused.value.response.status_code == 403
    with pytest.raises(websockets.exceptions.InvalidStatus):   # the token in the websocket URL is not enough
        websockets.sync.client.connect(f"ws://127.0.0.1:{lan.port}/?token={token}", open_timeout=5)


def test_on_the_network_the_token_url_sets_the_cookie_the_websocket_carries(lan):
    token = lan.access.token
    status, headers, _ = http_get("127.0.0.1", lan.port, f"/?token={token}&darkMode=1")
    assert status == 303 and headers["Location"] == "/?darkMode=1"   # the token leaves the address bar
    cookie = headers["Set-Cookie"]
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    status, _, body = http_get("127.0.0.1", lan.port, "/", {"Cookie": cookie.split(";")[0]})
    assert status == 200 and b"<html" in body.lower()
    with ViserTestClient(lan.port, token=token) as page:
        page.gui_uuid("Darwin, your turn")
        page.wait_for(lambda: page.received > 3, what="a few frames")
        shown = repr(page.gui) + repr(page.scene)
    assert token not in shown, "the token must never be sent to a page"
    with pytest.raises(websockets.exceptions.InvalidStatus):   # cookie or not, another site is refused
        ViserTestClient(lan.port, token=token, origin=EVIL)


def test_a_given_token_is_asked_for_on_loopback_too(tmp_path):
    ws = Workstation(port=0, library_path=tmp_path / "lib.sqlite", token="s3cret-s3cret").start()
    try:
        assert http_get("127.0.0.1", ws.port, "/")[0] == 403
        with pytest.raises(PermissionError):
            token_cookie("127.0.0.1", ws.port, "wrong")
        with ViserTestClient(ws.port, token="s3cret-s3cret") as page:
            assert page.gui_uuid("Darwin, your turn")
    finally:
        ws.stop()


def test_no_token_beyond_loopback_only_when_asked_and_still_same_origin(tmp_path):
    ws = Workstation(host="0.0.0.0", port=0, library_path=tmp_path / "lib.sqlite", token=None).start()
    try:
        assert ws.access.token is None and ws.token_url == ws.url
        assert http_get("127.0.0.1", ws.port, "/")[0] == 200
        with pytest.raises(websockets.exceptions.InvalidStatus):
            ViserTestClient(ws.port, origin=EVIL)
    finally:
        ws.stop()


@pytest.mark.parametrize("origin, host, same", [
    ("http://127.0.0.1:8080", "127.0.0.1:8080", True),
    ("https://Tablet.local:8080", "tablet.local:8080", True),
    ("http://127.0.0.1:8081", "127.0.0.1:8080", False),
    ("null", "127.0.0.1:8080", False),
    ("file://", "127.0.0.1:8080", False),
    (EVIL, "127.0.0.1:8080", False),
])
def test_same_origin(origin, host, same):
    assert same_origin(origin, host) is same


def test_check_on_requests():
    a = Access("tok", loopback_only=False, port=8080)
    assert a.check(request("/", Host="10.0.0.2:8080")).status_code == 403
    assert a.check(request("/", Host="10.0.0.2:8080", Cookie="teachpad-token-8080=tok")) is None
    assert a.check(request("/", Host="10.0.0.2:8080", Cookie="teachpad-token-8081=tok")).status_code == 403
    assert a.check(request("/", Host="h:8080", Cookie="garbage;;==; teachpad-token-8080=tok")) is None
    r = a.check(request("/?token=tok", Host="10.0.0.2:8080"))
    assert r.status_code == 303 and r.headers["Location"] == "/"
    assert a.check(request("/?token=tok", websocket=True, Host="10.0.0.2:8080")).status_code == 403
    assert a.check(request("/", websocket=True, Host="10.0.0.2:8080", Origin="http://10.0.0.2:8080",
                           Cookie="teachpad-token-8080=tok")) is None
    open_ = Access(None, loopback_only=True)
    assert open_.check(request("/", Host="[::1]:8080")) is None
    assert open_.check(request("/", Host="localhost:8080")) is None
    assert open_.check(request("/", Host="192.168.1.4:8080")).status_code == 403


def test_loopback_and_token_url():
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost") and is_loopback("127.3.0.1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.5") and not is_loopback("::")
    assert url_with_token("http://h:1", "a b") == "http://h:1/?token=a+b"
    assert url_with_token("http://h:1", None) == "http://h:1"
