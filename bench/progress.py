"""A text progress bar for long bench runs, drawn on stderr so `--json` output stays clean."""
from __future__ import annotations

import sys
import time


class ProgressBar:
    """`bar.advance(label)` after each finished unit of work; `bar.close()` at the end."""

    def __init__(self, total: int, title: str, stream=None, width: int = 30):
        self.total = max(1, total)
        self.title = title
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.done = 0
        self.t0 = time.perf_counter()
        self._draw("")

    def advance(self, label: str = "") -> None:
        self.done += 1
        self._draw(label)

    def _draw(self, label: str) -> None:
        frac = min(1.0, self.done / self.total)
        filled = int(round(frac * self.width))
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
        eta_text = f"eta {eta:5.0f}s" if self.done else "eta    ?s"
        line = (f"\r{self.title} [{'#' * filled}{'.' * (self.width - filled)}] "
                f"{self.done}/{self.total} {elapsed:5.0f}s {eta_text} {label[:40]:<40}")
        self.stream.write(line)
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")
        self.stream.flush()
