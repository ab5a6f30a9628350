"""The case library: every case of a task in one SQLite file, and its encoded columns in memory.

Layout: one file may hold several task libraries (table `task`); every case and spec row names its task,
so `CaseLibrary(path, "slingshot")` and `CaseLibrary(path, "other")` share a file without seeing each
other. A case row keeps the raw problem and solution packets (XML), their encoding under the spec in
force (JSON), the outcome (score, killed, success; NULL until revised), the provenance (source, level,
session, time) and its kind: a `demonstration` (the teacher's) or a `trial` (the robot's own attempt,
with the demonstration it reused). The `spec` table is the history of specs applied; the newest is the
one in force. The journal is WAL with `synchronous=FULL` and every case is one transaction, so a
process killed at any moment leaves every committed case readable.

Changing the spec re-encodes every case through the `staged` and `switched` tables (learner.reencode
owns them and says how); reads take a marked staged row over the case's own. This module owns the
tables' schema, the cases and the spec history, and must not re-encode nor check a file itself.
"""
from __future__ import annotations

import sqlite3
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

from learner.caserow import KINDS, _decode_json, _encode_json, _outcome
from learner.columns import CaseStore
from learner.export import write_csv
from learner.extraction import Encoder
from learner.libfile import LibraryError, _db_problem, check_file
from learner.outcome import Outcome
from learner.reencode import STAGE_CHUNK, _packets_of, settle_staged  # noqa: F401  (STAGE_CHUNK: callers read it here)
from learner.reencode import reencode as staged_reencode
from learner.spec import Spec, parse_spec

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS task (id INTEGER PRIMARY KEY, name TEXT UNIQUE NOT NULL, created REAL NOT NULL);
CREATE TABLE IF NOT EXISTS spec (
    id INTEGER PRIMARY KEY, task_id INTEGER NOT NULL REFERENCES task(id), xml TEXT NOT NULL,
    applied REAL NOT NULL, cases INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS cases (
    id INTEGER PRIMARY KEY, task_id INTEGER NOT NULL REFERENCES task(id),
    kind TEXT NOT NULL CHECK (kind IN ('demonstration', 'trial')),
    problem_xml TEXT NOT NULL, solution_xml TEXT NOT NULL,
    problem TEXT NOT NULL, solution TEXT NOT NULL, spec_id INTEGER NOT NULL REFERENCES spec(id),
    score REAL, killed INTEGER, success INTEGER,
    source TEXT NOT NULL, level TEXT NOT NULL, session TEXT NOT NULL, created REAL NOT NULL,
    revised REAL, reused INTEGER REFERENCES cases(id));
CREATE INDEX IF NOT EXISTS cases_by_task ON cases (task_id, kind, id);
CREATE TABLE IF NOT EXISTS staged (
    task_id INTEGER NOT NULL REFERENCES task(id), case_id INTEGER NOT NULL,
    problem TEXT NOT NULL, solution TEXT NOT NULL, PRIMARY KEY (task_id, case_id));
CREATE TABLE IF NOT EXISTS switched (
    task_id INTEGER PRIMARY KEY REFERENCES task(id), spec_id INTEGER NOT NULL REFERENCES spec(id));
"""


@dataclass(frozen=True)
class Provenance:
    source: str = "teacher"      # teacher or robot
    level: str = ""
    session: str = ""
    time: float = field(default_factory=time.time)

    @classmethod
    def of(cls, value) -> "Provenance":
        if value is None:
            return cls()
        if isinstance(value, Provenance):
            return value
        return cls(**value)


@dataclass(frozen=True)
class Case:
    id: int
    kind: str
    problem_xml: str
    solution_xml: str
    problem: dict
    solution: dict
    outcome: Outcome | None
    provenance: Provenance
    reused: int | None = None


class CaseLibrary:
    """The cases of one task in a SQLite file (see the module doc for the layout)."""

    def __init__(self, path, task: str = "default"):
        """Open (or create) the library at `path`. A file that is not a sound case library raises
        `LibraryError` (one line, naming the file and what is wrong) before anything is written."""
        self.path = Path(path)
        self.task = task
        if str(path) != ":memory:":
            check_file(self.path)
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as e:   # a file where a folder should be, a folder we may not write
                raise LibraryError(f"{self.path}: cannot make its folder {e.filename} ({e.strerror})") from None
        try:
            self._db = sqlite3.connect(str(path), check_same_thread=False, isolation_level=None)
        except sqlite3.Error as e:
            raise LibraryError(f"{self.path}: cannot open the case library ({e})") from None
        self._lock = threading.RLock()
        self._reencoding = threading.Lock()   # one re-encode at a time (the staged rows are the task's)
        self._clears = 0                      # how often the task was cleared (a re-encode checks it)
        self.reencode_locked: tuple[float, float] | None = None   # (wall, CPU) s the last re-encode held the lock
        try:
            self._open(task)
        except (sqlite3.Error, ValueError) as e:   # a bad stored spec or case names itself
            self._db.close()
            what = (str(e).splitlines() or [""])[0] if isinstance(e, ValueError) else _db_problem(e)
            raise LibraryError(f"{self.path}: {what}") from None

    def _open(self, task: str) -> None:
        self._open_schema(task)
        self._task_id = self._db.execute("SELECT id FROM task WHERE name=?", (task,)).fetchone()[0]
        settle_staged(self)
        self.spec: Spec | None = None
        self.spec_text: str | None = None    # the active spec as it was applied (comments kept)
        self._spec_id: int | None = None
        self._encoder: Encoder | None = None
        self._stores: dict[str, CaseStore] = {}
        row = self._db.execute("SELECT id, xml FROM spec WHERE task_id=? ORDER BY id DESC LIMIT 1",
                               (self._task_id,)).fetchone()
        if row:
            self._use_spec(parse_spec(row[1], source=f"spec {row[0]} stored in the library"), row[0], text=row[1])
            self._load()

    # ------------------------------------------------------------ plumbing

    def _open_schema(self, task: str) -> None:
        version = self._db.execute("PRAGMA user_version").fetchone()[0]
        if version > SCHEMA_VERSION:
            raise sqlite3.DatabaseError(f"schema version {version} is newer than this teachpad's {SCHEMA_VERSION}")
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.execute("PRAGMA foreign_keys=ON")
        self._db.execute("PRAGMA busy_timeout=5000")
        with self._transaction():
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    self._db.execute(statement)
            self._db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
            self._db.execute("INSERT OR IGNORE INTO task (name, created) VALUES (?, ?)", (task, time.time()))

    def _transaction(self, durable: bool = True):
        """A write transaction under the lock. `durable=False` (staged rows only, which a crash may lose):
        its commit does not wait for the disk; WAL keeps it in order before every later durable commit."""
        library = self

        class _Tx:
            def __enter__(self):
                library._lock.acquire()
                try:
                    if not durable:
                        library._db.execute("PRAGMA synchronous=NORMAL")
                    library._db.execute("BEGIN IMMEDIATE")
                except BaseException:
                    self._restore()
                    raise

            def __exit__(self, exc_type, exc, tb):
                try:
                    library._db.execute("ROLLBACK" if exc_type else "COMMIT")
                finally:
                    self._restore()
                return False

            def _restore(self):
                try:
                    if not durable:
                        library._db.execute("PRAGMA synchronous=FULL")
                finally:
                    library._lock.release()

        return _Tx()

    def _use_spec(self, spec: Spec, spec_id: int, stores: dict | None = None, text: str | None = None,
                  encoder: Encoder | None = None) -> None:
        """Switch to `spec` with its filled stores (built before the switch, so `store()` never hands
        out a half-built one)."""
        stores = stores or {k: CaseStore(spec.problem, spec.solution) for k in KINDS}
        self.spec, self._spec_id, self._encoder, self._stores = spec, spec_id, encoder or Encoder(spec), stores
        self.spec_text = text or spec.to_xml()

    def _load(self) -> None:
        rows = self._db.execute(
            "SELECT id, kind, problem, solution, score, killed, success, reused FROM cases "
            "WHERE task_id=? ORDER BY id", (self._task_id,))
        for cid, kind, p, s, score, killed, success, reused in rows:
            outcome = _outcome(score, killed, success)
            try:
                problem, solution = _decode_json(p), _decode_json(s)
            except ValueError as e:
                raise LibraryError(f"case {cid}: its stored features are damaged ({e})") from None
            self._stores[kind].append(cid, problem, solution, outcome, reused)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------ cases

    def store(self, kind: str = "demonstration") -> CaseStore:
        """The encoded cases of one kind, in memory (live: new cases appear in it)."""
        self._require_spec()
        return self._stores[kind]

    def _require_spec(self) -> None:
        if self.spec is None:
            raise LibraryError(f"library {self.path} task {self.task!r} has no feature spec yet; call reencode(spec)")

    def encode(self, problem_packet, solution_packet) -> tuple[dict, dict]:
        self._require_spec()
        return self._encoder.problem(problem_packet), self._encoder.solution(solution_packet)

    def encode_problem(self, problem_packet) -> dict:
        self._require_spec()
        return self._encoder.problem(problem_packet)

    def add_case(self, problem_packet: str, solution_packet: str, outcome: Outcome | None = None,
                 provenance=None, kind: str = "demonstration", reused: int | None = None) -> int:
        """Encode and store one case in its own transaction; returns its id. A packet the spec cannot
        encode raises `ExtractionError` (or `xmlsafe.UnsafeXmlError`) and stores nothing."""
        if kind not in KINDS:
            raise LibraryError(f"kind must be one of {KINDS}, not {kind!r}")
        prov = Provenance.of(provenance)
        with self._lock:  # encoded, stored and appended under one spec, even beside a re-encode
            problem, solution = self.encode(problem_packet, solution_packet)
            if reused is not None and self._stores["demonstration"].row_of(reused) is None:
                raise LibraryError(f"a trial reuses demonstration {reused}, which task {self.task!r} does not have")
            with self._transaction():
                cid = self._insert(kind, problem_packet, solution_packet, problem, solution, outcome, prov, reused)
            self._stores[kind].append(cid, problem, solution, outcome, reused)
        return cid

    def add_trial(self, problem_packet, solution_packet, outcome=None, provenance=None, reused=None) -> int:
        """A robot attempt, kept beside the demonstrations (retrieval leaves it out unless asked)."""
        prov = Provenance.of(provenance or {"source": "robot"})
        return self.add_case(problem_packet, solution_packet, outcome, prov, "trial", reused)

    def add_cases(self, rows, kind: str = "demonstration") -> list[int]:
        """Bulk import of (problem_packet, solution_packet, outcome, provenance) in ONE transaction (for
        imports and benchmarks; the teaching path uses `add_case`)."""
        with self._lock:
            encoded = [(p, s, *self.encode(p, s), o, Provenance.of(pr)) for p, s, o, pr in rows]
            ids = []
            with self._transaction():
                for p, s, pe, se, o, pr in encoded:
                    ids.append(self._insert(kind, p, s, pe, se, o, pr, None))
            for cid, (_, _, pe, se, o, _) in zip(ids, encoded):
                self._stores[kind].append(cid, pe, se, o, None)
        return ids

    def _insert(self, kind, p_xml, s_xml, problem, solution, outcome, prov: Provenance, reused) -> int:
        o = outcome
        cur = self._db.execute(
            "INSERT INTO cases (task_id, kind, problem_xml, solution_xml, problem, solution, spec_id, score, "
            "killed, success, source, level, session, created, reused) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (self._task_id, kind, _text(p_xml), _text(s_xml), _encode_json(problem), _encode_json(solution),
             self._spec_id, None if o is None else o.score, None if o is None else o.killed,
             None if o is None else int(o.success), prov.source, prov.level, prov.session, prov.time, reused))
        return cur.lastrowid

    def revise(self, case_id: int, outcome: Outcome) -> None:
        """Record the outcome of a case or trial (the revise step)."""
        with self._lock:
            with self._transaction():
                cur = self._db.execute(
                    "UPDATE cases SET score=?, killed=?, success=?, revised=? WHERE id=? AND task_id=?",
                    (outcome.score, outcome.killed, int(outcome.success), time.time(), case_id, self._task_id))
                if cur.rowcount != 1:
                    raise LibraryError(f"no case {case_id} in task {self.task!r}")
            for store in self._stores.values():
                store.set_outcome(case_id, outcome)

    def case(self, case_id: int) -> Case:
        with self._lock:
            row = self._db.execute(_CASE_SELECT + " AND id=?", (self._task_id, case_id)).fetchone()
        if row is None:
            raise LibraryError(f"no case {case_id} in task {self.task!r}")
        return _case(row)

    def cases(self, kind: str | None = "demonstration") -> list[Case]:
        """The cases of one kind (None: all), oldest first."""
        with self._lock:  # one connection serves every thread: never read inside another's transaction
            if kind is None:
                rows = self._db.execute(_CASE_SELECT + " ORDER BY id", (self._task_id,)).fetchall()
            else:
                rows = self._db.execute(_CASE_SELECT + " AND kind=? ORDER BY id", (self._task_id, kind)).fetchall()
        return [_case(r) for r in rows]

    def count(self, kind: str | None = None) -> int:
        if kind is None:
            return sum(len(s) for s in self._stores.values())
        return len(self._stores[kind]) if self._stores else 0

    def __len__(self) -> int:
        """The number of demonstrations (trials are counted by `count("trial")`)."""
        return self.count("demonstration")

    def clear(self) -> None:
        """Delete every case of this task (the spec history stays)."""
        with self._lock:
            with self._transaction():
                self._db.execute("DELETE FROM cases WHERE task_id=?", (self._task_id,))
                self._db.execute("DELETE FROM staged WHERE task_id=?", (self._task_id,))   # ids may be reused
            self._clears += 1
            if self.spec is not None:
                self._stores = {k: CaseStore(self.spec.problem, self.spec.solution) for k in KINDS}

    # ------------------------------------------------------------ specs

    def reencode(self, spec: Spec, text: str | None = None, encoded: dict | None = None,
                 progress=None) -> None:
        """Make `spec` the one in force, every case re-encoded from its raw packets (learner.reencode)."""
        staged_reencode(self, spec, text, encoded, progress)

    def _case_rows(self) -> list[tuple]:
        """(id, kind, score, killed, success, reused) of every case, oldest first."""
        with self._lock:
            return self._db.execute("SELECT id, kind, score, killed, success, reused FROM cases WHERE task_id=? "
                                    "ORDER BY id", (self._task_id,)).fetchall()

    def packets(self, limit: int | None = None) -> list[tuple[int, str, str]]:
        """(id, problem_xml, solution_xml) of every case of the task, oldest first, or of `limit` cases
        spread evenly over them (the newest included). Read through a connection of its own (WAL lets
        it read beside the writer), so adding a case never waits for it."""
        return self._read(lambda db: self._select_packets(db, limit))

    def _read(self, query):
        """`query(db)` on a read-only connection of its own (WAL lets it read beside the writer)."""
        if str(self.path) == ":memory:":
            with self._lock:
                return query(self._db)
        uri = f"file:{quote(str(self.path.resolve()))}?mode=ro"
        db = sqlite3.connect(uri, uri=True)
        try:
            return query(db)
        finally:
            db.close()

    def _select_packets(self, db, limit):
        ids = [r[0] for r in db.execute("SELECT id FROM cases WHERE task_id=? ORDER BY id", (self._task_id,))]
        if limit is not None and len(ids) > limit:
            step = len(ids) / limit
            ids = sorted({ids[min(len(ids) - 1, round((j + 1) * step) - 1)] for j in range(limit)})
        return list(_packets_of(db, ids))

    def spec_history(self) -> list[tuple[int, float, str]]:
        """(spec id, time applied, XML) of every spec this task used, oldest first."""
        with self._lock:
            return [tuple(r) for r in self._db.execute(
                "SELECT id, applied, xml FROM spec WHERE task_id=? ORDER BY id", (self._task_id,))]

    # ------------------------------------------------------------ export

    def export_csv(self, path) -> int:
        """Write every case to a CSV file (see `write_csv`); returns the number of rows."""
        with open(path, "w", newline="") as fh:
            return self.write_csv(fh)

    def write_csv(self, fh) -> int:
        """Every case, one row each: provenance, outcome, encoded features (numbers and strings as they
        are, vectors and point sets as JSON); returns the number of rows."""
        return write_csv(self, fh)


# a case's encoding: its staged row while a switch is being copied, else its own
_CASE_SELECT = ("SELECT id, kind, problem_xml, solution_xml, coalesce(s.problem, c.problem), "
                "coalesce(s.solution, c.solution), score, killed, success, source, level, session, created, reused "
                "FROM cases c LEFT JOIN staged s ON s.task_id=c.task_id AND s.case_id=c.id AND EXISTS "
                "(SELECT 1 FROM switched w WHERE w.task_id=c.task_id) WHERE c.task_id=?")


def _case(row) -> Case:
    cid, kind, p_xml, s_xml, p, s, score, killed, success, source, level, session, created, reused = row
    return Case(cid, kind, p_xml, s_xml, _decode_json(p), _decode_json(s), _outcome(score, killed, success),
                Provenance(source, level, session, created), reused)


def _text(packet) -> str:
    return packet.decode("utf-8") if isinstance(packet, bytes) else str(packet)
