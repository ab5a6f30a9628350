"""Re-encoding a big library for a new spec while teaching goes on: cases committed and revised during it
keep their outcomes and get the new encoding; a failure midway, or a process killed midway, leaves the
active spec and every case as they were. A real SQLite file throughout; the re-encode's progress
callback is where the tests meet it (events, no sleeps)."""
from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from learner.extraction import ExtractionError
from learner.library import STAGE_CHUNK, CaseLibrary
from learner.outcome import Outcome
from learner.spec import parse_spec
from learner_specs import SMALL_SPEC, toy_state, toy_touch

BIG = 2000                      # cases: many staged chunks
SPEC = parse_spec(SMALL_SPEC)
DOUBLED = SMALL_SPEC.replace("number(/state/@score)", "2 * number(/state/@score)")
BY_LEVEL = SMALL_SPEC.replace("number(/state/@score)", "number(/state/@level)")   # needs @level


def leveled_state(i: int) -> str:
    return toy_state(i % 50, [(i % 7, 1)]).replace("<state ", f'<state level="{i % 9}" ')


@pytest.fixture
def big(tmp_path):
    library = CaseLibrary(tmp_path / "big.sqlite", "toy")
    library.reencode(SPEC)
    library.add_cases([(leveled_state(i), toy_touch(i % 90), None, None) for i in range(BIG)])
    yield library
    library.close()


def stored(library) -> list[tuple]:
    """Every case row as the file holds it (encodings, spec, outcome), and the staged rows."""
    rows = library._db.execute("SELECT id, problem, solution, spec_id, score FROM cases ORDER BY id").fetchall()
    return rows + library._db.execute("SELECT * FROM staged").fetchall() + library._db.execute(
        "SELECT * FROM switched").fetchall()


def in_thread(job, timeout: float = 60.0) -> None:
    """Run `job` in a thread of its own and require it to finish (it must not wait for the re-encode,
    which is held meanwhile)."""
    failed = []
    thread = threading.Thread(target=lambda: _run(job, failed))
    thread.start()
    thread.join(timeout)
    assert not thread.is_alive(), "the library made a commit wait for the re-encode"
    assert not failed, failed


def _run(job, failed) -> None:
    try:
        job()
    except Exception as e:   # reported to the test's thread
        failed.append(e)


