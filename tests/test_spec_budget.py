"""A spec's XPaths under a time budget per packet (learner.budget): Check tries a spec on the stored
cases too, a too-costly XPath is refused at its spec:LINE:COL by Check and by Apply (which then changes
nothing), and teaching goes on while Apply works. Real packets of the bundled levels, a real library."""
from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from app.motion import MotionPlayer
from app.defaults import default_spec_path
from app.session import Session, Settings
from learner import budget
from learner.budget import Sample, encode_within_budget
from learner.core import Learner
from learner.extraction import Encoder
from learner.library import CaseLibrary
from learner.spec import SpecError, parse_spec
from robot.scene import default_scene
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.packets import parse_packet
from web_tablet.tablet import Tablet

SPEC = default_spec_path().read_text()


def nested(k: int) -> str:
    """`count(//*[count(//*[...]) > 0])`, k deep: ~n^k node visits on a packet of n elements."""
    expression = "count(//*)"
    for _ in range(k - 1):
        expression = f"count(//*[{expression} > 0])"
    return expression


COSTLY = nested(5)     # ~0.7 s of CPU on a 04-mixed state packet (31 elements), ~0.3 ms for 3 deep
RUNAWAY = nested(7)    # minutes: stopped by the wall-time watchdog


def with_extract(spec: str, old: str, new: str) -> tuple[str, int, int]:
    """`spec` with one <extract> replaced, and the line:col of that <extract> element."""
    at = spec.index(f"<extract>{old}</extract>")
    line, col = spec.count("\n", 0, at) + 1, at - spec.rfind("\n", 0, at)
    return spec.replace(f"<extract>{old}</extract>", f"<extract>{new}</extract>", 1), line, col


def shots(level_path, n: int):
    """n (state, touch) packet pairs of real shots set up on a level."""
    level = load_level(level_path)
    tablet = Tablet(level, 0)
    out = []
    for i in range(n):
        state = tablet.state_packet()
        start, end = tablet.screen.drag_for_launch(25 + 3 * i, 0.6 + 0.01 * i)
        touch, _ = tablet.touch(start, end, 0.0, 0.5, "teacher")
        tablet.load(level, 0)
        out.append((state, touch.packet))
    return out


def test_a_sound_spec_encodes_every_packet_as_in_process():
    pairs = shots(bundled_level_paths()[3], 5)
    ev = encode_within_budget(SPEC, "spec", [Sample(f"case {i}", p, s) for i, (p, s) in enumerate(pairs)])
    assert ev.ok and not ev.costly and len(ev.encoded) == 5
    encoder = Encoder(parse_spec(SPEC))
    for (problem, solution), (p, s) in zip(ev.encoded, pairs):
        assert problem == encoder.problem(p) and solution == encoder.solution(s)
    assert all(0 < c < budget.PACKET_BUDGET_S for c in ev.cpu_s)


@pytest.mark.parametrize("expression, how", [(COSTLY, ("ms of CPU", "still running after 1 s")),
                                             (RUNAWAY, ("still running after 1 s",))])
def test_a_too_costly_xpath_is_refused_at_its_line_and_column(expression, how):
    spec, line, col = with_extract(SPEC, "/state/@score", expression)
    (state, touch), = shots(bundled_level_paths()[3], 1)
    ev = encode_within_budget(spec, "spec", [Sample("case 7", state, touch)] * 3)
    assert ev.costly and len(ev.problems) == 1
    message = str(ev.problems[0])
    assert message.startswith(f"spec:{line}:{col}: problem feature 'score': XPath too costly (")
    assert any(h in message for h in how), message
    assert "case 7" in message and "budget of 20 ms per packet" in message


def test_a_feature_a_stored_packet_lacks_is_named_at_its_place():
    spec, line, col = with_extract(SPEC, "/state/@score", "floor(number(/state/tnts/tnt[1]/@x))")
    with_tnt, without = shots(bundled_level_paths()[3], 1)[0], shots(bundled_level_paths()[0], 1)[0]
    ev = encode_within_budget(spec, "spec", [Sample("case 1", *with_tnt), Sample("case 2", *without)])
    assert [str(p) for p in ev.problems] == [
        f"spec:{line}:{col}: problem feature 'score': extracts NaN (nothing there, or not a number) "
        "from case 2 problem packet"]


