"""Who may use the workstation's page: same-origin browsers only, and off loopback only those holding
the per-start token (as Jupyter does).

Every HTTP request and every websocket handshake to the viser server passes `Access.check` first:

- A websocket whose `Origin` is not the page's own (`http://` + the request's `Host`) is refused with
  403 before any message: another site open in the teacher's browser cannot drive the workstation.
  A client without `Origin` (not a browser: a script on a machine that may connect anyway) is let
  through to the token check.
- On a loopback-only server, the `Host` must name loopback (127.0.0.1, ::1, localhost): a page of
  `evil.example` re-bound by DNS to 127.0.0.1 would be same-origin with itself, never with us.
- With a token, every request needs it, loopback peers included: `/?token=T` answers with a cookie
  (HttpOnly, SameSite=Strict, named after the port) and a redirect to the same page without the token,
  so it leaves the address bar; every later request and the websocket carry the cookie. The token is
  printed in the terminal only; nothing of it is sent to any page.

viser 1.1.1 builds its server with `websockets.asyncio.server.serve(..., process_request=...)`; the
check is put in front of viser's own `process_request` by wrapping that function while the server is
constructed (`guarded_server`), so viser itself is not changed. If viser did not start its server
through it, the construction fails instead of serving an unguarded page. viser's share tunnel (a public
URL to this machine, asked for by any page's share button) is switched off.
"""
from __future__ import annotations

import hmac
import http
import ipaddress
import secrets
import threading
from contextlib import contextmanager
from dataclasses import dataclass, field
from urllib.parse import parse_qsl, urlencode, urlsplit

from websockets.datastructures import Headers
from websockets.http11 import Request, Response

TOKEN_PARAM = "token"
TOKEN_BYTES = 24            # secrets.token_urlsafe(24): 32 characters, 192 bits
LOOPBACK_NAMES = ("localhost",)
REFUSED_TEXT = ("teachpad: this workstation needs its token. Open the URL with ?token=... printed in the "
                "terminal where it was started.\n")
_PATCH_LOCK = threading.Lock()   # one guarded construction at a time: the wrapper is process-wide


def is_loopback(host: str) -> bool:
    """Whether `host` (an address or name, without port) is this machine's loopback only."""
    host = host.strip("[]").lower()
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def new_token() -> str:
    return secrets.token_urlsafe(TOKEN_BYTES)


def host_name(host_header: str) -> str:
    """The host part of a `Host` header value (`[::1]:8080` -> `::1`)."""
    return urlsplit(f"//{host_header}").hostname or ""


@dataclass
class Access:
    """The check every request passes. `token`: None means no token is asked for; `loopback_only`:
    the server listens on loopback only, so the `Host` must name loopback."""
    token: str | None
    loopback_only: bool
    port: int = 0                        # known once the server is up; names the cookie
    refused: int = 0                     # requests refused so far
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def cookie_name(self) -> str:
        return f"teachpad-token-{self.port}"   # cookies ignore ports: two workstations on one host

    def check(self, request: Request) -> Response | None:
        """None lets the request through to viser; otherwise the response that refuses (or the
        redirect that trades the token in the URL for the cookie)."""
        host = request.headers.get("Host", "")
        if self.loopback_only and not is_loopback(host_name(host)):
            return self._refuse(f"teachpad: Host {host!r} is not this machine's loopback.\n")
        websocket = request.headers.get("Upgrade", "").lower() == "websocket"
        origin = request.headers.get("Origin")
        if websocket and origin is not None and not same_origin(origin, host):
            return self._refuse(f"teachpad: websocket from another site ({origin}) refused.\n")
        if self.token is None or self._holds(self._cookie(request)):
            return None
        url = urlsplit(request.path)
        query = parse_qsl(url.query, keep_blank_values=True)
        given = [v for k, v in query if k == TOKEN_PARAM]
        if not websocket and given and self._holds(given[-1]):
            rest = urlencode([(k, v) for k, v in query if k != TOKEN_PARAM])
            return self._trade_for_cookie((url.path or "/") + (f"?{rest}" if rest else ""))
        return self._refuse(REFUSED_TEXT)

    def _holds(self, value: str | None) -> bool:
        return value is not None and hmac.compare_digest(value.encode(), self.token.encode())

    def _cookie(self, request: Request) -> str | None:
        """Our cookie's value; read pair by pair, since other pages of this host may have set cookies
        that `http.cookies` would refuse as a whole."""
        for header in request.headers.get_all("Cookie"):
            for pair in header.split(";"):
                name, eq, value = pair.strip().partition("=")
                if eq and name == self.cookie_name:
                    return value
        return None

    def _trade_for_cookie(self, location: str) -> Response:
        headers = Headers([("Location", location), ("Content-Length", "0"), ("Cache-Control", "no-store"),
                           ("Set-Cookie", f"{self.cookie_name}={self.token}; Path=/; HttpOnly; SameSite=Strict")])
        return Response(http.HTTPStatus.SEE_OTHER.value, "See Other", headers, b"")

    def _refuse(self, text: str) -> Response:
        with self._lock:
            self.refused += 1
        body = text.encode()
        headers = Headers([("Content-Type", "text/plain; charset=utf-8"), ("Content-Length", str(len(body))),
                           ("Connection", "close")])
        return Response(http.HTTPStatus.FORBIDDEN.value, "Forbidden", headers, body)


def same_origin(origin: str, host_header: str) -> bool:
    """Whether a websocket's `Origin` is the page served at `Host` (scheme http or https)."""
    o = urlsplit(origin.strip())
    return o.scheme in ("http", "https") and bool(o.netloc) and o.netloc.lower() == host_header.strip().lower()


def url_with_token(url: str, token: str | None) -> str:
    return url if token is None else f"{url.rstrip('/')}/?{urlencode({TOKEN_PARAM: token})}"


@contextmanager
def _serve_guarded(access: Access, used: list):
    """While active, `websockets.asyncio.server.serve` puts `access.check` in front of the caller's
    `process_request`."""
    import websockets.asyncio.server as wss

    original = wss.serve

    def serve(handler, *args, process_request=None, **kwargs):
        def guarded(connection, request):
            refused = access.check(request)
            if refused is not None:
                return refused
            return process_request(connection, request) if process_request is not None else None

        used.append(True)
        return original(handler, *args, process_request=guarded, **kwargs)

    with _PATCH_LOCK:
        wss.serve = serve
        try:
            yield
        finally:
            wss.serve = original


def guarded_server(access: Access, host: str, port: int):
    """A `viser.ViserServer` on host:port whose every request passes `access.check`."""
    import viser

    used: list = []
    with _serve_guarded(access, used):
        server = viser.ViserServer(host=host, port=port, verbose=False)
    if not used:  # a viser that starts its server another way would serve an unguarded page
        server.stop()
        raise RuntimeError("viser did not start its server through websockets.asyncio.server.serve; "
                           "the access check cannot be installed")
    import viser._messages as vm

    for request in (vm.ShareUrlRequest, vm.ShareUrlDisconnect):   # no page may open us to the internet
        server._websock_server.unregister_handler(request)
    access.port = server.get_port()
    return server
