"""Giving the memory browsers used back to the operating system once they leave.

Each browser costs the server its own send path (viser serialises, compresses and sends every frame
per browser) and so a churn of short-lived buffers. Python frees them, but glibc keeps the freed pages
in its heaps, so a workstation that served a classroom stayed ~20 MB larger after everyone left
(`teachpad bench speed --only classroom`; memray found almost none of it still allocated). A short
while after a browser disconnects, `malloc_trim` hands the free pages back (about a millisecond). No
`gc.collect()`: a full collection of the workstation's heap takes over half a second of the frame
loop's interpreter lock, and the cyclic collector runs on its own anyway.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import threading

RELEASE_DELAY = 2.0   # seconds after the last disconnect: a class leaving at once costs one trim


def _malloc_trim():
    """glibc's malloc_trim, or None where the C library has none (macOS, musl)."""
    name = ctypes.util.find_library("c")
    try:
        return getattr(ctypes.CDLL(name), "malloc_trim", None) if name else None
    except OSError:
        return None


_TRIM = _malloc_trim()


def release() -> bool:
    """Return the C heap's free pages to the operating system; False where that cannot be done."""
    if _TRIM is None:
        return False
    _TRIM(0)
    return True


class Releaser:
    """`soon()` after each disconnect: one `release()` RELEASE_DELAY seconds after the last call."""

    def __init__(self, delay: float | None = None, release_fn=None):
        self.delay = RELEASE_DELAY if delay is None else delay
        self._release = release_fn
        self._timer: threading.Timer | None = None
        self._lock = threading.Lock()

    def _fire(self) -> None:
        (self._release or release)()

    def soon(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = threading.Timer(self.delay, self._fire)
            self._timer.daemon = True
            self._timer.start()

    def close(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
