"""`teachpad level ...` and `teachpad shoot ...`."""
from __future__ import annotations


def register(sub) -> None:
    """Add the tablet's subcommands to the `teachpad` parser."""
