"""The SQLite case library: storing, reopening, surviving a killed writer, re-encoding on a spec
change, trials beside demonstrations, revise, export, clear, several tasks in one file."""
from __future__ import annotations

import csv
import json
import signal
import sqlite3
import subprocess
import sys
import textwrap

import pytest

from learner.extraction import ExtractionError
from learner.library import CaseLibrary, LibraryError, Provenance
from learner.outcome import Outcome
from learner.spec import parse_spec
from learner_specs import SMALL_SPEC, toy_state, toy_touch

SPEC = parse_spec(SMALL_SPEC)


@pytest.fixture
def lib(tmp_path):
    library = CaseLibrary(tmp_path / "cases.sqlite", "toy")
    library.reencode(SPEC)
    yield library
    library.close()


def test_add_and_reopen(tmp_path, lib):
    cid = lib.add_case(toy_state(40, [(1, 2), (3, 4)]), toy_touch(35.5),
                       provenance=Provenance("teacher", "01-direct", "s1", 1000.0))
    assert len(lib) == 1
    lib.close()
    again = CaseLibrary(tmp_path / "cases.sqlite", "toy")
    assert again.spec == SPEC and len(again) == 1
    (case,) = again.cases()
    assert case.id == cid and case.kind == "demonstration"
    assert case.problem == {"score": 40.0, "pigs": [[1.0, 2.0], [3.0, 4.0]]}
    assert case.solution == {"angle": 35.5}
    assert case.provenance == Provenance("teacher", "01-direct", "s1", 1000.0)
    assert case.problem_xml == toy_state(40, [(1, 2), (3, 4)])
    store = again.store()
    assert store.problem["pigs"].value(0) == [(1.0, 2.0), (3.0, 4.0)]
    assert list(store.ids) == [cid]
    again.close()


def test_file_is_wal(lib):
    mode = lib._db.execute("PRAGMA journal_mode").fetchone()[0]
    assert mode == "wal"


def test_bad_packet_stores_nothing(lib):
    with pytest.raises(ExtractionError, match="'score'"):
        lib.add_case("<state><pigs/></state>", toy_touch(10))
    with pytest.raises(ValueError, match="expected a <state> packet"):
        lib.add_case(toy_touch(10), toy_touch(10))
    assert len(lib) == 0 and lib.cases() == []


def test_a_file_that_is_not_a_library_is_refused_unchanged(tmp_path):
    junk = tmp_path / "notes.sqlite"
    junk.write_bytes(b"these are my notes, not a database" * 100)
    with pytest.raises(LibraryError, match=f"{junk}: not a case library"):
        CaseLibrary(junk, "toy")
    assert junk.read_bytes() == b"these are my notes, not a database" * 100
    newer = tmp_path / "newer.sqlite"
    with sqlite3.connect(newer) as raw:
        raw.execute("PRAGMA user_version=99")
    with pytest.raises(LibraryError, match="schema version 99 is newer"):
        CaseLibrary(newer, "toy")


def test_library_without_spec_refuses_cases(tmp_path):
    with CaseLibrary(tmp_path / "empty.sqlite", "toy") as library:
        with pytest.raises(LibraryError, match="no feature spec"):
            library.add_case(toy_state(1), toy_touch(1))


WRITER = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from learner.library import CaseLibrary
    from learner.spec import parse_spec
    from learner_specs import SMALL_SPEC, toy_state, toy_touch
    lib = CaseLibrary({path!r}, "toy")
    if lib.spec is None:
        lib.reencode(parse_spec(SMALL_SPEC))
    i = 0
    while True:
        cid = lib.add_case(toy_state(i % 100, [(i % 7, 1)]), toy_touch(float(i % 90)))
        print(cid, flush=True)
        i += 1
