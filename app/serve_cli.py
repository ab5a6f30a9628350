"""`teachpad serve` (and `teachpad` alone): the command-line side of the workstation. The server and
everything it joins are imported only when the command runs, so the rest of the CLI stays light."""
from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from app.defaults import DEFAULT_HOST, DEFAULT_LIBRARY, DEFAULT_LOGS, DEFAULT_PORT, MIN_TOKEN_CHARS


def register(sub) -> None:
    """Add `teachpad serve`."""
    p = sub.add_parser("serve", help="start the teaching workstation in the browser (the default command)")
    add_arguments(p)
    p.set_defaults(func=serve)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST}); beyond "
                   "loopback every client needs the token printed at start")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"HTTP/websocket port (default {DEFAULT_PORT})")
    p.add_argument("--tablet-port", type=int, metavar="PORT",
                   help="the tablet device page's port (default: --port + 1; 0 picks a free one)")
    p.add_argument("--levels", nargs="*", default=[], metavar="PATH",
                   help="Science Birds level files or folders, after the bundled levels")
    p.add_argument("--spec", type=Path, help="feature spec XML (default: the bundled slingshot spec)")
    p.add_argument("--library", type=Path, default=DEFAULT_LIBRARY, help="case library SQLite file")
    p.add_argument("--strategy", choices=("adaptive", "knn", "random"), help="retrieval strategy")
    p.add_argument("-k", type=int, help="cases retrieved")
    p.add_argument("--udp", type=int, metavar="PORT", help="also exchange packets as UDP datagrams on PORT")
    p.add_argument("--udp-peer", metavar="HOST:PORT", help="where UDP packets go and the only sender heard "
                   "(default 127.0.0.1:PORT+1)")
    p.add_argument("--udp-sign", action="store_true",
                   help="sign every datagram with HMAC-SHA256 of the token and take only signed ones")
    p.add_argument("--logs", type=Path, default=DEFAULT_LOGS, help=f"where session recordings go (default {DEFAULT_LOGS}/)")
    p.add_argument("--no-record", action="store_true", help="do not record the session")
    token = p.add_mutually_exclusive_group()
    token.add_argument("--token", help="the secret every client must hold (default: a new one at each start "
                       "when --host is not loopback, none on loopback)")
    token.add_argument("--no-token", action="store_true",
                       help="ask no token even beyond loopback: anyone who reaches the port may teach")


def serve(args) -> int:
    from app.server import AUTO_TOKEN, Workstation, level_paths
    from app.udp import parse_address

    try:
        levels = level_paths(args.levels)
        peer = parse_address(args.udp_peer) if args.udp_peer else None
        if args.spec is not None and not args.spec.is_file():
            raise ValueError(f"--spec {args.spec}: no such file")
        if args.k is not None and args.k < 1:
            raise ValueError(f"-k {args.k}: must be at least 1")
        if args.token is not None and len(args.token) < MIN_TOKEN_CHARS:
            raise ValueError(f"--token: at least {MIN_TOKEN_CHARS} characters")
        token = None if args.no_token else AUTO_TOKEN if args.token is None else args.token
        tablet_port = args.tablet_port if args.tablet_port is not None else (args.port + 1 if args.port else 0)
        ws = Workstation(args.host, args.port, levels, args.spec, args.library, args.strategy, args.k,
                         args.udp, peer, logs_dir=None if args.no_record else args.logs, token=token,
                         udp_sign=args.udp_sign, tablet_port=tablet_port)
    except (ValueError, OSError) as e:  # bad arguments, an unreadable or damaged file, a port in use
        print(f"teachpad serve: {one_line(e)}")
        return 2
    print(f"teachpad: feature spec: {ws.spec_origin}", flush=True)
    ws.start()
    if ws.recorder is not None:  # SIGTERM finishes the recording; Ctrl-C goes through ws.stop()
        from recording.writer import install_shutdown

        install_shutdown(ws.recorder, signals=(signal.SIGTERM,))
        print(f"teachpad: recording to {ws.recorder.path}", flush=True)
    announce(ws, args.host)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        ws.stop()
    return 0


def one_line(e: Exception) -> str:
    """An error as one line: its first (a spec lists every problem, one a line) and how many more."""
    lines = [line for line in str(e).splitlines() if line.strip()] or [type(e).__name__]
    return lines[0] + (f" (and {len(lines) - 1} more)" if len(lines) > 1 else "")


def announce(ws, host: str) -> None:
    """Print where the workstation is; off loopback also the address on the network, as a QR code a
    tablet's camera can open. Only here, in the terminal, does the token appear."""
    from app.access import is_loopback, url_with_token

    print(f"teachpad: the workstation is at {ws.token_url}  (Ctrl-C to stop)", flush=True)
    print(f"teachpad: the tablet page (the game alone, for a touchscreen) is at {ws.tablet_token_url}", flush=True)
    if is_loopback(host):
        return
    if ws.access.token is None:
        print(f"teachpad: warning: --no-token: anyone who can reach port {ws.port} of this machine can use "
              "the workstation, change its library and write spec files", flush=True)
    network = network_address(host)
    if network is None:
        return
    print(f"teachpad: on the network: {url_with_token(f'http://{network}:{ws.port}', ws.access.token)}", flush=True)
    url = url_with_token(f"http://{network}:{ws.tablet_page.port}/", ws.access.token)
    print(f"teachpad: the tablet page on the network: {url}  (or scan this with the tablet)", flush=True)
    import segno

    segno.make(url, error="l").terminal(compact=True)
    sys.stdout.flush()


def network_address(host: str) -> str | None:
    """The address other machines reach us at: `host` itself, or for a wildcard the one of the
    interface that routes outwards (a UDP socket's connect sends nothing); None if there is none."""
    import socket

    if host not in ("0.0.0.0", "::", ""):
        return f"[{host}]" if ":" in host else host
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))   # TEST-NET-1: never reached, only routed
            return s.getsockname()[0]
        except OSError:
            return None
