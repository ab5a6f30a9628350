"""The turn phases move only along app.turns.TRANSITIONS."""
import types

import pytest

from app import turns


def test_every_listed_transition_is_taken_and_no_other():
    for start in turns.PHASES:
        for to in turns.PHASES:
            s = types.SimpleNamespace(phase=start)
            if to == start or to in turns.TRANSITIONS[start]:
                turns.go(s, to)
                assert s.phase == to
            else:
                with pytest.raises(turns.TurnError, match=f"{start!r} cannot become {to!r}"):
                    turns.go(s, to)
                assert s.phase == start   # a refused move changes nothing


def test_a_decided_level_is_left_only_by_a_new_level():
    s = types.SimpleNamespace(phase="over")
    with pytest.raises(turns.TurnError):
        turns.go(s, "thinking")
    turns.reset(s)
    assert s.phase == "teacher"