def test_cases_committed_and_revised_during_a_re_encode_are_kept_with_the_new_encoding(big):
    """At every chunk written (the cases there at the start, then those added meanwhile, then the
    switch), the re-encode is held while another thread commits a demonstration and revises a stored
    case: each finishes while the re-encode is held, and the last revision is the one kept."""
    doubled = parse_spec(DOUBLED)
    added, progress = [], []

    def at_chunk(done, total):
        progress.append((done, total))
        i = len(added)
        in_thread(lambda: added.append(big.add_case(toy_state(i % 50), toy_touch(1.0))))
        in_thread(lambda: big.revise(1, Outcome(700 + i, 2, True)))

    big.reencode(doubled, progress=at_chunk)
    assert big.spec == doubled
    assert progress[BIG // STAGE_CHUNK - 1] == (BIG, BIG) and len(progress) > BIG // STAGE_CHUNK   # rounds after
    latest = big.spec_history()[-1][0]
    cases = {c.id: c for c in big.cases()}
    assert set(added) <= set(cases) and len(cases) == BIG + len(added)
    assert {r[0] for r in big._db.execute("SELECT DISTINCT spec_id FROM cases")} == {latest}
    assert all(c.problem["score"] == 2 * float(c.problem_xml.split('score="')[1].split('"')[0])
               for c in cases.values())
    store = big.store()
    assert list(store.ids) == sorted(cases)
    assert all(store.problem["score"].value(r) == cases[int(cid)].problem["score"] for r, cid in enumerate(store.ids))
    last = 700 + len(progress) - 1
    assert cases[1].outcome == Outcome(last, 2, True) and list(store.outcomes[0]) == [last, 2.0, 1.0]
    assert big._db.execute("SELECT count(*) FROM staged").fetchone()[0] == 0
    assert big._db.execute("SELECT count(*) FROM switched").fetchone()[0] == 0


def test_a_case_committed_after_a_clear_during_a_re_encode_gets_its_own_encoding(big):
    """Cleared midway, the library gives the next case the id of an old one: the staged columns of
    the old case must not be taken for it."""
    def at_chunk(done, total):
        if done == STAGE_CHUNK:
            big.clear()
            big.add_case(leveled_state(33), toy_touch(3.0))

    big.reencode(parse_spec(DOUBLED), progress=at_chunk)
    (case,) = big.cases()
    assert case.id == 1 and case.problem["score"] == 2 * 33 and case.solution["angle"] == 3.0
    assert big.store().problem["score"].value(0) == 66 and len(big.store()) == 1


def test_a_re_encode_failing_midway_changes_nothing(big, tmp_path):
    """Two real failures midway: the file refuses a staged write after a few chunks (a trigger, as a
    full disk would), and a case committed during the re-encode cannot be encoded by the new spec."""
    before, history, active = stored(big), big.spec_history(), big.spec
    store = big.store()
    big._db.execute(f"CREATE TRIGGER full BEFORE INSERT ON staged WHEN (SELECT count(*) FROM staged) >= "
                    f"{3 * STAGE_CHUNK} BEGIN SELECT RAISE(ABORT, 'database or disk is full'); END")
    with pytest.raises(sqlite3.DatabaseError, match="disk is full"):
        big.reencode(parse_spec(DOUBLED))
    big._db.execute("DROP TRIGGER full")
    assert stored(big) == before and big.spec_history() == history and big.spec is active
    assert big.store() is store and len(store) == BIG

    def unlevelled(done, total):   # the old spec encodes it, the new one needs its @level
        if done == STAGE_CHUNK:
            in_thread(lambda: big.add_case(toy_state(5), toy_touch(5.0)))

    with pytest.raises(ExtractionError, match=f"case {BIG + 1} problem packet"):
        big.reencode(parse_spec(BY_LEVEL), progress=unlevelled)
    after = stored(big)
    assert after[:BIG] == before and len(after) == BIG + 1 and after[BIG][3] == before[0][3]
    assert big.spec_history() == history and big.spec is active and len(big.store()) == BIG + 1
    big.close()
    again = CaseLibrary(tmp_path / "big.sqlite", "toy")
    assert again.spec == SPEC and len(again) == BIG + 1 and again.spec_history() == history
    again.close()


KILLED = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from learner.library import CaseLibrary
    from learner.spec import parse_spec
    from learner_specs import SMALL_SPEC

    def held(done, total):
        print(done, flush=True)
        sys.stdin.readline()   # held here until killed

    lib = CaseLibrary({path!r}, "toy")
    lib.reencode(parse_spec(SMALL_SPEC.replace("number(/state/@score)", "2 * number(/state/@score)")),
                 progress=held)
""")


def test_a_process_killed_midway_through_a_re_encode_leaves_the_old_spec_and_every_case(big, tmp_path):
    path = tmp_path / "big.sqlite"
    before, history = stored(big), big.spec_history()
    big.close()
    child = subprocess.Popen([sys.executable, "-c", KILLED.format(tests=str(Path(__file__).parent), path=str(path))],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert int(child.stdout.readline()) == STAGE_CHUNK   # a chunk is staged, the switch not made
        with sqlite3.connect(path) as raw:
            assert raw.execute("SELECT count(*) FROM staged").fetchone()[0] == STAGE_CHUNK
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
        child.stdin.close()
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    again = CaseLibrary(path, "toy")
    assert again.spec == SPEC and again.spec_history() == history and stored(again) == before
    assert [json.loads(p)["score"] for _, p, *_ in before[:3]] == [0, 1, 2]
    again.reencode(parse_spec(DOUBLED))
    assert [c.problem["score"] for c in again.cases()[:3]] == [0, 2, 4]
    again.close()


def test_a_switch_whose_copy_stops_midway_reads_the_new_encodings_and_is_finished_at_the_next_open(big, tmp_path):
    """After the switch, the file refuses the copy into the cases after two chunks (a trigger): the new
    spec is in force, every read gives the new encodings, and opening the library finishes the copy."""
    big._db.execute(f"CREATE TRIGGER full BEFORE DELETE ON staged WHEN (SELECT count(*) FROM staged) <= "
                    f"{BIG - 2 * STAGE_CHUNK} BEGIN SELECT RAISE(ABORT, 'database or disk is full'); END")
    doubled = parse_spec(DOUBLED)
    big.reencode(doubled)
    big._db.execute("DROP TRIGGER full")
    latest = big.spec_history()[-1][0]
    spec_ids = [r[0] for r in big._db.execute("SELECT spec_id FROM cases ORDER BY id")]
    assert spec_ids[:2 * STAGE_CHUNK] == [latest] * (2 * STAGE_CHUNK) and latest not in spec_ids[2 * STAGE_CHUNK:]
    assert big.spec == doubled and [big.case(i).problem["score"] for i in (1, BIG)] == [0, 2 * ((BIG - 1) % 50)]
    assert all(c.problem["score"] == 2 * (i % 50) for i, c in enumerate(big.cases()))
    big.close()
    again = CaseLibrary(tmp_path / "big.sqlite", "toy")
    assert again.spec == doubled and again.spec_history()[-1][0] == latest
    assert {r[0] for r in again._db.execute("SELECT DISTINCT spec_id FROM cases")} == {latest}
    assert stored(again)[BIG:] == []   # nothing staged or switched left
    assert [again.store().problem["score"].value(r) for r in range(3)] == [0, 2, 4]
    assert all(c.problem["score"] == 2 * (i % 50) for i, c in enumerate(again.cases()))
    again.close()
