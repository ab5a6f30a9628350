"""When a simulated teacher stops teaching a level: the paper's participants stopped "when Darwin
clears each level several times" or "when Darwin stopped improving" (section VI-C)."""
from __future__ import annotations

from dataclasses import dataclass

CLEARED_WINDOW = 3  # look at Darwin's last 3 attempts ...
CLEARED_NEEDED = 2  # ... and stop when he cleared the level in 2 of them
PLATEAU_WINDOW = 4  # stop when none of his last 4 attempts beat his best score before them
ROUND_CAP = 8  # and never teach one level for more than this many rounds


@dataclass(frozen=True)
class Attempt:
    """One of Darwin's attempts at a whole level, as the teacher sees it."""
    score: int
    won: bool


def stop_reason(attempts: list[Attempt], cap: int = ROUND_CAP) -> str | None:
    """Why the teacher stops after these attempts (oldest first): "cleared", "plateau", "cap", or None
    to keep teaching."""
    recent = attempts[-CLEARED_WINDOW:]
    if sum(a.won for a in recent) >= CLEARED_NEEDED:
        return "cleared"
    if len(attempts) > PLATEAU_WINDOW:
        best_before = max(a.score for a in attempts[:-PLATEAU_WINDOW])
        if max(a.score for a in attempts[-PLATEAU_WINDOW:]) <= best_before:
            return "plateau"
    if len(attempts) >= cap:
        return "cap"
    return None
