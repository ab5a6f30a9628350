"""Whose turn it is: the session's turn phases as a small explicit state machine. Phases: `teacher`
(the tablet waits for the teacher), `thinking` (Darwin's retrieval runs while he thinks visibly),
`moving` (his arm performs the drag), `retreating` (his arm goes back after an interruption), `flying`
(a shot is resolving), `over` (the level is decided). `TRANSITIONS` lists every move between them and
`go()` refuses any other; the module also decides when Darwin's next turn comes (by mode), handles an
interruption and words the status line. It owns `phase`, `resume_darwin` and the turn timers of the
session; it must not touch the learner, the case library or the game's physics, and starts Darwin's
turn or the next level only through the session."""
from __future__ import annotations

from app.speech import SPEECH_MIN_S

MODES = ("teach", "darwin", "together")
MODE_LABELS = {"teach": "Teach", "darwin": "Darwin plays", "together": "Together"}
PHASES = ("teacher", "thinking", "moving", "retreating", "flying", "over")
LEVEL_OVER_PAUSE_S = 3.0        # time to look at the result before the next level starts
DARWINS_TURN = ("thinking", "moving")   # a teacher's touch in these phases interrupts him
TRANSITIONS = {
    "teacher": {"thinking", "flying"},             # his turn starts; the teacher shoots
    "thinking": {"moving", "teacher"},             # his arm sets off; help, failure or interruption
    "moving": {"flying", "retreating"},            # his finger lifts; interrupted
    "retreating": {"teacher", "flying"},           # his arm is back; the teacher shoots meanwhile
    "flying": {"teacher", "over"},                 # the shot resolved; it decided the level
    "over": set(),                                 # only a new level leaves it (`reset`)
}


class TurnError(RuntimeError):
    """A phase change the turn-taking does not allow (a bug in the caller, never user input)."""


def go(s, to: str) -> None:
    """Move the session from its phase to `to` (staying put is always allowed)."""
    if to != s.phase and to not in TRANSITIONS[s.phase]:
        raise TurnError(f"turn phase {s.phase!r} cannot become {to!r}")
    s.phase = to


def reset(s) -> None:
    """A level (re)starts: whatever happened, the tablet waits for the teacher."""
    s.phase = "teacher"


def next_turn(s, last: str) -> None:
    """A shot resolved (`last`: "case" for the teacher's, "trial" for Darwin's): is his turn next?"""
    darwin_next = {
        "teach": last == "case" and (s.settings.turn_after_demo or s.resume_darwin),
        "darwin": True,
        "together": last == "case",
    }[s.mode]
    s.resume_darwin = False
    if darwin_next:   # after his reaction, and after his line has been up long enough to read
        s._darwin_turn_at = s.now + max(s.body.reaction_seconds(), SPEECH_MIN_S)
    else:
        s._darwin_turn_at = None


def timers(s) -> None:
    """The pause after a decided level, and Darwin's next turn once it is due."""
    now = s.now
    if s.phase == "over" and s._over_at is not None and now - s._over_at >= LEVEL_OVER_PAUSE_S:
        if s.tablet.game.phase == "won":
            s.next_level()
        else:
            s.restart_level()
    turn_at = s._darwin_turn_at
    if turn_at is not None and now >= turn_at and s.phase == "teacher" and s.drag is None:
        s._darwin_turn_at = None
        s.start_darwin_turn()


def interrupt(s) -> None:
    """The teacher reached for the tablet during Darwin's turn: stop at once, retreat, wait."""
    was = s.phase
    abort_darwin(s, say=True)
    s.resume_darwin = s.mode in ("darwin", "together") or s.settings.turn_after_demo
    s.event("interrupted", phase=was)


def abort_darwin(s, say: bool) -> None:
    """End Darwin's turn now: a reach under way retreats, one planned but not begun never starts."""
    if s.phase not in DARWINS_TURN:
        return
    s._turn_started = None
    if s.phase == "moving":
        s.publish("/robot/motion", s.body.retreat())
        go(s, "retreating")
    else:
        s.body.drop_touch()
        go(s, "teacher")
    if say:
        s._behave("interrupted")


def turn_status(s) -> str:
    """Whose turn it is, in the words the tablet's status line and the panel use."""
    phase = s.phase
    if phase == "teacher":
        if s._darwin_turn_at is not None:
            return "Darwin's turn next"
        return "Darwin waits: show him a shot or ask him to play" if s.mode == "darwin" else "your turn"
    if phase == "moving":
        return ("Darwin pulls - touch to stop him" if s.body.finger_on_screen()
                else "Darwin reaches - touch to stop him")
    if phase == "flying":
        return "Darwin's bird flies" if any(p.kind == "trial" for p in s._pending.values()) else "the bird flies"
    if phase == "over":
        won = s.tablet.game.phase == "won"
        return "level cleared! The next level starts soon" if won else "out of birds: the level starts again soon"
    return {"thinking": "Darwin is thinking - touch to stop him",
            "retreating": "Darwin waits for your shot"}[phase]
