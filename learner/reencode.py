"""The staged re-encode of a case library under a new spec (see learner.library's module doc for the
tables): it owns the `staged` and `switched` rows, the WAL checkpoint around a re-encode and the new
stores built for the switch. Changing the spec re-encodes every case from its raw packets without
holding up teaching (a case committed meanwhile waits for one short transaction at most): the cases are
encoded outside the library's lock and their new columns written to the `staged` table in chunks; the
switch is one short transaction that stages the cases added since, appends the spec to the history and
marks the staged rows as the encodings in force (table `switched`); then they are copied into the cases
in chunks (reads take a staged row over the case's own until then). Before the switch commits, the old
spec and every case's encoding under it are untouched: a spec that cannot encode a case, a failed write
or a killed process leaves the library as it was. Opening a library drops staged rows without the mark
and finishes the copy of marked ones. Every function takes the library and uses only its connection,
locks and plumbing (`_transaction`, `_read`, `_case_rows`, `_use_spec`); it imports nothing of
learner.library and must not touch the cases' own rows except to copy a switch's columns into them.
"""
from __future__ import annotations

import contextlib
import sqlite3
import time

from learner.caserow import KINDS, _encode_json, _outcome
from learner.columns import CaseStore
from learner.extraction import Encoder
from learner.spec import Spec

CATCH_UP_ROUNDS = 3   # a re-encode encodes the cases added meanwhile this often before it locks
STAGE_CHUNK = 50      # cases staged or copied per transaction (a case committed meanwhile waits for one)


def reencode(lib, spec: Spec, text: str | None = None, encoded: dict | None = None,
             progress=None) -> None:
    """Make `spec` the one in force: re-encode every case from its raw packets and append the spec
    (`text`, its XML as written, or else `spec.to_xml()`) to the history (see the module doc: the
    lock is held for one chunk at a time and for the switch). If a case cannot be encoded, raise
    `ExtractionError` naming it and change nothing. `encoded`: case id -> (problem, solution)
    already encoded with `spec` elsewhere (learner.budget). `progress(staged, total)` is called,
    outside the lock, after each chunk staged."""
    with lib._reencoding, _checkpoint_after(lib):
        settle_staged(lib)
        try:
            _switch(lib, spec, text or spec.to_xml(), encoded or {}, progress)
        except BaseException:
            with contextlib.suppress(sqlite3.Error):   # if the file refuses even this, the next open does it
                _drop_staged(lib)
            raise
        with contextlib.suppress(sqlite3.Error):   # switched: a copy the file refuses, the next open finishes
            _copy_staged(lib, STAGE_CHUNK)


@contextlib.contextmanager
def _checkpoint_after(lib):
    """No automatic WAL checkpoint inside the commits made meanwhile (the re-encode's writes would
    make one, which copies them into the file and waits for the disk with the lock held); one
    checkpoint afterwards, from a connection of its own, beside the writer."""
    with lib._lock:
        (pages,) = lib._db.execute("PRAGMA wal_autocheckpoint").fetchone()
        lib._db.execute("PRAGMA wal_autocheckpoint=0")
    try:
        yield
    finally:
        with lib._lock:
            lib._db.execute(f"PRAGMA wal_autocheckpoint={int(pages)}")
        if str(lib.path) != ":memory:":
            with contextlib.suppress(sqlite3.Error), contextlib.closing(sqlite3.connect(lib.path)) as db:
                db.execute("PRAGMA wal_checkpoint(PASSIVE)")


def _switch(lib, spec: Spec, xml: str, encoded: dict, progress) -> None:
    encoder = Encoder(spec)
    given = {cid: (pe, se, _encode_json(pe), _encode_json(se)) for cid, (pe, se) in encoded.items()}
    clears = lib._clears
    snapshot, staged = _stage_all(lib, encoder, given, progress)
    stores = _stores(spec, snapshot, given)
    with lib._lock:  # the switch: no case is added, revised or read half-way through
        locked = time.perf_counter(), time.thread_time()
        rows = lib._case_rows()
        if lib._clears != clears:   # cleared meanwhile (its staged rows with it): a new case may reuse an id
            snapshot, staged, given, stores = [], set(), {}, _stores(spec, [], {})
        new = [cid for cid, *_ in rows if cid not in staged]
        for cid, p, s in _packets_of(lib._db, new):
            given[cid] = _encoded(encoder, cid, p, s)
        stores = _caught_up(spec, stores, snapshot, rows, given)
        with lib._transaction():
            _stage(lib, new, given)
            spec_id = lib._db.execute("INSERT INTO spec (task_id, xml, applied, cases) VALUES (?,?,?,?)",
                                       (lib._task_id, xml, time.time(), len(rows))).lastrowid
            lib._db.execute("INSERT INTO switched (task_id, spec_id) VALUES (?,?)", (lib._task_id, spec_id))
        lib._use_spec(spec, spec_id, stores, xml, encoder)
        lib.reencode_locked = (time.perf_counter() - locked[0], time.thread_time() - locked[1])