""")


def test_survives_a_writer_killed_with_sigkill(tmp_path):
    path = tmp_path / "killed.sqlite"
    tests_dir = str(__import__("pathlib").Path(__file__).parent)
    child = subprocess.Popen([sys.executable, "-c", WRITER.format(tests=tests_dir, path=str(path))],
                             stdout=subprocess.PIPE, text=True)
    committed = []
    try:
        for line in child.stdout:
            committed.append(int(line))
            if len(committed) >= 40:
                break
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    with sqlite3.connect(path) as raw:
        assert raw.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    reopened = CaseLibrary(path, "toy")
    ids = [c.id for c in reopened.cases()]
    assert set(committed) <= set(ids)     # every case reported committed is there
    assert len(reopened) == len(ids) >= 40
    assert ids == sorted(ids) and len(set(ids)) == len(ids)
    reopened.close()


def test_reencode_on_spec_change_keeps_history(lib):
    for score in (10, 20, 30):
        lib.add_case(toy_state(score, [(score / 10, 0)]), toy_touch(score))
    history_before = lib.spec_history()
    doubled = SMALL_SPEC.replace("number(/state/@score)", "2 * number(/state/@score)")
    new = parse_spec(doubled)
    lib.reencode(new)
    assert [c.problem["score"] for c in lib.cases()] == [20.0, 40.0, 60.0]
    assert [lib.store().problem["score"].value(r) for r in range(3)] == [20, 40, 60]
    history = lib.spec_history()
    assert len(history) == len(history_before) + 1
    assert parse_spec(history[-1][2]) == new and parse_spec(history[0][2]) == SPEC


def test_reencode_that_fails_changes_nothing(tmp_path, lib):
    lib.add_case(toy_state(10, [(1, 0)]), toy_touch(5))
    lib.add_case(toy_state(11, []), toy_touch(6))
    # a spec needing an attribute the stored packets do not have
    bad = parse_spec(SMALL_SPEC.replace("number(/state/@score)", "number(/state/@level)"))
    with pytest.raises(ExtractionError, match="case .* problem packet"):
        lib.reencode(bad)
    assert lib.spec == SPEC and len(lib.spec_history()) == 1
    assert [c.problem["score"] for c in lib.cases()] == [10.0, 11.0]
    lib.close()
    assert CaseLibrary(tmp_path / "cases.sqlite", "toy").spec == SPEC


def test_trials_are_kept_beside_demonstrations(lib):
    demo = lib.add_case(toy_state(1), toy_touch(10))
    trial = lib.add_trial(toy_state(2), toy_touch(12), Outcome(500, 1, False), reused=demo)
    assert len(lib) == 1 and lib.count("trial") == 1 and lib.count() == 2
    assert [c.id for c in lib.cases()] == [demo]
    (t,) = lib.cases("trial")
    assert t.id == trial and t.reused == demo and t.provenance.source == "robot"
    assert t.outcome == Outcome(500, 1, False)
    assert list(lib.store("trial").reused) == [demo]
    with pytest.raises(LibraryError, match="reuses demonstration 999"):
        lib.add_trial(toy_state(2), toy_touch(12), reused=999)
    with pytest.raises(LibraryError, match=f"reuses demonstration {trial}"):  # a trial is not a demonstration
        lib.add_trial(toy_state(2), toy_touch(12), reused=trial)
    assert lib.count("trial") == 1


def test_revise_records_the_outcome(tmp_path, lib):
    cid = lib.add_case(toy_state(1), toy_touch(10))
    assert lib.case(cid).outcome is None
    lib.revise(cid, Outcome(5000, 1, True))
    assert lib.store().outcomes[0].tolist() == [5000.0, 1.0, 1.0]
    lib.close()
    reopened = CaseLibrary(tmp_path / "cases.sqlite", "toy")
    assert reopened.case(cid).outcome == Outcome(5000, 1, True)
    assert reopened.case(cid).outcome.log_score == pytest.approx(3.69906, abs=1e-5)
    with pytest.raises(LibraryError, match="no case 999"):
        reopened.revise(999, Outcome(0))
    reopened.close()


def test_export_csv(tmp_path, lib):
    a = lib.add_case(toy_state(7, [(1, 2)]), toy_touch(45), provenance={"source": "teacher", "level": "L1"})
    lib.revise(a, Outcome(99, 0, False))
    lib.add_trial(toy_state(8), toy_touch(40), reused=a)
    out = tmp_path / "cases.csv"
    assert lib.export_csv(out) == 2
    rows = list(csv.DictReader(out.open()))
    assert [r["kind"] for r in rows] == ["demonstration", "trial"]
    assert rows[0]["level"] == "L1" and float(rows[0]["score"]) == 99 and rows[0]["success"] == "0"
    assert json.loads(rows[0]["problem.pigs"]) == [[1.0, 2.0]] and json.loads(rows[0]["solution.angle"]) == 45
    assert rows[1]["reused"] == str(a) and rows[1]["score"] == ""


def test_clear_keeps_the_spec(lib):
    lib.add_case(toy_state(1), toy_touch(1))
    lib.add_trial(toy_state(1), toy_touch(1))
    lib.clear()
    assert len(lib) == 0 and lib.count() == 0 and lib.cases(None) == []
    assert lib.spec == SPEC
    lib.add_case(toy_state(2), toy_touch(2))
    assert len(lib) == 1


def test_several_tasks_share_a_file(tmp_path, lib):
    other = CaseLibrary(tmp_path / "cases.sqlite", "other")
    other.reencode(parse_spec(SMALL_SPEC.replace('name="toy"', 'name="other"')))
    lib.add_case(toy_state(1), toy_touch(1))
    other.add_case(toy_state(2), toy_touch(2))
    other.add_case(toy_state(3), toy_touch(3))
    assert len(lib) == 1 and len(other) == 2
    assert [c.problem["score"] for c in other.cases()] == [2.0, 3.0]
    other.close()


def test_bulk_add_is_one_transaction(lib):
    rows = [(toy_state(i), toy_touch(i), None, None) for i in range(5)] + [("<state/>", toy_touch(1), None, None)]
    with pytest.raises(ExtractionError):
        lib.add_cases(rows)
    assert len(lib) == 0
    ids = lib.add_cases(rows[:5])
    assert len(ids) == 5 and len(lib) == 5


def test_cases_added_during_a_reencode_are_encoded_with_the_new_spec(tmp_path):
    import threading

    lib = CaseLibrary(tmp_path / "race.sqlite", "toy")
    lib.reencode(SPEC)
    lib.add_cases([(toy_state(i), toy_touch(i), None, None) for i in range(200)])
    doubled = parse_spec(SMALL_SPEC.replace("number(/state/@score)", "2 * number(/state/@score)"))
    started, done = threading.Event(), threading.Event()

    def writer():
        started.set()
        i = 0
        while not done.is_set() or i < 20:
            lib.add_case(toy_state(i % 50), toy_touch(1.0))
            i += 1

    thread = threading.Thread(target=writer)
    thread.start()
    started.wait()
    for spec in (doubled, SPEC, doubled):
        lib.reencode(spec)
    done.set()
    thread.join()
    cases = lib.cases()
    assert len(lib.store()) == len(cases) == len(lib)
    latest = lib._db.execute("SELECT max(id) FROM spec").fetchone()[0]
    assert {r[0] for r in lib._db.execute("SELECT DISTINCT spec_id FROM cases")} == {latest}
    score_of = {c.id: c.problem["score"] for c in cases}
    store = lib.store()
    assert all(store.problem["score"].value(r) == score_of[int(cid)] for r, cid in enumerate(store.ids))
    assert all(c.problem["score"] == 2 * float(c.problem_xml.split('"')[1]) for c in cases)
    lib.close()
