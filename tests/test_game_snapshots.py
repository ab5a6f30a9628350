"""Snapshots change nothing: a fresh game, a snapshotted one and a restored one share one future,
whether the snapshot is taken while aiming or in flight."""
from __future__ import annotations

import subprocess
import sys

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
    """Real-time play in uneven frames until a shot resolves (or `seconds` pass)."""
    events = []
    for i in range(int(seconds / 0.05)):
        events += game.step(0.031 if i % 2 else 0.069)
        if events:
            break
    return events


def in_flight(stem: str, angle: float = 5.0, power: float = 1.0) -> Game:
    g = Game(LEVELS[stem])
    g.fire(angle, power)
    g.step(0.37)
    return g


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


@pytest.mark.parametrize("stem, angle, power", [("01-direct", 5.0, 1.0), ("02-tower", 12.0, 0.95),
                                                ("03-stone", 10.298, 0.98), ("04-mixed", 5.0, 1.0)])
def test_a_snapshot_taken_in_flight_changes_nothing_and_restores_exactly(stem, angle, power):
    never = in_flight(stem, angle, power)
    g = in_flight(stem, angle, power)
    snap = g.snapshot()
    at_snap = state(g)
    assert at_snap == state(never)
    live = run_out(g)
    assert live and live[0].score_gained > 0          # the shot hit something after the snapshot
    after = state(g)
    assert run_out(never) == live and state(never) == after
    g.restore(snap)
    assert state(g) == at_snap and g.phase == "flying"
    assert run_out(g) == live and state(g) == after
    other = Game(LEVELS[stem])
    other.restore(snap)
    assert run_out(other) == live and state(other) == after


@pytest.mark.parametrize("snap_before_tap", [True, False])
def test_a_power_used_in_the_second_shot_plays_the_same_around_a_snapshot(snap_before_tap):
    def play(snap_at: str | None):
        g = Game(LEVELS["04-mixed"])
        g.launch(20.0, 1.0)                           # red; the yellow one is next
        g.fire(25.0, 0.9)
        g.step(0.3)
        snap = g.snapshot() if snap_at == "before" else None
        assert g.tap()
        g.step(0.1)
        snap = g.snapshot() if snap_at == "after" else snap
        return g, snap, run_out(g), state(g)

    *_, expected_events, expected_state = play(None)
    g, snap, events, end = play("before" if snap_before_tap else "after")
    assert (events, end) == (expected_events, expected_state)
    g.restore(snap)
    if snap_before_tap:
        assert g.tap()
        g.step(0.1)
    assert (run_out(g), state(g)) == (expected_events, expected_state)


CHILD = """
import pickle, sys
from web_tablet.game import Game
from web_tablet.level import load_level
sys.path.insert(0, "tests")
from test_game_snapshots import run_out, state
snap = sys.stdin.buffer.read()
g = Game(load_level(pickle.loads(snap)[0]))
g.restore(snap)
print(repr((run_out(g), state(g))))
"""


def test_a_snapshot_restored_in_another_process_continues_the_same():
    g = in_flight("02-tower")
    snap = g.snapshot()
    expected = repr((run_out(g), state(g)))
    got = subprocess.run([sys.executable, "-c", CHILD], input=snap, capture_output=True, check=True, timeout=60)
    assert got.stdout.decode().strip() == expected
