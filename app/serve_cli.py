"""`teachpad serve` (and `teachpad` alone): the command-line side of the workstation. The server and
everything it joins are imported only when the command runs, so the rest of the CLI stays light."""
from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_LIBRARY = Path("logs") / "library.sqlite"
DEFAULT_LOGS = Path("logs")


def register(sub) -> None:
    """Add `teachpad serve`."""
    p = sub.add_parser("serve", help="start the teaching workstation in the browser (the default command)")
    add_arguments(p)
    p.set_defaults(func=serve)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=DEFAULT_HOST, help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="HTTP/websocket port (default 8080)")
    p.add_argument("--tablet-port", type=int, metavar="PORT",
                   help="the tablet device page's port (default: --port + 1; 0 picks a free one)")
    p.add_argument("--levels", nargs="*", default=[], metavar="PATH",
                   help="Science Birds level files or folders, after the bundled levels")
    p.add_argument("--spec", type=Path, help="feature spec XML (default: the bundled slingshot spec)")
    p.add_argument("--library", type=Path, default=DEFAULT_LIBRARY, help="case library SQLite file")
    p.add_argument("--strategy", choices=("adaptive", "knn", "random"), help="retrieval strategy")
    p.add_argument("-k", type=int, help="cases retrieved")
    p.add_argument("--udp", type=int, metavar="PORT", help="also exchange packets as UDP datagrams on PORT")
    p.add_argument("--udp-peer", metavar="HOST:PORT", help="where UDP packets go (default 127.0.0.1:PORT+1)")
    p.add_argument("--logs", type=Path, default=DEFAULT_LOGS, help="where session recordings go (default logs/)")
    p.add_argument("--no-record", action="store_true", help="do not record the session")


def serve(args) -> int:
    from app.server import Workstation, level_paths
    from app.udp import parse_address

    try:
        levels = level_paths(args.levels)
        peer = parse_address(args.udp_peer) if args.udp_peer else None
        if args.spec is not None and not args.spec.is_file():
            raise ValueError(f"--spec {args.spec}: no such file")
        if args.k is not None and args.k < 1:
            raise ValueError(f"-k {args.k}: must be at least 1")
        tablet_port = args.tablet_port if args.tablet_port is not None else (args.port + 1 if args.port else 0)
        ws = Workstation(args.host, args.port, levels, args.spec, args.library, args.strategy, args.k,
                         args.udp, peer, logs_dir=None if args.no_record else args.logs, tablet_port=tablet_port)
    except (ValueError, OSError) as e:  # bad arguments, an unreadable file, a port in use
        print(f"teachpad serve: {e}")
        return 2
    ws.start()
    if ws.recorder is not None:  # SIGTERM finishes the recording; Ctrl-C goes through ws.stop()
        from app.recorder import install_shutdown

        install_shutdown(ws.recorder, signals=(signal.SIGTERM,))
        print(f"teachpad: recording to {ws.recorder.path}", flush=True)
    print(f"teachpad: the workstation is at {ws.url}, the tablet page at {ws.tablet_url}  (Ctrl-C to stop)",
          flush=True)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        ws.stop()
    return 0