@pytest.fixture
def session(tmp_path):
    """A session on a library of demonstrations of 01-direct (no TNT), playing 04-mixed (with TNT)."""
    library = CaseLibrary(tmp_path / "lib.sqlite", "slingshot")
    learner = Learner(SPEC, library, auto_fit=False)
    for state, touch in shots(bundled_level_paths()[0], 6):
        learner.acquire(state, touch, {"source": "teacher"})
    s = Session([bundled_level_paths()[3]], learner, MotionPlayer(default_scene()),
                settings=Settings(turn_after_demo=False, ask_for_help=False), spec_text=SPEC)
    yield s
    s.close()
    library.close()


def applied(session, text) -> BaseException | None:
    """Apply `text` and wait for its outcome (the session's loop delivers it)."""
    done = []
    assert session.apply_spec(text, on_done=done.append) == []
    while not done:
        session.worker.wait_idle()
        session.tick(0.0)
    return done[0]


def test_check_tries_the_spec_on_the_stored_cases_not_only_the_current_packet(session):
    spec, line, col = with_extract(SPEC, "/state/@score", "floor(number(/state/tnts/tnt[1]/@x))")
    errors = session.check_spec(spec)   # the current packet (04-mixed) has a TNT; the stored ones do not
    assert len(errors) == 6 and all(e.startswith(f"spec:{line}:{col}: problem feature 'score': extracts NaN")
                                    for e in errors)
    assert {e.rsplit("from ", 1)[1] for e in errors} == {f"case {i} problem packet" for i in range(1, 7)}
    assert session.check_spec(SPEC) == []


def test_check_and_apply_refuse_a_too_costly_spec_and_change_nothing(session):
    spec, line, col = with_extract(SPEC, "/state/@score", COSTLY)
    (error,) = session.check_spec(spec)
    assert error.startswith(f"spec:{line}:{col}: ") and "too costly" in error
    history = session.learner.library.spec_history()
    active = session.learner.spec
    refused = applied(session, spec)
    assert isinstance(refused, SpecError) and refused.errors[0].startswith(f"spec:{line}:{col}: ")
    assert session.learner.spec is active and session.spec_text == SPEC
    assert session.learner.library.spec_history() == history


def test_a_demonstration_is_committed_while_apply_works_and_is_re_encoded_with_the_new_spec(session, monkeypatch):
    """Apply is held after its evaluation (a gate around the real one), a demonstration is taught and
    committed meanwhile; then Apply finishes and the new case has the new spec's encoding too."""
    gate, evaluated = threading.Event(), threading.Event()
    real = budget.encode_within_budget

    def held(*args, **kwargs):
        result = real(*args, **kwargs)
        evaluated.set()
        assert gate.wait(60)
        return result

    monkeypatch.setattr(budget, "encode_within_budget", held)
    fewer = SPEC.replace(SPEC[SPEC.index('<feature name="birdsLeft"'):SPEC.index("</feature>", SPEC.index(
        '<feature name="birdsLeft"')) + len("</feature>")], "", 1)
    assert "birdsLeft" not in fewer
    done = []
    assert session.apply_spec(fewer, on_done=done.append) == []
    assert evaluated.wait(60)
    committed = []
    session.subscribe(lambda topic, payload: committed.append(payload) if topic == "/learner/case_added" else None)
    state, touch = shots(bundled_level_paths()[3], 1)[0]
    with session.lock:
        session._acquire(state, touch, parse_packet(touch), None)   # as a teacher's release does
    deadline = time.monotonic() + 60
    while not committed:                    # the fast lane commits while the slow lane is held
        assert time.monotonic() < deadline, "no commit while Apply was held"
        session.tick(0.0)
        session.events.flush()
        time.sleep(0.01)
    assert not done, "Apply was still working when the demonstration was committed"
    gate.set()
    while not done:
        session.worker.wait_idle()
        session.tick(0.0)
    assert done == [None]
    cases = session.learner.library.cases("demonstration")
    assert len(cases) == 7 and all("birdsLeft" not in c.problem for c in cases)
    assert len(session.learner.library.store("demonstration")) == 7
