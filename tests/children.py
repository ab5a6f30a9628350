"""Tests that run a child process: a deadline that kills a child which stops talking, so a hang fails
the test with a message instead of blocking the suite."""
from __future__ import annotations

import threading

CHILD_DEADLINE_S = 180.0  # far beyond what a child needs on a loaded machine; only a hang reaches it


class Deadline:
    """Kill `proc` if it is still running after `seconds`; `check()` fails the test if that happened."""

    def __init__(self, proc, seconds: float = CHILD_DEADLINE_S):
        self.proc, self.seconds, self.expired = proc, seconds, False
        self._timer = threading.Timer(seconds, self._expire)
        self._timer.daemon = True
        self._timer.start()

    def _expire(self) -> None:
        self.expired = True
        self.proc.kill()

    def check(self) -> None:
        self._timer.cancel()
        assert not self.expired, f"the child hung: killed after {self.seconds:.0f} s"
