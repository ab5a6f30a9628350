"""Tests that run a child process: a deadline that kills a child which stops talking, so a hang fails
the test with a message instead of blocking the suite; and Ctrl-C as a terminal delivers it."""
from __future__ import annotations

import signal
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


def ctrl_c_as_in_a_terminal() -> None:
    """A child's `preexec_fn`: SIGINT back to its default, as in a shell's foreground job. A runner that
    starts the suite in the background hands its children SIGINT ignored, and a Python child then
    (rightly) ignores Ctrl-C too; the tests that press Ctrl-C mean the terminal's."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
