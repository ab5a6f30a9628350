"""The teaching protocol run by one bench job: seeded determinism, paired demonstrations across
strategies, counting what Darwin asks for, and a constructed task where one feature decides the shot."""
from pathlib import Path

import numpy as np
import pytest

from bench.protocol import TEACHER_ROUNDS, query_shots, run_job
from bench.results import Job
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths

DIRECT = str(bundled_level_paths()[0])
TINY = dict(teacher="skilled", levels=(DIRECT,), ks=(1, 4), queries_per_level=2, round_cap=2)


def teaching(result):
    return [s for s in result.shots if s["phase"] in ("teach", "help")]


def test_same_job_same_result_other_seed_other_shots():
    TEACHER_ROUNDS.clear()
    a = run_job(Job(strategy="adaptive", seed=3, **TINY))
    TEACHER_ROUNDS.clear()  # the teacher plays its rounds again instead of replaying them
    b = run_job(Job(strategy="adaptive", seed=3, **TINY))
    assert a.shots == b.shots and a.queries == b.queries and a.weights == b.weights
    c = run_job(Job(strategy="adaptive", seed=4, **TINY))
    assert [s["angle"] for s in teaching(c)] != [s["angle"] for s in teaching(a)]


def test_strategies_see_the_same_first_demonstrations():
    a = run_job(Job(strategy="adaptive", seed=1, **TINY))
    r = run_job(Job(strategy="random", seed=1, **TINY))
    first = lambda res: [(s["angle"], s["power"]) for s in teaching(res) if s["round"] == 0]
    assert first(a) == first(r) and first(a)


def test_counts_and_stopping_are_consistent():
    res = run_job(Job(strategy="knn", seed=0, **TINY))
    name = load_level(DIRECT).name
    assert res.demonstrations[name] == len(teaching(res))
    assert res.stops[name] in ("cleared", "plateau", "cap")
    assert 1 <= len(res.attempts) <= TINY["round_cap"]
    darwin = [s for s in res.shots if s["phase"] == "darwin"]
    assert darwin and all(s["source"] == "robot" for s in darwin)
    assert len(res.queries) == 2 * 2 * len(query_shots(load_level(DIRECT), 0, 2))


def test_darwin_who_always_asks_gets_a_demonstration_per_shot():
    res = run_job(Job(strategy="ask", seed=0, params={"ask_threshold": -1.0}, **TINY))
    darwin = [s for s in res.shots if s["phase"] == "darwin"]
    helps = [s for s in res.shots if s["phase"] == "help"]
    assert all(s["asked"] for s in darwin) and len(helps) == len(darwin)
    first_round = [s for s in res.shots if s["phase"] == "teach"]
    assert all(s["round"] == 0 for s in first_round)  # after round 0 the teacher only answers
    assert res.total_demonstrations == len(first_round) + len(helps)


ONE_PIG = """<?xml version="1.0" encoding="utf-8"?>
<Level width="2">
  <Camera x="0" y="0" minWidth="20" maxWidth="25" />
  <Birds>{birds}</Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Pig type="BasicSmall" material="" x="{x}" y="-3.265" rotation="0" />
  </GameObjects>
</Level>
"""


@pytest.fixture(scope="module")
def one_feature_levels(tmp_path_factory):
    """Variants of one level that differ only in where its pig stands (which decides the shot) and,
    as a distractor, in how many birds it has. They share one name, so the level feature cannot tell
    them apart."""
    root = tmp_path_factory.mktemp("onepig")
    rng = np.random.default_rng(3)
    paths = []
    for i, x in enumerate([-3, 0, 2.5, 5, 7.5, 1.2]):
        (root / f"v{i}").mkdir()
        p = root / f"v{i}" / "onepig.xml"
        p.write_text(ONE_PIG.format(x=x, birds='<Bird type="BirdRed" />' * int(rng.integers(2, 6))))
        paths.append(str(p))
    return tuple(paths)


def test_where_one_feature_decides_adaptive_beats_random(one_feature_levels):
    job = dict(teacher="skilled", seed=0, levels=one_feature_levels, ks=(1,), reuses=("weighted-mean",),
               queries_per_level=1, round_cap=2)
    score = {s: np.mean([q["log_score"] for q in run_job(Job(strategy=s, **job)).queries])
             for s in ("adaptive", "random")}
    assert score["adaptive"] > score["random"] + 0.5
    relief = run_job(Job(strategy="rrelieff", **job)).weights
    assert max(relief, key=relief.get) == "pigs"
