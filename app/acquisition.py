"""Shots and what the learner keeps of them: the teacher's drag (from a browser or a touch packet from
the UDP link) played on the tablet, every accepted teacher shot acquired as a case (the last state
packet before the touch + the touch packet) and revised with its outcome when the shot resolves, every
Darwin shot recorded as a trial with its outcome, and a refit after each. Learner calls run on the
learner thread (app.worker); their results are announced on the observers' topics. It owns the pending
shots and the case/trial bookkeeping; it must not plan or move Darwin (app.darwin_turn), decide whose
turn is next (app.turns) or change the feature spec or the library file (app.learner_actions)."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from app import speech, turns
from recording.learner_state import outcome_dict
from web_tablet.packets import parse_packet
from web_tablet.screen import TOUCH_RADIUS_PX
from web_tablet.tablet import Tablet


@dataclass
class Drag:
    """The teacher's drag in progress (screen pixels)."""
    start_px: tuple[float, float]
    now_px: tuple[float, float]
    began: float
    grabbed: bool                    # started near the bird while it could be launched
    state_xml: str                   # the last state packet before the touch


@dataclass
class Pending:
    """A fired shot waiting for its result: a case to revise or a trial to record."""
    kind: str                        # "case" or "trial"
    state_xml: str
    touch_xml: str
    case_id: int | None = None       # known once the case is committed
    proposal: object = None
    result_xml: str | None = None    # the shot-result packet, once the shot resolved
    epoch: int | None = None         # the library it belongs to (Session.library_epoch when linked)


def can_grab(tablet: Tablet, px) -> bool:
    """A touch at `px` picks up the bird: it is on the slingshot and the touch is near it."""
    bx, by = tablet.screen.bird_px()
    return tablet.game.phase == "aiming" and math.hypot(px[0] - bx, px[1] - by) <= TOUCH_RADIUS_PX


# ---- the teacher's drag ------------------------------------------------------------------------
def drag_start(s, px) -> bool:
    """A drag went down on the screen at `px`. Interrupts Darwin if it is his turn; returns whether
    the bird was grabbed (the drag started near it while it can be launched)."""
    with s.lock:
        if s.phase in turns.DARWINS_TURN:
            s.interrupt()
        grabbed = s.phase in ("teacher", "retreating") and can_grab(s.tablet, px)
        if not grabbed:
            speech.refused(s, why_not_grabbed(s))
        s.drag = Drag(tuple(px), tuple(px), time.monotonic(), grabbed, s._last_state_xml)
        s.body.watch(px)
        return grabbed


def why_not_grabbed(s) -> str:
    if s.phase == "flying" and any(p.kind == "trial" for p in s._pending.values()):
        return "Darwin has let go; wait for his bird to land"
    if s.phase == "over" or s.tablet.game.phase in ("won", "lost"):
        return "level-over"
    if s.phase == "flying" or s.tablet.game.phase != "aiming":
        return "bird-flying"
    return "not-near-bird"


def drag_move(s, px) -> None:
    with s.lock:
        if s.drag is not None:
            s.drag.now_px = tuple(px)
            s.body.watch(px)


def drag_cancel(s) -> None:
    """The drag was taken away (the page lost the pointer): nothing is shot."""
    with s.lock:
        s.drag = None


def drag_end(s, px) -> str | None:
    """Release: the touch packet goes to the tablet; an accepted shot is acquired as a case."""
    with s.lock:
        drag, s.drag = s.drag, None
        if drag is None or not drag.grabbed:
            return None
        released = time.perf_counter()
        result, _ = s.tablet.touch(drag.start_px, tuple(px), 0.0, time.monotonic() - drag.began, "teacher")
        on_touch(s, result.packet, drag.state_xml, "teacher", released=released)
        return result.packet


def remote_touch(s, packet, xml: str) -> None:
    """A touch packet from the UDP link (a physical robot's synthesized touch, or another tablet's
    teacher). It is played on this tablet as that source's drag; refusals raise ValueError."""
    with s.lock:
        if s.phase in turns.DARWINS_TURN:
            s.interrupt()
        state_xml = s._last_state_xml
        result, _ = s.tablet.touch(packet.start[:2], packet.end[:2], packet.start[2], packet.end[2],
                                   packet.source)
        on_touch(s, result.packet, state_xml, packet.source, released=None, proposal=None)
        if not result.accepted:
            raise ValueError(f"touch refused by the tablet: {result.reason}")


# ---- a shot fired, a shot resolved ---------------------------------------------------------------
def on_touch(s, touch_xml: str, state_xml: str, source: str, released: float | None = None,
             proposal=None, epoch: int | None = None) -> None:
    """The tablet answered a touch: a refusal is explained; an accepted shot flies and is kept."""
    touch = parse_packet(touch_xml)
    s._publish_packet(touch_xml, touch)
    if not touch.accepted:
        if source == "teacher":
            speech.refused(s, touch.reason)
        return
    turns.go(s, "flying")
    s._notice = None
    if source == "teacher":
        s.teacher_shots += 1
    who = {"teacher": "Teacher", "robot": "Darwin"}[source]
    # the tablet reports the shot, so the conversation shows it as an event, not as something said
    speech.note(s, "tablet", f"{who} shot at {touch.angle:.0f} degrees, power {touch.power:.2f}")
    if source == "teacher":
        acquire(s, state_xml, touch_xml, touch, released)
    else:
        s._pending[touch.seq] = Pending("trial", state_xml, touch_xml, proposal=proposal, epoch=epoch)


