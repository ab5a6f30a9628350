"""Demonstrations whose shot was still in flight when the workstation stopped.

A teacher's case is committed when the drag is released; its outcome comes when the shot resolves,
seconds later. A kill (or a stop) in between leaves the case without an outcome. At the next start
`settle()` gives each such case its outcome by replaying its play: the level from the start, then every
shot of that play, in order, from the packets the library stored (the physics is deterministic, and the
touch packet says the game time it fired at). The replay is checked as it goes: every stored state packet
must come out exactly as stored, and every earlier shot must gain what the library says it gained.
When the play cannot be rebuilt so (a shot missing from the library, a bird's power used in flight,
a level file no longer given) the case keeps no outcome and is reported "no outcome (interrupted)".
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from learner.library import Case
from web_tablet import catalog
from web_tablet.game import Game
from web_tablet.level import LevelError, load_level
from web_tablet.packets import (PacketError, parse_state_packet, parse_touch_packet, shot_result_packet,
                                state_packet)

INTERRUPTED = "no outcome (interrupted)"


@dataclass(frozen=True)
class Settled:
    case_id: int
    result_xml: str | None  # the replayed shot's result packet; None: it could not be replayed
    why: str                # how it was settled, or why not

    def describe(self) -> str:
        head = f"case {self.case_id} was in flight when the workstation stopped"
        if self.result_xml is None:
            return f"{head}: {INTERRUPTED}: {self.why}"
        return f"{head}: {self.why}"


class _NotReplayable(Exception):
    pass


def in_flight(cases: list[Case], session: str) -> list[Case]:
    """The demonstrations of earlier sessions that never got an outcome."""
    return [c for c in cases if c.kind == "demonstration" and c.outcome is None and c.provenance.session != session]


def settle(learner, levels: list[Path], session: str) -> list[Settled]:
    """Give every demonstration left in flight by an earlier session its replayed outcome (revised in
    the library through `learner`); say for each what was done."""
    cases = learner.library.cases(kind=None)
    out = []
    for case in in_flight(cases, session):
        try:
            result, why = replay_shot(case, cases, levels)
            learner.revise(case.id, result)
        except _NotReplayable as e:
            out.append(Settled(case.id, None, str(e)))
            continue
        except (ValueError, LevelError) as e:  # an outcome the spec cannot read, a level gone bad
            out.append(Settled(case.id, None, f"its outcome could not be stored ({e})"))
            continue
        out.append(Settled(case.id, result, why))
    return out


def replay_shot(case: Case, cases: list[Case], levels: list[Path]) -> tuple[str, str]:
    """(the shot-result packet of `case`'s shot, a description), replayed from its level's start."""
    touch, state = _packets(case)
    play = _play(case, touch, cases)
    path = _level_file(touch.level, state.level_index, levels)
    game = Game(load_level(path))  # seed 0, as the workstation's tablet
    outcome = None
    for shot in play:
        shot_touch, shot_state = _packets(shot)
        _advance_to(game, shot_state.time)
        if state_packet(game, shot_state.seq, shot_state.level_index) != shot.problem_xml:
            raise _NotReplayable(f"replaying its play does not give the state case {shot.id} was shown")
        _advance_to(game, shot_touch.time)
        game.fire(shot_touch.angle, shot_touch.power)
        outcome = _resolve(game)
        if shot is not case and shot.outcome is not None and (
                outcome.score_gained, outcome.pigs_killed) != (shot.outcome.score, shot.outcome.killed):
            raise _NotReplayable(f"the shot of case {shot.id} replays to another outcome (a power used in flight?)")
    result = shot_result_packet(touch.seq + 1, game.time, touch.level, touch.seq, outcome)
    return result, (f"its shot replayed from the level's start and {len(play) - 1} earlier shots: "
                    f"score {outcome.score_gained}, {outcome.pigs_killed} pigs killed")


def _packets(case: Case):
    try:
        return parse_touch_packet(case.solution_xml), parse_state_packet(case.problem_xml)
    except PacketError as e:
        raise _NotReplayable(f"case {case.id}'s packets do not parse ({e})") from None


def _play(case: Case, touch, cases: list[Case]) -> list[Case]:
    """The shots of `case`'s play, from the first: the same session and level, attempts 0, 1, ... up to
    it, each the latest before the next."""
    earlier = []
    for c in sorted(cases, key=lambda c: c.id, reverse=True):
        if len(earlier) == touch.attempt:
            break
        if c.id >= case.id or c.provenance.session != case.provenance.session:
            continue
        t = parse_touch_packet(c.solution_xml)
        if t.level == touch.level and t.seq < touch.seq and t.attempt == touch.attempt - 1 - len(earlier):
            earlier.append(c)
    if len(earlier) != touch.attempt:
        raise _NotReplayable(f"the library holds {len(earlier)} of the {touch.attempt} shots before it in its play")
    return [*reversed(earlier), case]


def _level_file(name: str, index: int, levels: list[Path]) -> Path:
    candidates = ([levels[index]] if 0 <= index < len(levels) else []) + list(levels)
    for path in candidates:
        try:
            if load_level(path).name == name:
                return Path(path)
        except LevelError:
            continue
    raise _NotReplayable(f"its level {name!r} is not among the levels given")


def _advance_to(game: Game, t: float) -> None:
    """Step the game, a physics step at a time, to game time `t` (the shots so far have resolved)."""
    while game.time < t - catalog.DT / 2:
        if game.phase != "aiming":
            raise _NotReplayable(f"the game is {game.phase} at {game.time:.2f} s, before the next shot")
        game.step(catalog.DT)


def _resolve(game: Game):
    while True:
        outcomes = game.step(catalog.DT)
        if outcomes:
            return outcomes[0]
