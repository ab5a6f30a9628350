"""What the case library committed that a killed session's recording did not receive.

A case is committed to SQLite on the learner thread, then announced to the recorder, which has it on
disk a few milliseconds later; a kill -9 in between leaves a committed case (or outcome) that the
recording never saw. Recovery closes that gap: it opens the library file named in the recording's
`learner` metadata and returns, as recording messages marked `"recovered": true`, every case and trial
of that task created during the session that the recording lacks, and every outcome the library holds
for a recorded case whose revision the recording lacks.

A case was created during the session when its provenance names the session (the recording's session
id, or that of a case the recording holds) and it is not in the starting library. No clock is compared,
so a step of the wall clock (NTP) cannot leave a case out. Only a case whose provenance names no session
(a library filled by other tools) falls back to time: after the session's start, at most `LATE_S` after
its last message.
"""
from __future__ import annotations

import calendar
import json
import time
from pathlib import Path

from recording.learner_state import LIBRARY_ATTACHMENT, outcome_dict

LATE_S = 10.0  # a dead process commits nothing: later cases belong to another session


def _start_s(recording) -> float:
    iso = recording.metadata_dict().get("session", {}).get("start_iso", "")
    try:
        return calendar.timegm(time.strptime(iso, "%Y-%m-%dT%H:%M:%SZ")) - 1.0
    except ValueError:
        return recording.messages[0].log_time / 1e9 - 1.0 if recording.messages else 0.0


def library_events(recording) -> tuple[list[tuple[str, int, dict]], str]:
    """(missing messages as (topic, log time ns, payload), what was consulted); no library, no messages."""
    meta = recording.metadata_dict().get("learner", {})
    path, task = meta.get("library", ""), meta.get("task", "")
    if not path or not task or not Path(path).is_file():
        return [], f"no library file to reconcile with ({path or 'none named'})"
    from learner.library import CaseLibrary

    start_ids = {row["id"] for row in json.loads(recording.attachment(LIBRARY_ATTACHMENT) or b"[]")}
    recorded: set[int] = set()
    revised: set[int] = set()
    sessions = {recording.metadata_dict().get("session", {}).get("session_id", "")}
    last = recording.messages[-1].log_time if recording.messages else 0
    for m in recording.log_messages({"/learner/case_added", "/learner/trial", "/learner/case_revised"}):
        p = m.payload
        if m.topic == "/learner/case_revised":
            revised.add(p["case_id"])
        else:
            recorded.add(p.get("case_id", p.get("trial_id")))
            sessions.add((p.get("provenance") or {}).get("session", ""))
    sessions.discard("")
    lo, hi = _start_s(recording), last / 1e9 + LATE_S

    def of_session(c) -> bool:
        if c.provenance.session:
            return c.provenance.session in sessions
        return lo <= c.provenance.time <= hi

    library = CaseLibrary(path, task)
    try:
        if library.spec is None:
            return [], f"{path}: task {task!r} has no spec there"
        cases = library.cases(kind=None)
    finally:
        library.close()
    events = []
    size = sum(1 for c in cases if c.kind == "demonstration" and (c.id in start_ids or c.id in recorded))
    for c in cases:  # in commit order, each after the recording's last message (a nanosecond apart)
        new = c.id not in recorded and c.id not in start_ids and of_session(c)
        t = last + len(events) + 1
        prov = vars(c.provenance)
        outcome = outcome_dict(c.outcome)
        if new and c.kind == "demonstration":
            size += 1
            events.append(("/learner/case_added", t, {
                "case_id": c.id, "library_size": size, "state_xml": c.problem_xml, "touch_xml": c.solution_xml,
                "provenance": prov, "problem": c.problem, "solution": c.solution, "recovered": True}))
        elif new:
            events.append(("/learner/trial", t, {
                "trial_id": c.id, "state_xml": c.problem_xml, "touch_xml": c.solution_xml, "provenance": prov,
                "outcome": outcome or {"score": None}, "reused": c.reused, "recovered": True}))
        if c.kind == "demonstration" and outcome is not None and c.id not in revised and (new or c.id in recorded):
            events.append(("/learner/case_revised", t + 1, {"case_id": c.id, "outcome": outcome,
                                                             "recovered": True}))
    return events, f"{path} task {task!r}: {len(events)} library events the recording lacked"
