"""The tablet as a device: it owns the game, the screen, the packet counter and the sampling rate, reads
drags (from a teacher's finger or the robot's) as launches, and emits the protocol's packets. The app and
the simulated teachers drive this, never the game directly, so every shot leaves the same packet trail.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from web_tablet import packets
from web_tablet.ballistics import first_contact
from web_tablet.game import Game, ShotOutcome
from web_tablet.level import Level
from web_tablet.screen import Refusal, Screen

DEFAULT_SAMPLE_HZ = 10.0


@dataclass
class TouchResult:
    packet: str
    seq: int
    accepted: bool
    angle: float | None = None
    power: float | None = None
    reason: str | None = None


class Tablet:
    def __init__(self, level: Level, level_index: int = 0, seed: int = 0, sample_hz: float = DEFAULT_SAMPLE_HZ):
        if not (math.isfinite(sample_hz) and sample_hz > 0):
            raise ValueError(f"sample_hz {sample_hz!r} must be a positive number")
        self.sample_hz = float(sample_hz)
        self.seq = 0
        self.seed = seed
        self.load(level, level_index)

    def load(self, level: Level, level_index: int = 0) -> None:
        """Start `level` from the beginning (the packet counter carries on)."""
        self.level = level
        self.level_index = level_index
        self.game = Game(level, seed=self.seed)
        self.screen = Screen.from_level(level)
        self.pending_touch: int | None = None   # seq of the touch whose shot is in the air
        self.last_outcome: ShotOutcome | None = None
        self._next_sample = self.game.time

    def restart(self) -> None:
        self.load(self.level, self.level_index)

    def _next_seq(self) -> int:
        s = self.seq
        self.seq += 1
        return s

    # --- packets -------------------------------------------------------------------------------

    def state_packet(self) -> str:
        """A state packet now (on request)."""
        return packets.state_packet(self.game, self._next_seq(), self.level_index)

    def _refusal(self) -> str | None:
        if self.game.phase == "flying":
            return "bird-flying"
        if self.game.phase in ("won", "lost"):
            return "level-over"
        return None

    def touch(self, start_px, end_px, t_start: float = 0.0, t_end: float = 0.5, source: str = "teacher",
              tap_at: float | None = None, run: bool = False) -> tuple[TouchResult, str | None]:
        """A finished drag. Accepted drags fire the bird: with `run` the shot is simulated to rest at once
        (headless; `tap_at` seconds after launch the bird's power is used) and its shot-result packet is
        returned too; otherwise `step()` plays it in time and `tap()` uses the power."""
        for name, v in (("start x", start_px[0]), ("start y", start_px[1]), ("end x", end_px[0]),
                        ("end y", end_px[1]), ("t_start", t_start), ("t_end", t_end)):
            if not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise ValueError(f"touch {name} {v!r} is not a finite number")
        if source not in packets.SOURCES:
            raise ValueError(f"touch source {source!r} is not one of {', '.join(packets.SOURCES)}")
        reason = self._refusal()
        reading = None
        if reason is None:
            reading = self.screen.launch_for_drag(start_px, end_px)
            if isinstance(reading, Refusal):
                reason, reading = str(reading), None
        seq = self._next_seq()
        aim = None if reading is None else first_contact(self.game, *reading)
        text = packets.touch_packet(seq, self.game.time, source, self.level.name, self.game.attempt,
                                    (start_px[0], start_px[1], t_start), (end_px[0], end_px[1], t_end),
                                    reading, reason, aim)
        result = TouchResult(text, seq, reading is not None, *(reading or (None, None)), reason=reason)
        if reading is None:
            return result, None
        self.pending_touch = seq
        if run:
            outcome = self.game.launch(reading[0], reading[1], tap_at=tap_at)
            return result, self._shot_result(outcome)
        self.game.fire(reading[0], reading[1])
        return result, None

    def _shot_result(self, outcome: ShotOutcome) -> str:
        self.last_outcome = outcome
        touch_seq, self.pending_touch = self.pending_touch, None
        return packets.shot_result_packet(self._next_seq(), self.game.time, self.level.name, touch_seq, outcome)

    def tap(self) -> bool:
        return self.game.tap()

    def step(self, seconds: float) -> list[str]:
        """Advance the game in real time; returns the packets due: state packets at the sampling rate and
        a shot-result packet when the shot resolves."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"step seconds {seconds!r} must be a finite number >= 0")
        out: list[str] = []
        remaining = seconds
        while self.game.phase not in ("won", "lost"):
            due = max(self._next_sample - self.game.time, 0.0)
            if due > remaining + 1e-9:
                out += [self._shot_result(o) for o in self.game.step(remaining)]
                break
            out += [self._shot_result(o) for o in self.game.step(due)]
            remaining = max(remaining - due, 0.0)
            out.append(self.state_packet())
            self._next_sample += 1.0 / self.sample_hz
        return out
