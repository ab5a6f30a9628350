"""Snapshots change nothing: a fresh game, a snapshotted one and a restored one share one future."""
from __future__ import annotations

import pytest

from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths

LEVELS = {p.stem: load_level(p) for p in bundled_level_paths()}
SHOTS = [(10.298, 0.980), (31.0, 0.93), (5.0, 1.0)]


def state(game: Game):
    return (game.score, game.phase, game.time, game.birds_left,
            {t.id: (tuple(t.body.position), t.body.angle, tuple(t.body.velocity), t.hp, t.body.is_sleeping)
             for t in game.things()})


def run_out(game: Game, seconds: float = 25.0) -> list:
    """Real-time play in uneven frames until the shot resolves (or `seconds` pass)."""
    events = []
    for i in range(int(seconds / 0.05)):
        events += game.step(0.031 if i % 2 else 0.069)
        if events:
            break
    return events


@pytest.mark.parametrize("stem", sorted(LEVELS))
@pytest.mark.parametrize("angle, power", SHOTS)
def test_a_shot_does_not_care_whether_a_snapshot_was_taken_or_restored(stem, angle, power):
    level = LEVELS[stem]
    fresh = Game(level)
    snapped = Game(level)
    snap = snapped.snapshot()
    restored = Game(level)
    restored.launch(45.0, 0.5)        # a different history, undone by the restore
    restored.restore(snap)
    outcomes = [g.launch(angle, power) for g in (fresh, snapped, restored)]
    assert outcomes[0] == outcomes[1] == outcomes[2]
    assert state(fresh) == state(snapped) == state(restored)


def test_the_tower_shot_that_once_depended_on_a_snapshot():
    level = LEVELS["02-tower"]
    fresh, snapped = Game(level), Game(level)
    snapped.snapshot()
    assert fresh.launch(10.298, 0.980) == snapped.launch(10.298, 0.980)


@pytest.mark.parametrize("stem", ["02-tower", "04-mixed"])
def test_a_snapshot_taken_in_flight_is_restored_and_continues_exactly(stem):
    level = LEVELS[stem]
    g = Game(level)
    g.fire(12.0, 0.95)
    g.step(0.37)
    snap = g.snapshot()
    at_snap = state(g)
    live = run_out(g)
    assert live and live[0].score_gained > 0          # the shot hit something after the snapshot
    after = state(g)
    g.restore(snap)
    assert state(g) == at_snap and g.phase == "flying"
    assert run_out(g) == live and state(g) == after
    other = Game(level)
    other.restore(snap)
    assert run_out(other) == live and state(other) == after


def test_a_second_snapshot_changes_nothing_in_flight():
    level = LEVELS["02-tower"]
    once, twice = Game(level), Game(level)
    for g in (once, twice):
        g.fire(12.0, 0.95)
        g.step(0.37)
        g.snapshot()
    twice.snapshot()
    assert run_out(once) == run_out(twice) and state(once) == state(twice)
