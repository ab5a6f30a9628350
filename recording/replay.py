"""`teachpad replay`: rebuild a session's case library and learner from its recording alone.

The recording holds everything the learner was given, in the order it was given: the spec in force at
start (attachment `feature_spec.xml`), the library's cases at start (attachment `library_start.json`,
when the session opened a library that already had cases), the learner settings (metadata `learner`),
then every spec applied, strategy change, committed case (both raw packets and provenance), revision,
trial, retrieval, weight fit and library clear. Replay feeds them, in order, through the same
`learner.core.Learner` into a fresh library, so case ids, encodings and outcomes come out the same. It
checks as it goes: each case's id and encoding against the recorded ones, each retrieval's case ids and
distances, and each recorded weight fit against a fit of the replayed learner. `verify()` compares the
result with a library file case by case.

What makes that exact: a retrieval records the seed that broke its ties and the number of the fit that
answered it; a fit records how many demonstrations and trials it saw (the first n: cases are only ever
appended). The session ran its fits beside its retrievals, so the recording may list a fit before a
retrieval that still used the model before it, or after one that already used it; replay makes each
fit when the next retrieval needs it (`_Fits`), on the cases it saw. Only the outcomes a fit read are
not recorded with it: a revision that landed while a `reuse-outcome` fit ran makes that refit differ,
and replay reports it.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from learner.core import Learner
from learner.library import Case, CaseLibrary, Provenance
from learner.outcome import Outcome
from learner.spec import SpecError, parse_spec
from recording.learner_state import LIBRARY_ATTACHMENT, SPEC_ATTACHMENT
from recording.reader import LogError, read_log

CLEAR_EVENT = ("library", "clear")  # /session/event {"event": "library", "details": {"action": "clear"}}
SWITCH_ACTIONS = ("new", "open")
WEIGHT_TOLERANCE = 1e-9
REPLAYED_TOPICS = {"/learner/spec", "/learner/case_added", "/learner/case_revised", "/learner/trial",
                   "/learner/retrieval", "/learner/weights", "/session/mode", "/session/event"}


class ReplayError(ValueError):
    """The recording cannot be replayed (no spec, a packet the recorded spec cannot encode, ...)."""


def _outcome(d: dict | None) -> Outcome | None:
    """An Outcome from a recorded outcome (the learner's field names, or the shot result's)."""
    if not d:
        return None
    score = d.get("score", d.get("score_gained"))
    if score is None:
        return None
    return Outcome(float(score), int(d.get("killed", d.get("pigs_killed")) or 0), bool(d.get("success")))


# ---- replay -------------------------------------------------------------------------------------

@dataclass
class ReplayResult:
    learner: Learner
    specs: int = 0
    start_cases: int = 0
    demonstrations: int = 0
    trials: int = 0
    revisions: int = 0
    retrievals: int = 0
    strategy_changes: int = 0
    clears: int = 0
    fits: int = 0
    fits_checked: int = 0
    mismatches: list[str] = field(default_factory=list)

    @property
    def library(self) -> CaseLibrary:
        return self.learner.library

    def as_dict(self) -> dict:
        return {"library": str(self.library.path), "task": self.library.task, "specs": self.specs,
                "start_cases": self.start_cases, "demonstrations": self.demonstrations, "trials": self.trials,
                "revisions": self.revisions, "retrievals": self.retrievals,
                "strategy_changes": self.strategy_changes, "clears": self.clears, "fits": self.fits,
                "fits_checked": self.fits_checked, "cases_in_library": len(self.library),
                "trials_in_library": self.library.count("trial"), "strategy": self.learner.strategy,
                "k": self.learner.k, "weights": self.learner.weights, "mismatches": self.mismatches}


def _same(a, b) -> bool:
    """Equal as JSON values (tuples and lists alike: the recording went through JSON)."""
    return json.loads(json.dumps(a)) == json.loads(json.dumps(b))


def _initial_spec(recording) -> str:
    data = recording.attachment(SPEC_ATTACHMENT)
    if data is not None:
        return data.decode("utf-8")
    for m in recording.log_messages({"/learner/spec"}):
        return m.payload["xml"]
    raise ReplayError(f"{recording.path}: no {SPEC_ATTACHMENT} attachment and no /learner/spec message: "
                      "the recording names no feature spec")


def _settings(recording) -> dict:
    meta = dict(recording.metadata_dict().get("learner", {}))
    for m in recording.log_messages({"/session/mode"}):  # older or partial metadata: the first mode
        meta.setdefault("strategy", m.payload.get("strategy"))
        meta.setdefault("k", m.payload.get("k"))
        break
    return meta


def replay(recording, library_path: str | os.PathLike = ":memory:") -> ReplayResult:
    """Rebuild the learner of `recording` with its library at `library_path` (a new file, or one that
    holds no cases of the task)."""
    try:
        spec = parse_spec(_initial_spec(recording), source=f"{recording.path}:{SPEC_ATTACHMENT}")
    except SpecError as e:
        raise ReplayError(f"{recording.path}: the recorded spec does not parse: {e}") from e
    meta = _settings(recording)
    library = CaseLibrary(library_path, meta.get("task") or spec.name)
    if library.count(None) > 0:
        n = library.count(None)
        library.close()
        raise ReplayError(f"{library_path}: already holds {n} cases of task {library.task!r}; "
                          "replay into a new file")
    ids: dict[int, int] = {}  # recorded case id -> replayed id (equal unless something went wrong)
    try:
        start = _load_start_cases(recording, library, spec, ids)
        learner = Learner(spec, library, strategy=meta.get("strategy") or None,
                          k=int(meta["k"]) if meta.get("k") else None, seed=int(meta.get("seed") or 0),
                          auto_fit=str(meta.get("auto_fit", "false")).lower() == "true")
    except (ValueError, KeyError, TypeError) as e:
        library.close()
        raise ReplayError(f"{recording.path}: cannot rebuild the learner: {e}") from e
    result = ReplayResult(learner, start_cases=start)
    messages = [(f"{recording.path}: {m.topic} #{m.sequence}", m.topic, m.payload)
                for m in recording.log_messages(REPLAYED_TOPICS)]
    fits = _Fits(result, messages)
    where = str(recording.path)
    try:
        for i, (where, topic, p) in enumerate(messages):
            if i in fits.made:
                continue
            if topic == "/learner/weights" and "fit" in p:
                fits.pending.append(i)  # made when a retrieval needs it, or before the next boundary
                continue
            if fits.boundary(topic, p):
                fits.make_pending()
            if topic == "/learner/retrieval" and "fit" in p:
                fits.through(p["fit"], i)
            _apply(result, topic, p, ids, where)
        fits.make_pending()
    except (SpecError, ValueError, KeyError, TypeError) as e:
        library.close()
        raise ReplayError(f"{where}: {e}") from e
    return result


class _Fits:
    """The recorded fits, made again in the order the session made them (see the module doc)."""

    def __init__(self, result: ReplayResult, messages: list):
        self.result, self.messages = result, messages
        self.pending: list[int] = []  # weights messages met, not yet made
        self.made: set[int] = set()   # weights messages made ahead of their place

    def boundary(self, topic: str, p: dict) -> bool:
        """Does this message start another retriever or library (after which older fits cannot wait)?"""
        learner = self.result.learner
        if topic == "/learner/spec":
            return True
        if topic == "/session/mode":
            return (p.get("strategy") or learner.strategy, p.get("k") or learner.k) != (learner.strategy, learner.k)
        return topic == "/session/event" and p.get("event") == CLEAR_EVENT[0]

    def make_pending(self) -> None:
        while self.pending:
            self._make(self.pending.pop(0))

    def through(self, number: int, at: int) -> None:
        """Make the recorded fits up to fit `number`: those met, then those further on (up to a boundary)."""
        retriever = self.result.learner.retriever
        while retriever.fits < number and self.pending:
            self._make(self.pending.pop(0))
        for j in range(at + 1, len(self.messages)):
            if retriever.fits >= number:
                return
            _, topic, p = self.messages[j]
            if self.boundary(topic, p):
                return
            if topic == "/learner/weights" and "fit" in p and j not in self.made:
                self.made.add(j)
                self._make(j)

    def _make(self, j: int) -> None:
        where, _, p = self.messages[j]
        fit = self.result.learner.fit(p.get("n_cases"), p.get("n_trials"))
        self.result.fits += 1
        if fit.number != p["fit"]:
            self.result.mismatches.append(f"{where}: replayed fit {fit.number}, recorded fit {p['fit']}")
        _check_weights(self.result, fit.weights, p["weights"], where)


def _load_start_cases(recording, library: CaseLibrary, spec, ids: dict) -> int:
    data = recording.attachment(LIBRARY_ATTACHMENT)
    if data is None:
        return 0
    library.reencode(spec)
    rows = json.loads(data)
    for row in rows:
        cid = library.add_case(row["problem_xml"], row["solution_xml"], _outcome(row.get("outcome")),
                               Provenance.of(row.get("provenance")), row["kind"], ids.get(row.get("reused"),
                                                                                          row.get("reused")))
        ids[row["id"]] = cid
    return len(rows)


def _apply(result: ReplayResult, topic: str, p: dict, ids: dict, where: str) -> None:
    learner = result.learner
    if topic == "/learner/spec":
        learner.apply_spec(parse_spec(p["xml"], source=where))
        result.specs += 1
    elif topic == "/session/mode":
        strategy, k = p.get("strategy") or learner.strategy, p.get("k") or learner.k
        if (strategy, k) != (learner.strategy, learner.k):
            learner.use_strategy(strategy, k)
            result.strategy_changes += 1
    elif topic == "/learner/case_added":
        cid = learner.acquire(p["state_xml"], p["touch_xml"], p.get("provenance"))
        ids[p["case_id"]] = cid
        result.demonstrations += 1
        _check_case(result, learner.library.case(cid), p, where)
    elif topic == "/learner/case_revised":
        outcome = _outcome(p["outcome"])
        if outcome is None:
            raise ValueError("the recorded outcome has no score")
        learner.revise(ids.get(p["case_id"], p["case_id"]), outcome)
        result.revisions += 1
    elif topic == "/learner/trial":
        outcome = _outcome(p.get("outcome"))
        reused = p.get("reused", (p.get("retrieved") or [None])[0])
        cid = learner.record_trial(p["state_xml"], p["touch_xml"], outcome, ids.get(reused, reused),
                                   p.get("provenance"))
        result.trials += 1
        if p.get("trial_id") is not None:
            ids[p["trial_id"]] = cid
            _check_id(result, cid, p["trial_id"], where)
    elif topic == "/learner/retrieval" and p.get("state_xml"):
        r = learner.retrieve(p["state_xml"], p.get("k"), seed=p.get("seed"))
        result.retrievals += 1
        recorded = [ids.get(i, i) for i in p["case_ids"]]
        if list(r.case_ids) != recorded:
            result.mismatches.append(f"{where}: retrieves {list(r.case_ids)}, recorded {recorded}")
        elif not _close(r.distances, p["distances"]):
            result.mismatches.append(f"{where}: distances {list(r.distances)}, recorded {p['distances']}")
        elif p.get("confidence") is not None and not _close([r.confidence], [p["confidence"]]):
            result.mismatches.append(f"{where}: confidence {r.confidence}, recorded {p['confidence']}")
        if "fit" in p and r.fit != p["fit"]:
            result.mismatches.append(f"{where}: answered by fit {r.fit}, recorded fit {p['fit']}")
    elif topic == "/learner/weights":  # a recording whose fits do not say what they saw: fit now
        learner.fit()
        result.fits += 1
        _check_weights(result, learner.weights, p["weights"], where)
    elif topic == "/session/event" and p.get("event") == CLEAR_EVENT[0]:
        action = (p.get("details") or {}).get("action")
        if action == CLEAR_EVENT[1]:
            learner.library.clear()
            learner.fit()
            result.clears += 1
        elif action in SWITCH_ACTIONS:  # the cases that follow went to another library file
            result.mismatches.append(f"{where}: the session switched to library "
                                     f"{(p.get('details') or {}).get('path')!r} ({action}); replay keeps one library")


def _close(got, recorded) -> bool:
    """Equal distances (a null was a non-finite distance; JSON holds no NaN)."""
    return len(got) == len(recorded) and all(
        (r is None and not math.isfinite(g)) or (r is not None and math.isclose(g, r, rel_tol=0, abs_tol=WEIGHT_TOLERANCE))
        for g, r in zip(got, recorded))


def _check_id(result: ReplayResult, got: int, recorded: int, where: str) -> None:
    if got != recorded:
        result.mismatches.append(f"{where}: replayed id {got}, recorded {recorded}")


def _check_case(result: ReplayResult, case: Case, p: dict, where: str) -> None:
    _check_id(result, case.id, p["case_id"], where)
    for part in ("problem", "solution"):
        if part in p and not _same(getattr(case, part), p[part]):
            result.mismatches.append(f"{where}: case {case.id} {part} encodes to {getattr(case, part)}, "
                                     f"recorded {p[part]}")


def _check_weights(result: ReplayResult, got: dict, recorded: dict, where: str) -> None:
    result.fits_checked += 1
    for name, w in recorded.items():
        g = got.get(name)
        if g is None or w is None or not math.isclose(float(g), float(w), rel_tol=0, abs_tol=WEIGHT_TOLERANCE):
            result.mismatches.append(f"{where}: weight {name} refits to {g}, recorded {w}")


# ---- verification against a library file --------------------------------------------------------

CASE_FIELDS = ("kind", "problem_xml", "solution_xml", "problem", "solution", "outcome", "provenance", "reused")


def verify(library: CaseLibrary, reference: str | os.PathLike) -> list[str]:
    """Differences between `library` and the same task in the library file `reference` (empty: same)."""
    if not Path(reference).is_file():
        return [f"{reference}: no such library file"]
    ref = CaseLibrary(reference, library.task)
    try:
        if ref.spec is None:
            return [f"{reference}: task {library.task!r} has no spec there (not this session's library?)"]
        problems = []
        if ref.spec != library.spec:
            problems.append(f"{reference}: the spec in force differs from the replayed one")
        mine = {c.id: c for c in library.cases(kind=None)}
        theirs = {c.id: c for c in ref.cases(kind=None)}
        for cid in sorted(set(mine) | set(theirs)):
            a, b = mine.get(cid), theirs.get(cid)
            if a is None or b is None:
                problems.append(f"case {cid}: only in {'the replay' if b is None else reference}")
                continue
            for attr in CASE_FIELDS:
                x, y = getattr(a, attr), getattr(b, attr)
                if not (_same(x, y) if isinstance(x, (dict, list, tuple)) else x == y):
                    problems.append(f"case {cid}: {attr} differs: replay {x!r}, {reference} {y!r}")
        return problems
    finally:
        ref.close()


# ---- command line -------------------------------------------------------------------------------

def register(sub) -> None:
    p = sub.add_parser("replay", help="rebuild the case library and learner from a session recording")
    p.add_argument("log", type=Path, help="the .mcap file (an unfinished one is read as far as it is intact)")
    p.add_argument("--library", type=Path, help="write the rebuilt library to this new SQLite file")
    p.add_argument("--verify", type=Path, metavar="LIBRARY", help="compare the rebuilt library with this file")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def run(args) -> int:

    if args.library is not None and args.library.exists():
        print(f"teachpad replay: {args.library} exists already; give a new file")
        return 2
    try:
        recording = read_log(args.log)
        result = replay(recording, args.library or ":memory:")
    except (LogError, ReplayError) as e:
        print(f"teachpad replay: {e}")
        return 2
    try:
        differences = verify(result.library, args.verify) if args.verify else []
        report = {**result.as_dict(), "log": str(args.log), "log_problems": recording.problems,
                  "verify": str(args.verify or ""), "differences": differences}
    finally:
        result.library.close()
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(_describe(report, args))
    return 1 if result.mismatches or differences else 0


def _describe(r: dict, args) -> str:
    lines = [f"{r['log']}: task {r['task']!r}: {r['start_cases']} cases at start, {r['demonstrations']} "
             f"demonstrations, {r['trials']} trials, {r['revisions']} revisions, {r['specs']} specs applied, "
             f"{r['strategy_changes']} strategy changes, {r['clears']} clears",
             f"  learner: {r['strategy']} k={r['k']}; {r['fits_checked']} recorded fits re-checked, "
             f"{r['retrievals']} retrievals re-run; weights "
             + ", ".join(f"{k}={v:.4f}" for k, v in r["weights"].items()),
             f"  library: {r['cases_in_library']} cases, {r['trials_in_library']} trials"
             + (f" -> {args.library}" if args.library else " (in memory; --library FILE keeps it)")]
    lines += [f"  log problem: {p}" for p in r["log_problems"]]
    lines += [f"  mismatch: {m}" for m in r["mismatches"]]
    if args.verify:
        d = r["differences"]
        lines.append(f"  verify against {args.verify}: " + ("identical" if not d else f"{len(d)} differences"))
        lines += [f"    {x}" for x in d[:20]]
    if not r["mismatches"] and not r.get("differences"):
        lines.append("  replay matches the recording")
    return "\n".join(lines)
