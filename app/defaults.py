"""The workstation's defaults: where it listens, where it keeps the case library and the recordings, and
which feature spec it starts with. The command line (`app.serve_cli`), the server (`app.server`), the
tablet page and the UDP link all read them here, so a default is changed in one place and the command
line needs nothing of the server to show it. How a session teaches (turns, asking for help) is
`app.session.Settings`."""
from __future__ import annotations

from pathlib import Path

DEFAULT_HOST = "127.0.0.1"  # loopback unless asked for the network
DEFAULT_PORT = 8080
DEFAULT_LIBRARY = Path("logs") / "library.sqlite"
DEFAULT_LOGS = Path("logs")  # where session recordings go
MIN_TOKEN_CHARS = 8  # a token given on the command line is at least this long


def default_spec_path() -> Path:
    """The bundled slingshot feature spec (the tablet package ships it)."""
    from web_tablet import DEFAULT_SPEC_PATH

    return DEFAULT_SPEC_PATH
