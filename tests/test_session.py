"""The session's turn-taking, driven tick by tick (no server): the real game, learner and Darwin."""
from __future__ import annotations

import pytest

from app.motion import MotionPlayer
from app.defaults import default_spec_path
from app.session import Session, Settings, pulled_bird_px
from learner.core import Learner
from learner.library import CaseLibrary
from robot.scene import default_scene
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import DRAG_RADIUS_PX

DT = 1 / 30


@pytest.fixture
def make_session(tmp_path):
    made = []

    def make(level=3, **settings):
        spec = default_spec_path().read_text()
        learner = Learner(spec, CaseLibrary(tmp_path / f"lib{len(made)}.sqlite", "slingshot"), auto_fit=False)
        s = Session(bundled_level_paths(), learner, MotionPlayer(default_scene()),
                    settings=Settings(**settings), spec_text=spec)
        s.load_level(level)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def run_until(s: Session, cond, seconds=60.0):
    """Tick the session (in session time, not wall time) until `cond()`; the learner's jobs are waited
    for between ticks so the outcome does not depend on the machine's speed."""
    for _ in range(int(seconds / DT)):
        if cond():
            return
        s.worker.wait_idle()
        s.tick(DT)
    raise AssertionError(f"not reached in {seconds} s of session time: phase {s.phase}, {s.last_error}")


def demonstrate(s: Session, pull=(-85.0, 40.0)):
    bx, by = s.tablet.screen.bird_px()
    assert s.teacher_drag_start((bx, by))
    s.teacher_drag_move((bx + pull[0] / 2, by + pull[1] / 2))
    return s.teacher_drag_end((bx + pull[0], by + pull[1]))


def cases(s):
    return s.learner.library.count("demonstration")


def test_a_demonstration_becomes_a_case_with_its_outcome(make_session):
    s = make_session(turn_after_demo=False)
    state_before = s._last_state_xml
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and s.worker.wait_idle())
    (case,) = s.learner.library.cases("demonstration")
    assert case.problem_xml == state_before and 'source="teacher"' in case.solution_xml
    assert case.outcome is not None and case.provenance.source == "teacher"


def test_a_drag_away_from_the_bird_does_nothing(make_session):
    s = make_session()
    bx, by = s.tablet.screen.bird_px()
    assert not s.teacher_drag_start((bx + 200, by - 200))
    assert s.teacher_drag_end((bx + 100, by)) is None
    assert s.phase == "teacher" and s.tablet.game.phase == "aiming"


def test_darwin_asks_for_help_when_unsure(make_session):
    s = make_session(turn_after_demo=False, ask_for_help=True, help_threshold=-1.0)  # never sure enough
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and cases(s) == 1 and s.worker.wait_idle())
    seen = []
    s.subscribe(lambda topic, payload: seen.append((topic, payload)))
    s.start_darwin_turn()
    run_until(s, lambda: s.phase == "teacher")
    s.events.flush()
    assert s.tablet.game.attempt == 1, "he must not shoot"
    help_events = [p for t, p in seen if t == "/session/event" and p["event"] == "help"]
    assert help_events and "predicted error" in help_events[0]["details"]["why"]
    assert [p["event"] for t, p in seen if t == "/robot/behavior"][-1] == "ask_help"


@pytest.mark.parametrize("ask_for_help", [True, False])
def test_he_asks_for_help_with_an_empty_library(make_session, ask_for_help):
    """With nothing to retrieve he cannot play, whether or not he asks when merely unsure."""
    s = make_session(ask_for_help=ask_for_help)
    seen = []
    s.subscribe(lambda topic, payload: seen.append((topic, payload)))
    s.start_darwin_turn()
    run_until(s, lambda: s.phase == "teacher")
    s.events.flush()
    assert s.tablet.game.attempt == 0
    (help_event,) = [p for t, p in seen if t == "/session/event" and p["event"] == "help"]
    assert "no cases" in help_event["details"]["why"]
    assert [p["event"] for t, p in seen if t == "/robot/behavior"] == ["ask_help"]


def test_together_mode_alternates(make_session):
    s = make_session(ask_for_help=False)
    s.set_mode("together")
    demonstrate(s)
    run_until(s, lambda: s.phase == "moving", 30)          # his turn follows the teacher's shot
    run_until(s, lambda: s.phase == "teacher", 60)         # then the teacher's again, and it stays his
    run_until(s, lambda: s.learner.library.count("trial") == 1 and s.worker.wait_idle(), 5)
    for _ in range(90):
        s.tick(DT)
    assert s.phase == "teacher" and s.tablet.game.attempt == 2


