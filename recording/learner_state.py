"""What a recording holds of the learner, as the writer puts it and replay and recovery read it.

The learner settings (metadata `learner`: what a fresh `Learner` needs to behave the same), the spec in
force at start (attachment `SPEC_ATTACHMENT`), the library's cases at start (attachment
`LIBRARY_ATTACHMENT`), outcomes in the recorded field names, and library events completed with what the
library stored for them (`as_stored`), so the recording holds exactly what replay must reproduce.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from learner.core import Learner
    from learner.library import CaseLibrary
    from learner.outcome import Outcome

SPEC_ATTACHMENT = "feature_spec.xml"
LIBRARY_ATTACHMENT = "library_start.json"


def learner_metadata(learner: Learner) -> dict[str, str]:
    """The `learner` metadata of a recording: what a fresh `Learner` needs to behave the same."""
    return {"task": learner.library.task, "library": str(Path(learner.library.path).resolve())
            if str(learner.library.path) != ":memory:" else "", "strategy": learner.strategy, "k": str(learner.k),
            "seed": str(learner.seed), "auto_fit": str(bool(learner.auto_fit)).lower(),
            "spec_name": learner.spec.name}


def library_snapshot(library: CaseLibrary) -> bytes | None:
    """The library's cases as JSON (packets, outcome, provenance, kind, reused), or None when empty."""
    cases = library.cases(kind=None)
    if not cases:
        return None
    return json.dumps([{"id": c.id, "kind": c.kind, "problem_xml": c.problem_xml, "solution_xml": c.solution_xml,
                        "outcome": outcome_dict(c.outcome), "provenance": vars(c.provenance),
                        "reused": c.reused} for c in cases]).encode()


def outcome_dict(o: Outcome | None) -> dict | None:
    """An outcome as recorded (the learner's field names, and the log score for plots)."""
    return None if o is None else {"score": o.score, "killed": o.killed, "success": o.success,
                                   "log_score": o.log_score}


def as_stored(library: CaseLibrary, topic: str, payload: dict) -> dict:
    """`payload` of a library event with what the library stored for it (provenance, encoding,
    outcome, reused), so the recording holds exactly what replay must reproduce."""
    if topic == "/learner/case_added":
        c = library.case(payload["case_id"])
        return {**payload, "provenance": vars(c.provenance), "problem": c.problem, "solution": c.solution}
    if topic == "/learner/trial" and payload.get("trial_id") is not None:
        c = library.case(payload["trial_id"])
        return {**payload, "provenance": vars(c.provenance), "outcome": outcome_dict(c.outcome) or {"score": None},
                "reused": c.reused}
    if topic == "/learner/case_revised":
        c = library.case(payload["case_id"])
        return {**payload, "outcome": outcome_dict(c.outcome) or payload["outcome"]}
    return payload
