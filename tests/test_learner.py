"""The Learner facade: the CBR cycle on XML packets through a real SQLite library."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from learner.core import Learner
from learner.extraction import ExtractionError
from learner.library import CaseLibrary
from learner.outcome import Outcome, OutcomeError
from learner.retrieval import EmptyLibraryError
from learner.spec import SpecError, parse_spec
from learner_specs import SMALL_SPEC, toy_state, toy_touch


def result(score, killed=0, won=False):
    return f'<shotResult scoreGained="{score}" pigsKilled="{killed}" won="{"true" if won else "false"}"/>'


@pytest.fixture
def learner(tmp_path):
    lib = CaseLibrary(tmp_path / "cases.sqlite", "toy")
    yield Learner(SMALL_SPEC, lib, seed=1)
    lib.close()


def test_acquire_then_propose(learner):
    a = learner.acquire(toy_state(10, [(1, 1)]), toy_touch(20.0), {"source": "teacher", "level": "L1"})
    b = learner.acquire(toy_state(90, [(8, 8)]), toy_touch(60.0))
    p = learner.propose(toy_state(12, [(1.2, 1)]), k=1)
    assert p.retrieval.case_ids == (a,) and p.solution == {"angle": 20.0}
    both = learner.propose(toy_state(50, [(4.5, 4.5)]), k=2)
    assert set(both.retrieval.case_ids) == {a, b}
    assert 20.0 < both.solution["angle"] < 60.0 and both.method == "weighted-mean"
    assert learner.library.case(a).provenance.level == "L1"


def test_retrieve_on_an_empty_library(learner):
    with pytest.raises(EmptyLibraryError):
        learner.retrieve(toy_state(1))


def test_trials_revise_and_outcome_packets(learner):
    demo = learner.acquire(toy_state(10, [(1, 1)]), toy_touch(20.0))
    proposal = learner.propose(toy_state(11, [(1, 1)]))
    trial = learner.record_trial(toy_state(11, [(1, 1)]), toy_touch(proposal.solution["angle"]),
                                 result(5000, 1, True), reused=proposal.retrieval.case_ids[0])
    assert learner.library.case(trial).outcome == Outcome(5000, 1, True)
    assert learner.library.case(trial).reused == demo and len(learner.library) == 1
    learner.revise(demo, result(300))
    assert learner.library.case(demo).outcome == Outcome(300, 0, False)
    learner.revise(demo, Outcome(7.0, 2, False))
    assert learner.library.case(demo).outcome.killed == 2
    with pytest.raises(OutcomeError, match="not <shotResult>"):
        learner.revise(demo, "<touch/>")
    # trials are not retrieved as demonstrations
    assert learner.retrieve(toy_state(11, [(1, 1)]), k=5).case_ids == (demo,)


def test_apply_spec_reencodes_and_refits(learner):
    for i in range(12):
        learner.acquire(toy_state(i * 8, [(i % 5, 1)]), toy_touch(float(i * 5)))
    shifted = SMALL_SPEC.replace("number(/state/@score)", "number(/state/@score) div 2")
    learner.apply_spec(shifted)
    assert learner.spec == parse_spec(shifted)
    assert [c.problem["score"] for c in learner.library.cases()][:3] == [0.0, 4.0, 8.0]
    assert len(learner.library.spec_history()) == 2


def test_bad_spec_changes_nothing(learner):
    learner.acquire(toy_state(10, [(1, 1)]), toy_touch(20.0))
    before_spec, before_retriever = learner.spec, learner.retriever
    with pytest.raises(SpecError):
        learner.apply_spec(SMALL_SPEC.replace('name="range"', 'name="nope"'))
    with pytest.raises(ExtractionError):  # parses, but cannot encode the stored case
        learner.apply_spec(SMALL_SPEC.replace("number(/state/@score)", "number(/state/@missing)"))
    assert learner.spec is before_spec and learner.retriever is before_retriever
    assert learner.library.spec == before_spec and len(learner.library.spec_history()) == 1
    assert learner.propose(toy_state(10, [(1, 1)])).solution == {"angle": 20.0}


def test_reopening_with_the_same_spec_does_not_reencode(tmp_path, learner):
    learner.acquire(toy_state(10), toy_touch(1.0))
    again = Learner(SMALL_SPEC, CaseLibrary(tmp_path / "cases.sqlite", "toy"))
    assert len(again.library.spec_history()) == 1 and len(again.library) == 1


def test_strategies_can_be_switched(learner):
    for i in range(6):
        learner.acquire(toy_state(i * 15, [(i, 0)]), toy_touch(float(i)))
    learner.use_strategy("random", k=3)
    r = learner.retrieve(toy_state(0, [(0, 0)]))
    assert r.strategy == "random" and len(r.case_ids) == 3 and learner.k == 3
    learner.use_strategy("knn", k=1)
    assert learner.retrieve(toy_state(0, [(0, 0)])).case_ids == (learner.library.cases()[0].id,)


def test_fit_in_a_worker_thread_while_querying(tmp_path):
    lib = CaseLibrary(tmp_path / "threads.sqlite", "toy")
    learner = Learner(SMALL_SPEC, lib, auto_fit=False)
    rng = np.random.default_rng(0)
    for i in range(80):
        learner.acquire(toy_state(int(rng.integers(0, 100)), [tuple(rng.uniform(0, 9, 2))]),
                        toy_touch(float(rng.uniform(-80, 80))))
    started, errors, models = threading.Event(), [], []

    def worker():
        try:
            started.set()
            for _ in range(4):
                learner.fit()
                models.append(learner.retriever.model_)
        except Exception as e:  # surfaced by the assertion below
            errors.append(e)

    thread = threading.Thread(target=worker)
    thread.start()
    started.wait()
    answers = 0
    while thread.is_alive() or answers < 20:
        p = learner.propose(toy_state(50, [(4, 4)]))
        assert len(p.retrieval.case_ids) == 2 and -180 <= p.solution["angle"] <= 180
        answers += 1
        if answers % 5 == 0:
            learner.acquire(toy_state(answers, [(1, 1)]), toy_touch(1.0))  # appends during the fits
    thread.join()
    assert errors == [] and len(models) == 4 and len(set(map(id, models))) == 4
    assert len(learner.library) == 80 + answers // 5


def test_learner_imports_no_tablet_robot_app_or_bench():
    import subprocess
    import sys

    code = ("import sys, pkgutil, importlib, learner\n"
            "for m in pkgutil.iter_modules(learner.__path__): importlib.import_module('learner.' + m.name)\n"
            "print(sorted({n.split('.')[0] for n in sys.modules} & {'web_tablet', 'robot', 'app', 'bench'}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
