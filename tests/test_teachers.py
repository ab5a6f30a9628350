"""The simulated teachers: seeded, in-head simulation leaves the game untouched, and the oracle plays at
least as well as the skilled teacher, who plays better than the novice."""
import numpy as np
import pytest

from bench.teachers import Novice, Oracle, Skilled, make_teacher
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.packets import state_packet


@pytest.fixture(scope="module")
def levels():
    return {p.stem: load_level(p) for p in bundled_level_paths()}


def first_shot_score(teacher, level, seed):
    game = Game(level)
    shot = teacher.choose(game, np.random.default_rng(seed))
    return game.launch(shot.angle, shot.power).score_gained


def test_oracle_at_least_skilled_at_least_novice(levels):
    chosen = [levels["01-direct"], levels["02-tower"]]
    mean = {t.name: np.mean([first_shot_score(t, lv, s) for lv in chosen for s in range(3)])
            for t in (Novice(), Skilled())}
    mean["oracle"] = np.mean([first_shot_score(Oracle(), lv, 0) for lv in chosen])
    assert mean["oracle"] >= mean["skilled"] > mean["novice"]


def test_same_seed_same_shot_and_imagining_changes_nothing(levels):
    level = levels["02-tower"]
    game = Game(level)
    before = state_packet(game, 0)
    a = Skilled().choose(game, np.random.default_rng(5))
    assert state_packet(game, 0) == before  # the candidates were simulated and undone
    # imagining and snapshotting leave the future alone: the same shot scores the same as on a
    # game that was snapshotted once and on one that was never copied
    copied = Game(level)
    copied.snapshot()
    assert game.launch(a.angle, a.power) == copied.launch(a.angle, a.power) == Game(level).launch(a.angle, a.power)
    assert Skilled().choose(Game(level), np.random.default_rng(5)) == a
    assert Skilled().choose(Game(level), np.random.default_rng(6)) != a
    n1 = [Novice().choose(Game(level), np.random.default_rng(s)) for s in range(4)]
    assert n1 == [Novice().choose(Game(level), np.random.default_rng(s)) for s in range(4)]


def test_unknown_teacher_is_refused():
    with pytest.raises(ValueError, match="unknown teacher 'guru'"):
        make_teacher("guru")
