"""A case row's stored values: the kinds of case, the features as JSON and the outcome from its columns.
It owns only these conversions (shared by learner.library and learner.reencode) and must not touch the
database or the stores."""
from __future__ import annotations

import json

from learner.outcome import Outcome

KINDS = ("demonstration", "trial")


def _json_default(value):
    raise TypeError(f"cannot store {type(value).__name__}")


def _encode_json(values: dict) -> str:
    return json.dumps(values, separators=(",", ":"), default=_json_default)


def _decode_json(text: str) -> dict:
    # tuples come back as lists; Column.append takes either
    return json.loads(text)


def _outcome(score, killed, success) -> Outcome | None:
    """A case's outcome from its row (NULL score: not revised yet)."""
    return None if score is None else Outcome(score, killed or 0, bool(success))
