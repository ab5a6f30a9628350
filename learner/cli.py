"""The `teachpad` subcommands of learner/."""
from __future__ import annotations


def register(sub) -> None:
    """Add this package's subcommands to the `teachpad` parser."""
