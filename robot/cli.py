"""The `teachpad` subcommands of robot/."""
from __future__ import annotations


def register(sub) -> None:
    """Add this package's subcommands to the `teachpad` parser."""