def test_darwin_plays_alone(make_session):
    s = make_session(ask_for_help=False)
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and cases(s) == 1, 30)
    s.set_mode("darwin")
    run_until(s, lambda: s.learner.library.count("trial") >= 2, 120)
    (case,) = s.learner.library.cases("demonstration")
    trials = s.learner.library.cases("trial")
    assert len(trials) >= 2
    for trial in trials:
        assert trial.provenance.source == "robot" and trial.outcome is not None, trial.id
        assert trial.reused == case.id and 'source="robot"' in trial.solution_xml, trial.id


def test_pulled_bird_follows_the_finger_up_to_a_full_pull(make_session):
    screen = make_session().tablet.screen
    bx, by = screen.bird_px()
    assert pulled_bird_px(screen, (bx - 30, by + 10)) == (bx - 30, by + 10)
    far = pulled_bird_px(screen, (bx - 1000, by))
    assert abs((bx - far[0]) - DRAG_RADIUS_PX) < 1e-9 and far[1] == by


def test_unknown_mode_is_refused(make_session):
    s = make_session()
    with pytest.raises(ValueError, match="mode must be one of"):
        s.set_mode("chess")
    assert s.mode == "teach"


def test_a_bad_level_file_keeps_the_current_level(make_session, tmp_path):
    s = make_session(level=1)
    bad = tmp_path / "broken.xml"
    bad.write_text("<Level><Camera x='0' y='0'></Level>")
    s.levels.append(bad)
    before = s.tablet.level
    s.load_level(len(s.levels) - 1)
    assert s.tablet.level is before and s.level_index == 1
    assert s.last_error.startswith("level: ") and "broken.xml" in s.last_error


def test_published_outcomes_carry_the_learners_fields(make_session):
    s = make_session(ask_for_help=False)
    seen = []
    s.subscribe(lambda topic, payload: seen.append((topic, payload)))
    demonstrate(s)
    run_until(s, lambda: s.learner.library.count("trial") == 1 and s.phase == "teacher" and s.worker.wait_idle())
    s.events.flush()
    (case,) = s.learner.library.cases("demonstration")
    (trial,) = s.learner.library.cases("trial")
    revised = [p["outcome"] for t, p in seen if t == "/learner/case_revised"]
    trials = [p["outcome"] for t, p in seen if t == "/learner/trial"]
    for published, stored in ((revised[0], case.outcome), (trials[0], trial.outcome)):
        assert published == {"score": stored.score, "killed": stored.killed, "success": stored.success,
                             "log_score": stored.log_score}


def test_close_announces_jobs_that_finished_unannounced(make_session):
    s = make_session(turn_after_demo=False)
    seen = []
    s.subscribe(lambda topic, payload: seen.append(topic))
    demonstrate(s)
    assert s.worker.wait_idle()   # the case is committed, but no tick has announced it yet
    s.close()
    assert "/learner/case_added" in seen


def test_his_turn_after_a_gesture_starts_and_ends_in_a_natural_pose(make_session):
    """His reaction's gesture plays out before his turn, his thinking gesture before his arm moves,
    and the touch returns to that gesture's rest (sitting, looking straight at the tablet), never to a
    pose frozen mid-nod or mid-cheer."""
    s = make_session(ask_for_help=False)
    demonstrate(s)
    run_until(s, lambda: s.body._gesture is not None, 30)   # he reacts to the teacher's shot
    reaction = s.body._gesture
    run_until(s, lambda: s.phase == "thinking", 30)
    assert s.body._gesture is not reaction and s.body._gesture.name == "ponder"
    assert s.thought(), "a thought bubble while he thinks"
    thinking = s.body._gesture
    run_until(s, lambda: s.phase == "moving", 30)
    run_until(s, lambda: s.body.finger_on_screen() or s.body._gesture is None, 30)
    assert s.body._gesture is None, "the touch must not cut his gesture short"
    run_until(s, lambda: s.body._traj is None, 60)             # the touch is over, his arm is back
    assert s.body.joints() == pytest.approx(thinking.poses[-1], abs=1e-6)


def test_a_refused_drag_says_why(make_session):
    """Drags that start off the bird, while a bird flies, or pull too little are not dropped silently."""
    s = make_session(turn_after_demo=False)
    bx, by = s.tablet.screen.bird_px()
    assert s.hint() == "Drag the bird back and let go"
    assert not s.teacher_drag_start((bx + 200, by - 200))
    s.teacher_drag_end((bx + 100, by))
    assert s.notice() == "Start the drag on the bird" and s.frame().game.notice == s.notice()
    assert s.teacher_drag_start((bx, by))
    assert s.teacher_drag_end((bx - 2, by)) is not None          # the tablet reads it as too short
    assert s.notice() == "Pull the bird further back"
    assert s.tablet.game.attempt == 0
    demonstrate(s)
    assert not s.hint() and not s.notice(), "the hint and the refusal go with the first shot"
    assert not s.teacher_drag_start((bx, by))
    assert s.notice() == "Wait until the bird has landed"
    for _ in range(int(4.0 / DT)):
        s.tick(DT)
    assert not s.notice(), "a refusal shows for a few seconds only"
    assert any("drag refused: Start the drag on the bird" in text for _, _, text in s.history.conversation)