def on_shot_result(s, result, xml: str) -> None:
    """A shot resolved: revise its case or record its trial, react, and decide what comes next."""
    s.previous_path = s.tablet.game.trajectory
    pending = s._pending.pop(result.touch_seq, None)
    if pending is not None:
        pending.result_xml = xml
        if pending.kind == "case":
            if pending.case_id is not None:
                revise(s, pending)   # else: revised as soon as the case is committed
        else:
            record_trial(s, pending, result)
    react(s, result, pending.kind if pending else "teacher")
    if result.won or result.lost:
        turns.go(s, "over")
        s._over_at = s.now
        s.event("level_over", won=result.won, score=result.score)
        s._behave("level_won" if result.won else "level_lost")
        return
    turns.go(s, "teacher")
    turns.next_turn(s, pending.kind if pending else "case")


def react(s, result, kind: str) -> None:
    who = "robot" if kind == "trial" else "teacher"
    speech.voice(s, s.body.react(who, result))


# ---- the learner's side: acquire, revise, record, refit ------------------------------------------
def acquire(s, state_xml: str, touch_xml: str, touch, released: float | None) -> None:
    """The teacher's accepted shot becomes a case, committed on the learner thread."""
    pending = Pending("case", state_xml, touch_xml)
    s._pending[touch.seq] = pending
    provenance = {"source": "teacher", "level": s.level_name, "session": s.session_id}

    def job():
        pending.epoch = s.library_epoch
        return s.learner.acquire(state_xml, touch_xml, provenance), s.learner.library.count("demonstration")

    def done(committed, error, finished):
        if error is not None:
            return s._error("acquire", error)
        s._clear_error("acquire")
        case_id, size = committed
        pending.case_id = case_id
        if released is not None:
            s.commit_latency = finished - released
        s.history.library_size.append((s.now, size))
        s.revision += 1
        s.library_revision += 1
        s.publish("/learner/case_added", {"case_id": case_id, "library_size": size,
                                          "state_xml": state_xml, "touch_xml": touch_xml,
                                          "provenance": provenance})
        if pending.result_xml is not None:  # the shot resolved before the case was committed
            revise(s, pending)

    s.worker.submit(job, done)


def revise(s, pending: Pending) -> None:
    """The case of a resolved teacher shot learns its outcome; the weights are fitted again."""
    case_id, result_xml = pending.case_id, pending.result_xml

    def job():
        if pending.epoch != s.library_epoch:
            return None   # its library was cleared or replaced while the shot flew
        s.learner.revise(case_id, result_xml)
        return s.learner.outcome(result_xml)

    def done(outcome, error, finished):
        if error is not None:
            return s._error("revise", error)
        s._clear_error("revise")
        if outcome is None:
            return speech.note(s, "learner", f"case {case_id} was not revised: its library has changed")
        s.revision += 1
        s.library_revision += 1
        s.publish("/learner/case_revised", {"case_id": case_id, "outcome": outcome_dict(outcome)})
        s.refit()

    s.worker.submit(job, done)


def refit(s) -> None:
    """Learn the retrieval weights again, on the slow lane."""
    def done(fit, error, finished):
        if error is not None:
            return s._error("fit", error)
        s._clear_error("fit")
        s.revision += 1
        s.publish("/learner/weights", {"weights": fit.weights, "n_cases": fit.n_cases,
                                       "n_trials": fit.n_trials, "fit": fit.number,
                                       "method": s.learner.strategy})

    s.worker.submit(s.learner.fit, done, lane="slow")


def record_trial(s, pending: Pending, result) -> None:
    """Darwin's resolved shot is kept as a trial (with the case it reused); the weights are refitted."""
    proposal = pending.proposal
    provenance = {"source": "robot", "level": s.level_name, "session": s.session_id}
    attempt = len(s.history.darwin_scores) + 1
    s.history.darwin_scores.append((attempt, float(result.score_gained)))

    def job():
        if pending.epoch is not None and pending.epoch != s.library_epoch:
            return None   # the cases it reused were cleared or replaced while his bird flew
        ids = proposal.retrieval.case_ids if proposal is not None else ()
        reused = int(ids[0]) if len(ids) else None
        trial_id = s.learner.record_trial(pending.state_xml, pending.touch_xml, pending.result_xml,
                                          reused=reused, provenance=provenance)
        return trial_id, s.learner.outcome(pending.result_xml)

    def done(recorded, error, finished):
        if error is not None:
            return s._error("trial", error)
        s._clear_error("trial")
        if recorded is None:
            return speech.note(s, "learner", "Darwin's shot was not kept as a trial: the library changed while it flew")
        trial_id, outcome = recorded
        s.revision += 1
        s.library_revision += 1
        s.publish("/learner/trial", {
            "trial_id": trial_id, "state_xml": pending.state_xml, "touch_xml": pending.touch_xml,
            "provenance": provenance, "outcome": outcome_dict(outcome),
            "retrieved": [int(i) for i in proposal.retrieval.case_ids] if proposal else [], "strategy": s.learner.strategy,
            "level": s.level_name, "score_gained": result.score_gained,
            "log_score": math.log10(1 + max(0, result.score_gained))})
        s.refit()  # the retriever learns from his own attempts too

    s.worker.submit(job, done)