def _stage_all(lib, encoder: Encoder, given: dict, progress) -> tuple[list[tuple], set[int]]:
    """Encode (unless `given`) and stage every case, in chunks, outside the lock; then those added
    meanwhile. Returns the case rows (`_case_rows`) last staged and the ids staged."""
    snapshot, staged = [], set()
    for round_ in range(CATCH_UP_ROUNDS):   # the cases there now, then those added meanwhile
        rows = lib._case_rows()
        new = [cid for cid, *_ in rows if cid not in staged]
        if round_ and not new:
            break
        snapshot = rows
        unknown = [cid for cid in new if cid not in given]
        for cid, p, s in lib._read(lambda db: list(_packets_of(db, unknown))):
            given[cid] = _encoded(encoder, cid, p, s)
        for i in range(0, len(new), STAGE_CHUNK):
            with lib._transaction(durable=False):
                _stage(lib, new[i:i + STAGE_CHUNK], given)
            staged.update(new[i:i + STAGE_CHUNK])
            if progress:
                progress(len(staged), len(rows))
    return snapshot, staged


def _stage(lib, ids: list[int], given: dict) -> None:
    """Write the new columns of the cases `ids` to the staged table (inside a transaction)."""
    lib._db.executemany("INSERT INTO staged (task_id, case_id, problem, solution) VALUES (?,?,?,?)",
                         [(lib._task_id, cid, given[cid][2], given[cid][3]) for cid in ids])


def _copy_staged(lib, chunk: int) -> None:
    """Copy the staged columns of a switch into their cases, `chunk` cases per transaction (-1: all
    in one), then drop the switch's mark. Each copy may be lost to a power cut with the rows it
    deletes, so what is staged stays until it is in its case."""
    while True:
        with lib._transaction(durable=False):
            mark = lib._db.execute("SELECT spec_id FROM switched WHERE task_id=?", (lib._task_id,)).fetchone()
            if mark is None:
                return
            (upto,) = lib._db.execute("SELECT max(case_id) FROM (SELECT case_id FROM staged WHERE task_id=? "
                                       "ORDER BY case_id LIMIT ?)", (lib._task_id, chunk)).fetchone()
            if upto is None:
                lib._db.execute("DELETE FROM switched WHERE task_id=?", (lib._task_id,))
                return
            lib._db.execute("UPDATE cases SET problem=s.problem, solution=s.solution, spec_id=? FROM staged s "
                             "WHERE s.task_id=? AND s.case_id<=? AND s.case_id=cases.id AND cases.task_id=?",
                             (mark[0], lib._task_id, upto, lib._task_id))
            lib._db.execute("DELETE FROM staged WHERE task_id=? AND case_id<=?", (lib._task_id, upto))


def _drop_staged(lib) -> None:
    """Drop staged rows that were never switched to."""
    with lib._transaction(durable=False):
        lib._db.execute("DELETE FROM staged WHERE task_id=? AND NOT EXISTS (SELECT 1 FROM switched WHERE "
                         "task_id=?)", (lib._task_id, lib._task_id))


def settle_staged(lib) -> None:
    """What a stopped re-encode left: a switch finished copying, a draft dropped."""
    _copy_staged(lib, -1)
    _drop_staged(lib)


def _encoded(encoder: Encoder, cid: int, problem_xml: str, solution_xml: str) -> tuple:
    pe = encoder.problem(problem_xml, f"case {cid} problem packet")
    se = encoder.solution(solution_xml, f"case {cid} solution packet")
    return pe, se, _encode_json(pe), _encode_json(se)


def _stores(spec: Spec, rows, encoded) -> dict[str, CaseStore]:
    """Stores of `spec` filled with `rows` (`_case_rows`), their features taken from `encoded`."""
    return _fill({k: CaseStore(spec.problem, spec.solution) for k in KINDS}, rows, encoded)


def _fill(stores, rows, encoded) -> dict[str, CaseStore]:
    for cid, kind, score, killed, success, reused in rows:
        stores[kind].append(cid, encoded[cid][0], encoded[cid][1], _outcome(score, killed, success), reused)
    return stores


def _caught_up(spec: Spec, stores, snapshot, rows, encoded) -> dict[str, CaseStore]:
    """`stores`, filled from `snapshot` (`_case_rows`), brought up to `rows`: the outcomes revised since
    and the cases added since; rebuilt from `rows` if a case of the snapshot is gone (the task cleared)."""
    now = {r[0]: r for r in rows}
    if any(r[0] not in now for r in snapshot):
        return _stores(spec, rows, encoded)
    for before in snapshot:
        after = now[before[0]]
        if after != before:
            cid, kind, score, killed, success, _ = after
            stores[kind].set_outcome(cid, _outcome(score, killed, success))
    return _fill(stores, rows[len(snapshot):], encoded)


def _packets_of(db, ids: list[int]):
    """(id, problem_xml, solution_xml) of the cases `ids`, oldest first."""
    for i in range(0, len(ids), 500):
        chunk = ids[i:i + 500]
        yield from db.execute(f"SELECT id, problem_xml, solution_xml FROM cases WHERE id IN "
                              f"({','.join('?' * len(chunk))}) ORDER BY id", chunk)