def test_his_turn_gives_two_seconds_to_interrupt_and_he_thinks_visibly(make_session):
    """From 'his turn' to his finger on the screen: at least two seconds of session time, the first of
    them thinking (a thought bubble, his head on the tablet)."""
    s = make_session(turn_after_demo=False, ask_for_help=False)
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming" and s.worker.wait_idle())
    s.start_darwin_turn()
    started = s.now
    assert s.phase == "thinking" and s.frame().thought
    assert "touch to stop him" in s.turn_status()
    run_until(s, lambda: s.phase != "thinking", 10)
    assert s.now - started >= 1.0, "he thinks visibly before reaching"
    run_until(s, lambda: s.body.finger_on_screen(), 10)
    assert s.now - started >= 2.0
    frame = s.frame()
    assert frame.finger_on_screen and not frame.thought


def test_darwin_plays_mode_never_says_your_turn(make_session):
    s = make_session(ask_for_help=False)
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming")
    s.set_mode("darwin")
    seen = set()
    for _ in range(int(20 / DT)):
        seen.add(s.status())
        s.worker.wait_idle()
        s.tick(DT)
    assert not any("your turn" in text for text in seen), seen
    assert "Darwin plays - Darwin is thinking - touch to stop him" in seen


def test_lines_follow_each_other_and_stay_long_enough_to_read(make_session):
    s = make_session()
    s.say("Got it.")
    s.say("Can you teach me this one, please?")
    assert s.speech() == "Got it."                          # the second waits its turn
    for _ in range(int(2.6 / DT)):
        s.tick(DT)
    assert s.speech() == "Can you teach me this one, please?"
    for _ in range(int(3.9 / DT)):
        s.tick(DT)
    assert s.speech(), "a line stays up long enough to read"
    for _ in range(int(1.0 / DT)):
        s.tick(DT)
    assert s.speech() == ""


def test_clearing_the_library_while_his_bird_flies_leaves_no_error(make_session):
    s = make_session(turn_after_demo=False, ask_for_help=False)
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming" and s.worker.wait_idle())
    s.start_darwin_turn()
    run_until(s, lambda: s.phase == "flying", 20)
    s.library_action("clear")
    run_until(s, lambda: s.phase == "teacher" and s.worker.wait_idle(), 30)
    run_until(s, lambda: s.worker.wait_idle() and not s.worker.drain(), 5)
    assert s.last_error == "" and s.learner.library.count(None) == 0
    assert any("not kept as a trial" in text for _, _, text in s.history.conversation)


def test_his_shot_with_points_but_no_pig_is_not_a_success(make_session):
    s = make_session()
    seen = []
    s.subscribe(lambda topic, payload: seen.append(payload) if topic == "/robot/behavior" else None)
    result = type("R", (), {"won": False, "lost": False, "pigs_killed": 0, "score_gained": 430})()
    s._react(result, "trial")
    s.events.flush()
    assert seen[-1]["event"] == "robot_hit" and "I did it" not in seen[-1]["speech"]


def test_the_last_path_is_drawn_faded_only_while_aiming(make_session):
    s = make_session(turn_after_demo=False)
    demonstrate(s)
    s.tick(DT)
    flying = s.frame().game
    assert flying.trajectory and not flying.previous_path
    run_until(s, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming")
    aiming = s.frame().game
    assert aiming.trajectory == [] and len(aiming.previous_path) >= 2


def test_a_drag_begun_while_his_finger_pulls_still_stops_him(make_session):
    """His finger is on the screen, the bird not yet let go: a drag on the bird interrupts him, his drag
    never reaches the game, and the teacher's drag is the shot (a demonstration)."""
    s = make_session(turn_after_demo=False, ask_for_help=False)
    demonstrate(s)
    run_until(s, lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming" and s.worker.wait_idle())
    touches = []
    s.subscribe(lambda topic, p: topic == "/tablet/touch" and touches.append(p["source"]))
    s.start_darwin_turn()
    run_until(s, lambda: s.body.finger_on_screen(), 10)
    assert s.phase == "moving" and not touches
    assert demonstrate(s, pull=(-70.0, 35.0)) is not None, "the bird was the teacher's to pull"
    run_until(s, lambda: cases(s) == 2 and s.tablet.game.phase == "aiming" and s.phase == "teacher")
    assert touches == ["teacher"], "his pull was dropped, the teacher's shot played"
