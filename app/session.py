"""The teaching session: one tablet, one Darwin, one learner, any number of browsers.

Modes: `teach` (the teacher demonstrates; Darwin watches, reacts, and takes a turn when asked or after
each demonstration when `Settings.turn_after_demo`), `darwin` (he plays the level alone), `together`
(alternate shots). Turn phases: `teacher` (the tablet waits for the teacher), `thinking` (Darwin looks
at the tablet with a thought bubble while his retrieval runs on the learner thread; at least as long as
his thinking gesture), `moving` (his arm performs the drag; it reaches the game while his finger is on
the screen, when he lets go), `retreating` (his arm goes back after an interruption), `flying` (a shot
is resolving), `over` (the level is decided; the next one starts after a pause).

Every teacher shot becomes a case (the last state packet before the touch + the touch packet), revised
with its outcome when the shot resolves; every Darwin shot is a trial with its outcome. A teacher drag
that starts while Darwin thinks or moves interrupts him: he retreats, says he will wait, and the
teacher's shot is acquired for that state; afterwards his turn resumes when the mode gives him one.
With `Settings.ask_for_help`, a retrieval whose confidence is below `help_threshold` makes Darwin ask
for a demonstration instead of guessing. A drag the tablet refuses is answered with its reason
(`notice()`); his lines queue so each stays up long enough to read (`speech()`).

Threads: browsers' drags arrive on viser's event loop, the 30 Hz loop calls `tick()`; both take the
session's lock. Every learner call runs on the learner thread (app.worker), so weight fitting and
re-encoding never stall the scene. Observers: `subscribe(callback)`; `callback(topic, payload)` runs
on the event thread (app.events). Topics (names and fields follow recording.topics):

- `/tablet/state`, `/tablet/touch`, `/tablet/shot_result`: every packet, `xml` verbatim plus header fields
- `/learner/case_added` (case_id, library_size, state_xml, touch_xml, provenance),
  `/learner/case_revised` (case_id, outcome), `/learner/trial` (trial_id, state_xml, touch_xml,
  provenance, outcome, retrieved, strategy, level, score_gained, log_score),
  `/learner/retrieval` (strategy, k, state_xml: the query packet, case_ids, distances, weights, confidence,
  solution, seed: what broke ties, fit: the number of the fit that answered), outcomes as
  `recording.learner_state.outcome_dict` (score, killed, success, log_score), `/learner/weights` (weights, n_cases,
  n_trials: what the fit saw, fit: its number, method), `/learner/spec` (xml, sha256, task, re_encoded)
- `/session/mode` (mode, level, level_index, strategy, k): mode, level or learner setting changed
- `/session/event` (event, details): `turn` (Darwin's starts), `touch_down` (his finger on the screen),
  `interrupted` (phase), `help` (why he asks), `level_over` (won, score), `library` (action, path,
  result), `error` (what, message)
- `/robot/motion` (motion_id, kind, arm, start_px, end_px, joint_names, times, positions,
  touch_down_t, lift_t, cancelled), `/robot/behavior` (event, emotion, speech, gesture),
  `/robot/joint_states` (names, positions; at 30 Hz while moving, 1 Hz at rest)
- `/link/udp` (the UDP link's counters, app.udp.LinkCounters): published by the workstation's loop
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import math
import random
import secrets
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from app.events import EventBus
from app.inflight import settle
from app.motion import MotionPlayer
from recording.learner_state import outcome_dict
from app.frame import Aim, FrameView, GameView
from app.worker import LearnerThread
from web_tablet.ballistics import solution_launch
from web_tablet.level import LevelError, load_level
from web_tablet.packets import ShotResultPacket, StatePacket, TouchPacket, parse_packet
from web_tablet.screen import DRAG_RADIUS_PX, TOUCH_RADIUS_PX
from web_tablet.tablet import DEFAULT_SAMPLE_HZ, Tablet

MODES = ("teach", "darwin", "together")
MODE_LABELS = {"teach": "Teach", "darwin": "Darwin plays", "together": "Together"}
PHASES = ("teacher", "thinking", "moving", "retreating", "flying", "over")
LEVEL_OVER_PAUSE_S = 3.0        # time to look at the result before the next level starts
SPEECH_MIN_S = 2.5              # a line is shown at least this long before the next one replaces it
NOTICE_SECONDS = 3.0            # why a drag was refused stays on the tablet this long
FIRST_HINT = "Drag the bird back and let go"
# what the teacher is told when the tablet refuses a drag (web_tablet.screen.Refusal, Tablet._refusal)
REFUSALS = {"not-near-bird": "Start the drag on the bird", "too-short": "Pull the bird further back",
            "backward": "Pull back, away from the pigs", "bird-flying": "Wait until the bird has landed",
            "level-over": "The level is over; the next one starts in a moment"}
JOINT_STATES_REST_S = 1.0       # joint states are published at 30 Hz while moving, 1 Hz at rest
CHECK_SAMPLE = 200              # Check tries a new spec on at most this many stored cases (Apply: all)
CLOSE_ROUNDS = 10               # close(): at most this many rounds of waiting for and announcing jobs


@dataclass
class Settings:
    turn_after_demo: bool = True     # Teach mode: Darwin takes a turn after each demonstration
    ask_for_help: bool = True        # low retrieval confidence: ask for a demonstration
    help_threshold: float = 0.35


@dataclass
class Drag:
    """The teacher's drag in progress (screen pixels)."""
    start_px: tuple[float, float]
    now_px: tuple[float, float]
    began: float
    grabbed: bool                    # started near the bird while it could be launched
    state_xml: str                   # the last state packet before the touch


@dataclass
class Said:
    text: str
    at: float


def reading_seconds(text: str) -> float:
    """How long a line stays up when nothing follows it: long enough to read it twice."""
    return max(4.0, 1.5 + 0.08 * len(text))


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


@dataclass
class History:
    """What the panel plots: library size and Darwin's score per attempt."""
    library_size: list[tuple[float, int]] = field(default_factory=list)
    darwin_scores: list[tuple[int, float]] = field(default_factory=list)
    conversation: list[tuple[float, str, str]] = field(default_factory=list)


class Session:
    def __init__(self, levels: list[Path], learner, body: MotionPlayer, settings: Settings | None = None,
                 sample_hz: float = DEFAULT_SAMPLE_HZ, spec_text: str | None = None):
        """`levels`: level files in chooser order; `learner`: a learner.core.Learner (built with
        `auto_fit=False`: the session fits on its slow lane); `body`: Darwin (app.motion)."""
        if not levels:
            raise ValueError("a session needs at least one level")
        self.levels = list(levels)
        self.learner = learner
        self.body = body
        self.sample_hz = sample_hz
        self.session_id = secrets.token_hex(4)
        self._spec_text = spec_text or learner.spec.to_xml()
        self.settings = settings or Settings()
        self.now = 0.0                       # session time: the sum of every tick's dt
        self.lock = threading.RLock()
        self.events = EventBus()
        self.worker = LearnerThread()
        self.history = History()
        self.mode = "teach"
        self.phase = "teacher"
        self.level_index = 0
        self.tablet = None
        self.drag: Drag | None = None
        self.resume_darwin = False           # after an interruption, his turn comes back
        self.last_retrieval = None
        self.last_all_distances: dict[int, float] = {}
        self.last_error = ""
        self.busy = ""                       # long learner work in progress (shown in the panel)
        self.revision = 0                    # bumped whenever the panel should refresh
        self.library_revision = 0            # bumped whenever the case library changed
        self._said: Said | None = None
        self._speech_queue: list[str] = []
        self._thought = ""                   # Darwin's thought bubble while he thinks
        self._notice: Said | None = None     # why the tablet refused the teacher's last drag
        self.teacher_shots = 0               # accepted teacher shots this session (the hint shows before one)
        self.previous_path: list[tuple[float, float]] = []   # the last resolved shot's flight path
        self.library_epoch = 0               # bumped (on the learner thread) when the library is replaced
        self._error_kind = ""                # what last_error came from, so it goes when its cause does
        self.library_report = ""             # how the last library action went (the Library tab shows it)
        self._last_state_xml = ""
        self._pending: dict[int, Pending] = {}
        self._over_at: float | None = None
        self._turn_started: float | None = None
        self._darwin_turn_at: float | None = None   # session time his next turn is due
        self._last_joint_pub = 0.0
        self._tie_seeds = random.Random(learner.seed)  # one seed per retrieval, recorded with it (replay)
        self.plan_latency: float | None = None      # his turn -> his shot retrieved and planned (s)
        self.commit_latency: float | None = None
        self.history.library_size.append((0.0, learner.library.count("demonstration")))
        self.load_level(0)
        self.in_flight = settle(learner, self.levels, self.session_id)  # shots a stop left without outcome
        for settled in self.in_flight:
            self.note("learner", settled.describe())

    # ---- observers ----------------------------------------------------------------------------
    def subscribe(self, callback):
        """`callback(topic, payload)` for every event (see the module doc); returns an unsubscribe."""
        return self.events.subscribe(callback)

    def publish(self, topic: str, payload: dict) -> None:
        self.events.publish(topic, payload)

    def event(self, name: str, **details) -> None:
        self.publish("/session/event", {"event": name, "details": details})

    def close(self) -> None:
        """Finish: every learner job still running is waited for and announced (a case committed in
        the last moment reaches the observers and the recording), then the threads stop."""
        for _ in range(CLOSE_ROUNDS):  # a job's announcement may queue one more (a revision -> a refit)
            idle = self.worker.wait_idle()
            with self.lock:
                if not self.worker.drain() and idle:
                    break
        self.worker.close()
        with self.lock:
            self.worker.drain()
        self.events.close()

    # ---- levels and modes ---------------------------------------------------------------------
    @property
    def level_name(self) -> str:
        return self.tablet.level.name if self.tablet else ""

    def load_level(self, index: int) -> None:
        with self.lock:
            if not 0 <= index < len(self.levels):
                raise ValueError(f"level index {index} not in 0..{len(self.levels) - 1}")
            try:
                level = load_level(self.levels[index])
            except LevelError as e:  # a bad --levels file: say where, keep playing the current level
                if self.tablet is None:
                    raise ValueError(str(e)) from None
                return self._error("level", e)
            self._abort_darwin(say=False)
            self.level_index = index
            if self.tablet is None:
                self.tablet = Tablet(level, index, sample_hz=self.sample_hz)
            else:
                self.tablet.load(level, index)
            self.drag = None
            self._pending.clear()
            self._over_at = None
            self.previous_path = []
            self._last_state_xml = self.tablet.state_packet()
            self._publish_packet(self._last_state_xml)
            self.phase = "teacher"
            self.revision += 1
            self._publish_mode()
            if self.mode == "darwin":
                self.start_darwin_turn()

    def restart_level(self) -> None:
        self.load_level(self.level_index)

    def next_level(self) -> None:
        self.load_level((self.level_index + 1) % len(self.levels))

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        with self.lock:
            self.mode = mode
            self._publish_mode()
            if mode == "darwin" and self.phase == "teacher":
                self.start_darwin_turn()

    def _publish_mode(self) -> None:
        self.revision += 1
        self.publish("/session/mode", {"mode": self.mode, "level": self.level_name,
                                       "level_index": self.level_index,
                                       "strategy": self.learner.strategy, "k": self.learner.k})

    # ---- speech -------------------------------------------------------------------------------
    def say(self, text: str, event: str = "", emotion: str = "neutral", gesture: str = "") -> None:
        """Darwin says `text`: it goes over his head at once, or after the line still being read (each
        line stays up at least SPEECH_MIN_S), and into the conversation now."""
        if not text:
            return
        now = self.now
        if self._said is not None and now - self._said.at < SPEECH_MIN_S:
            self._speech_queue = self._speech_queue[-1:] + [text]   # at most two lines wait
        else:
            self._said = Said(text, now)
        self.history.conversation.append((now, "Darwin", text))
        self.revision += 1
        self.publish("/robot/behavior", {"event": event, "emotion": emotion, "speech": text, "gesture": gesture})

    def note(self, speaker: str, text: str) -> None:
        self.history.conversation.append((self.now, speaker, text))
        self.revision += 1

    def speech(self) -> str:
        """The line over Darwin's head now ("" when he is silent)."""
        said, now = self._said, self.now
        if self._speech_queue and (said is None or now - said.at >= SPEECH_MIN_S):
            said = self._said = Said(self._speech_queue.pop(0), now)
        if said and now - said.at < reading_seconds(said.text):
            return said.text
        return ""

    def thought(self) -> str:
        """Darwin's thought bubble: shown while he thinks about his shot."""
        return self._thought if self.phase == "thinking" else ""

    def notice(self) -> str:
        """Why the tablet refused the teacher's last drag, for a few seconds after it."""
        n = self._notice
        return n.text if n is not None and self.now - n.at < NOTICE_SECONDS else ""

    def hint(self) -> str:
        """The one-line instruction, until the teacher's first shot."""
        return FIRST_HINT if self.teacher_shots == 0 and self.phase == "teacher" and self.drag is None else ""

    def _refused(self, reason: str) -> None:
        text = REFUSALS.get(reason, reason)
        self._notice = Said(text, self.now)
        self.note("tablet", f"drag refused: {text}")

    # ---- the teacher's drag (from a browser, or a touch packet from UDP) -----------------------
    def teacher_drag_start(self, px) -> bool:
        """A drag went down on the screen at `px`. Interrupts Darwin if it is his turn; returns whether
        the bird was grabbed (the drag started near it while it can be launched)."""
        with self.lock:
            if self.phase in ("thinking", "moving"):
                self.interrupt()
            grabbed = self.phase in ("teacher", "retreating") and can_grab(self.tablet, px)
            if not grabbed:
                self._refused(self._why_not_grabbed())
            self.drag = Drag(tuple(px), tuple(px), time.monotonic(), grabbed, self._last_state_xml)
            self.body.watch(px)
            return grabbed

    def _why_not_grabbed(self) -> str:
        if self.phase == "flying" and any(p.kind == "trial" for p in self._pending.values()):
            return "Darwin has let go; wait for his bird to land"
        if self.phase == "over" or self.tablet.game.phase in ("won", "lost"):
            return "level-over"
        if self.phase == "flying" or self.tablet.game.phase != "aiming":
            return "bird-flying"
        return "not-near-bird"

    def teacher_drag_move(self, px) -> None:
        with self.lock:
            if self.drag is not None:
                self.drag.now_px = tuple(px)
                self.body.watch(px)

    def teacher_drag_cancel(self) -> None:
        """The drag was taken away (the page lost the pointer): nothing is shot."""
        with self.lock:
            self.drag = None

    def teacher_drag_end(self, px) -> str | None:
        """Release: the touch packet goes to the tablet; an accepted shot is acquired as a case."""
        with self.lock:
            drag, self.drag = self.drag, None
            if drag is None or not drag.grabbed:
                return None
            released = time.perf_counter()
            result, _ = self.tablet.touch(drag.start_px, tuple(px), 0.0, time.monotonic() - drag.began, "teacher")
            self._on_touch(result.packet, drag.state_xml, "teacher", released=released)
            return result.packet

    def _on_touch(self, touch_xml: str, state_xml: str, source: str, released: float | None = None,
                  proposal=None, epoch: int | None = None) -> None:
        touch = parse_packet(touch_xml)
        self._publish_packet(touch_xml, touch)
        if not touch.accepted:
            if source == "teacher":
                self._refused(touch.reason)
            return
        self.phase = "flying"
        self._notice = None
        if source == "teacher":
            self.teacher_shots += 1
        who = {"teacher": "Teacher", "robot": "Darwin"}[source]
        # the tablet reports the shot, so the conversation shows it as an event, not as something said
        self.note("tablet", f"{who} shot at {touch.angle:.0f} degrees, power {touch.power:.2f}")
        if source == "teacher":
            self._acquire(state_xml, touch_xml, touch, released)
        else:
            self._pending[touch.seq] = Pending("trial", state_xml, touch_xml, proposal=proposal, epoch=epoch)

    def _acquire(self, state_xml: str, touch_xml: str, touch, released: float | None) -> None:
        pending = Pending("case", state_xml, touch_xml)
        self._pending[touch.seq] = pending
        provenance = {"source": "teacher", "level": self.level_name, "session": self.session_id}

        def job():
            pending.epoch = self.library_epoch
            return self.learner.acquire(state_xml, touch_xml, provenance), self.learner.library.count("demonstration")

        def done(committed, error, finished):
            if error is not None:
                return self._error("acquire", error)
            self._clear_error("acquire")
            case_id, size = committed
            pending.case_id = case_id
            if released is not None:
                self.commit_latency = finished - released
            self.history.library_size.append((self.now, size))
            self.revision += 1
            self.library_revision += 1
            self.publish("/learner/case_added", {"case_id": case_id, "library_size": size,
                                                 "state_xml": state_xml, "touch_xml": touch_xml,
                                                 "provenance": provenance})
            if pending.result_xml is not None:  # the shot resolved before the case was committed
                self._revise(pending)

        self.worker.submit(job, done)

    def remote_touch(self, packet, xml: str) -> None:
        """A touch packet from the UDP link (a physical robot's synthesized touch, or another tablet's
        teacher). It is played on this tablet as that source's drag; refusals raise ValueError."""
        with self.lock:
            if self.phase in ("thinking", "moving"):
                self.interrupt()
            state_xml = self._last_state_xml
            result, _ = self.tablet.touch(packet.start[:2], packet.end[:2], packet.start[2], packet.end[2],
                                          packet.source)
            self._on_touch(result.packet, state_xml, packet.source, released=None,
                           proposal=None)
            if not result.accepted:
                raise ValueError(f"touch refused by the tablet: {result.reason}")

    # ---- Darwin's turn ------------------------------------------------------------------------
    def start_darwin_turn(self) -> None:
        """Darwin retrieves a solution for the current state and, unless he asks for help, plays it."""
        with self.lock:
            if self.phase not in ("teacher",) or self.tablet.game.phase != "aiming" or self.drag is not None:
                return
            self.phase = "thinking"
            self._turn_started = time.perf_counter()
            self.resume_darwin = False
            state_xml = self._last_state_xml = self.tablet.state_packet()
            self.event("turn", who="darwin")
            self.revision += 1
            turn = self._turn_started
            # he looks at the tablet and thinks visibly; his reach waits for the gesture to end
            self._thought = self.body.behave("thinking").speech
            screen, game, rest = self.tablet.screen, self.tablet.game, self.body.rest_pose()
            seed = self._tie_seeds.getrandbits(63)

            def job():
                epoch = self.library_epoch
                proposal = self.learner.propose(state_xml, seed=seed)
                everyone = self.learner.retrieve(state_xml, k=max(1, self.learner.library.count("demonstration")))
                start_px, end_px = screen.drag_for_launch(*solution_launch(proposal.solution, game))
                plan = self.body.plan(start_px, end_px, rest)
                distances = dict(zip((int(i) for i in everyone.case_ids), map(float, everyone.distances)))
                return proposal, distances, (plan, start_px, end_px, epoch)

            def done(found, error, finished):
                if self.phase != "thinking" or self._turn_started != turn:
                    return  # interrupted meanwhile
                if error is not None:
                    self.phase = "teacher"
                    return self._ask_for_help(str(error))
                proposal, self.last_all_distances, planned = found
                self._on_proposal(proposal, state_xml, planned)

            self.worker.submit(job, done)

    def _on_proposal(self, proposal, state_xml: str, planned) -> None:
        r = proposal.retrieval
        self.last_retrieval = r
        self.revision += 1
        self.publish("/learner/retrieval", {
            "strategy": self.learner.strategy, "k": self.learner.k, "state_xml": state_xml,
            "case_ids": [int(i) for i in r.case_ids],
            "distances": [float(d) for d in r.distances], "weights": {k: float(v) for k, v in r.weights.items()},
            "confidence": float(r.confidence), "solution": dict(proposal.solution), "seed": r.seed, "fit": r.fit})
        if self.settings.ask_for_help and r.confidence > self.settings.help_threshold:
            self.phase = "teacher"
            return self._ask_for_help(f"predicted error {r.confidence:.2f} > {self.settings.help_threshold:.2f}")
        plan, start_px, end_px, epoch = planned
        if self._turn_started is not None:
            self.plan_latency = time.perf_counter() - self._turn_started
        # he goes on thinking until his thinking gesture is over and his arm sets off ("first-frame")
        motion = self.body.play_touch(plan, start_px, end_px)
        self._darwin_drag = (start_px, end_px, proposal, state_xml, epoch)
        self.publish("/robot/motion", motion)

    def _ask_for_help(self, why: str) -> None:
        self.event("help", why=why)
        self._behave("ask_help")

    def _behave(self, event: str) -> None:
        r = self.body.behave(event)
        self.say(r.speech, event=r.event, emotion=r.emotion, gesture=r.gesture)

    def interrupt(self) -> None:
        """The teacher reached for the tablet during Darwin's turn: stop at once, retreat, wait."""
        with self.lock:
            was = self.phase
            self._abort_darwin(say=True)
            self.resume_darwin = self.mode in ("darwin", "together") or self.settings.turn_after_demo
            self.event("interrupted", phase=was)

    def _abort_darwin(self, say: bool) -> None:
        if self.phase not in ("thinking", "moving"):
            return
        self._turn_started = None
        if self.phase == "moving":
            self.publish("/robot/motion", self.body.retreat())
            self.phase = "retreating"
        else:
            self.body.drop_touch()   # a reach planned but not begun never starts
            self.phase = "teacher"
        if say:
            self._behave("interrupted")

    # ---- the 30 Hz loop -----------------------------------------------------------------------
    def tick(self, dt: float) -> None:
        """Advance everything by `dt` seconds of session time (game, Darwin's motion, pauses)."""
        with self.lock:
            self.now += dt
            self.worker.drain()
            self._advance_body(dt)
            for xml in self.tablet.step(dt):
                self._on_tablet_packet(xml)
            self._timers()

    def _advance_body(self, dt: float) -> None:
        for what in self.body.advance(dt):
            if what == "first-frame" and self._turn_started is not None and self.phase == "thinking":
                self.phase = "moving"
                self.revision += 1
            elif what == "touch-down" and self.phase == "moving":
                self.revision += 1   # "reaches" becomes "pulls" in the panel
                self.event("touch_down", who="darwin")
            elif what == "lift" and self.phase == "moving":
                start_px, end_px, proposal, state_xml, epoch = self._darwin_drag
                result, _ = self.tablet.touch(start_px, end_px, 0.0, self.body.drag_seconds(), "robot")
                self._on_touch(result.packet, state_xml, "robot", proposal=proposal, epoch=epoch)
            elif what == "done" and self.phase == "retreating":
                self.phase = "teacher"
        now = self.now
        if self.body.moving or now - self._last_joint_pub >= JOINT_STATES_REST_S:
            self._last_joint_pub = now
            joints = self.body.joints()
            self.publish("/robot/joint_states", {"names": list(joints), "positions": list(joints.values())})

    def _on_tablet_packet(self, xml: str) -> None:
        packet = parse_packet(xml)
        self._publish_packet(xml, packet)
        if isinstance(packet, StatePacket):
            self._last_state_xml = xml
        elif isinstance(packet, ShotResultPacket):
            self._on_shot_result(packet, xml)

    def _publish_packet(self, xml: str, packet=None) -> None:
        packet = packet or parse_packet(xml)
        topic, fields = packet_topic(packet)
        self.publish(topic, {**fields, "xml": xml})

    def _on_shot_result(self, result, xml: str) -> None:
        self.previous_path = self.tablet.game.trajectory
        pending = self._pending.pop(result.touch_seq, None)
        if pending is not None:
            pending.result_xml = xml
            if pending.kind == "case":
                if pending.case_id is not None:
                    self._revise(pending)   # else: revised as soon as the case is committed
            else:
                self._record_trial(pending, result)
        self._react(result, pending.kind if pending else "teacher")
        if result.won or result.lost:
            self.phase = "over"
            self._over_at = self.now
            self.event("level_over", won=result.won, score=result.score)
            self._behave("level_won" if result.won else "level_lost")
            return
        self.phase = "teacher"
        self._next_turn(pending.kind if pending else "case")

    def _revise(self, pending: Pending) -> None:
        case_id, result_xml = pending.case_id, pending.result_xml

        def job():
            if pending.epoch != self.library_epoch:
                return None   # its library was cleared or replaced while the shot flew
            self.learner.revise(case_id, result_xml)
            return self.learner.outcome(result_xml)

        def done(outcome, error, finished):
            if error is not None:
                return self._error("revise", error)
            self._clear_error("revise")
            if outcome is None:
                return self.note("learner", f"case {case_id} was not revised: its library has changed")
            self.revision += 1
            self.library_revision += 1
            self.publish("/learner/case_revised", {"case_id": case_id, "outcome": outcome_dict(outcome)})
            self.refit()

        self.worker.submit(job, done)

    def refit(self) -> None:
        """Learn the retrieval weights again, on the slow lane."""
        def done(fit, error, finished):
            if error is not None:
                return self._error("fit", error)
            self._clear_error("fit")
            self.revision += 1
            self.publish("/learner/weights", {"weights": fit.weights, "n_cases": fit.n_cases,
                                              "n_trials": fit.n_trials, "fit": fit.number,
                                              "method": self.learner.strategy})

        self.worker.submit(self.learner.fit, done, lane="slow")

    def _record_trial(self, pending: Pending, result) -> None:
        proposal = pending.proposal
        provenance = {"source": "robot", "level": self.level_name, "session": self.session_id}
        attempt = len(self.history.darwin_scores) + 1
        self.history.darwin_scores.append((attempt, float(result.score_gained)))

        def job():
            if pending.epoch is not None and pending.epoch != self.library_epoch:
                return None   # the cases it reused were cleared or replaced while his bird flew
            ids = proposal.retrieval.case_ids if proposal is not None else ()
            reused = int(ids[0]) if len(ids) else None
            trial_id = self.learner.record_trial(pending.state_xml, pending.touch_xml, pending.result_xml,
                                                 reused=reused, provenance=provenance)
            return trial_id, self.learner.outcome(pending.result_xml)

        def done(recorded, error, finished):
            if error is not None:
                return self._error("trial", error)
            self._clear_error("trial")
            if recorded is None:
                return self.note("learner", "Darwin's shot was not kept as a trial: the library changed while it flew")
            trial_id, outcome = recorded
            self.revision += 1
            self.library_revision += 1
            self.publish("/learner/trial", {
                "trial_id": trial_id, "state_xml": pending.state_xml, "touch_xml": pending.touch_xml,
                "provenance": provenance, "outcome": outcome_dict(outcome),
                "retrieved": [int(i) for i in proposal.retrieval.case_ids] if proposal else [], "strategy": self.learner.strategy,
                "level": self.level_name, "score_gained": result.score_gained,
                "log_score": math.log10(1 + max(0, result.score_gained))})
            self.refit()  # the retriever learns from his own attempts too

        self.worker.submit(job, done)

    def _react(self, result, kind: str) -> None:
        who = "robot" if kind == "trial" else "teacher"
        r = self.body.react(who, result)
        self.say(r.speech, event=r.event, emotion=r.emotion, gesture=r.gesture)

    def _next_turn(self, last: str) -> None:
        darwin_next = {
            "teach": last == "case" and (self.settings.turn_after_demo or self.resume_darwin),
            "darwin": True,
            "together": last == "case",
        }[self.mode]
        self.resume_darwin = False
        if darwin_next:   # after his reaction, and after his line has been up long enough to read
            self._darwin_turn_at = self.now + max(self.body.reaction_seconds(), SPEECH_MIN_S)
        else:
            self._darwin_turn_at = None

    def _timers(self) -> None:
        now = self.now
        if self.phase == "over" and self._over_at is not None and now - self._over_at >= LEVEL_OVER_PAUSE_S:
            if self.tablet.game.phase == "won":
                self.next_level()
            else:
                self.restart_level()
        turn_at = self._darwin_turn_at
        if turn_at is not None and now >= turn_at and self.phase == "teacher" and self.drag is None:
            self._darwin_turn_at = None
            self.start_darwin_turn()

    def _error(self, what: str, error: BaseException) -> None:
        self.last_error = f"{what}: {error}"
        self._error_kind = what
        self.revision += 1
        self.event("error", what=what, message=str(error))

    def _clear_error(self, *kinds: str) -> None:
        """The error shown came from one of `kinds`, which has now succeeded: its cause is gone."""
        if self.last_error and self._error_kind in kinds:
            self.last_error, self._error_kind = "", ""
            self.revision += 1

    # ---- learner settings, spec, library (long work on the learner thread) ---------------------
    def set_learner(self, strategy: str | None = None, k: int | None = None) -> None:
        """Switch the retrieval strategy (adaptive / knn / random: the paper's Robots A, B, C) or k."""
        from learner.spec import STRATEGIES

        if strategy is not None and strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
        if k is not None and not (isinstance(k, int) and k >= 1):
            raise ValueError(f"k must be a whole number >= 1, got {k!r}")

        def done(_, error, finished):
            if error is not None:
                return self._error("settings", error)
            self._publish_mode()

        self.worker.submit(lambda: self.learner.use_strategy(strategy or self.learner.strategy, k),
                           done, lane="slow")

    @property
    def spec_text(self) -> str:
        """The active spec as the user wrote it (comments kept)."""
        return self._spec_text

    def check_spec(self, text: str) -> list[str]:
        """Every problem of a spec text, as `spec:line:col: message` (empty: it can be applied): its
        XML, schema and XPaths, then its features extracted from the current state packet and from up
        to `CHECK_SAMPLE` stored cases, under the time budget per packet (learner.budget)."""
        from learner.budget import encode_within_budget
        from learner.spec import check_spec, parse_spec

        errors = check_spec(text, source="spec")
        if errors:
            return errors
        samples, _ = self._spec_samples(CHECK_SAMPLE)
        return [str(p) for p in encode_within_budget(text, "spec", samples, parse_spec(text, "spec")).problems]

    def _spec_samples(self, limit: int | None) -> tuple[list, list[int]]:
        """The packets a new spec is tried on: the current state packet, then the stored cases' (with
        their ids, in the same order)."""
        from learner.budget import Sample

        cases = self.learner.library.packets(limit)
        current = [Sample("the current state packet", problem=self._last_state_xml)] if self._last_state_xml else []
        return current + [Sample(f"case {cid}", p, s) for cid, p, s in cases], [cid for cid, _, _ in cases]

    def apply_spec(self, text: str, on_done=None) -> list[str]:
        """Check `text` (its XML, schema and XPaths); if good, return [] and, on the slow lane, encode
        every stored case with it under the time budget per packet, then re-encode the library and
        retrain. Teaching goes on meanwhile: a demonstration committed during it waits for one short
        write at most (`CaseLibrary.reencode`). A bad spec, or one too costly on any packet, changes
        nothing: its errors are returned now, or given to `on_done` as a `SpecError` naming spec:LINE:COL."""
        from learner.budget import encode_within_budget
        from learner.spec import SpecError, check_spec, parse_spec

        errors = check_spec(text, source="spec")
        if errors:
            return errors
        spec = parse_spec(text, source="spec")
        self.busy = "re-encoding the library"
        self.revision += 1
        library = self.learner.library

        def job():
            samples, ids = self._spec_samples(None)
            evaluation = encode_within_budget(text, "spec", samples, spec)
            if not evaluation.ok:
                raise SpecError(evaluation.problems)
            encoded = dict(zip(ids, evaluation.encoded[len(samples) - len(ids):]))
            if self.learner.library is not library:
                raise ValueError("the library was switched meanwhile; apply the spec again")
            self.learner.apply_spec(spec, text, encoded)
            return self.learner.library.count(None)

        def done(n, error, finished):
            self.busy = ""
            if error is not None:
                self._error("apply spec", error)
            else:
                self._spec_text = text
                self.library_revision += 1
                self.publish("/learner/spec", {"xml": text, "sha256": hashlib.sha256(text.encode()).hexdigest(),
                                               "task": self.learner.library.task, "re_encoded": n})
                self.note("learner", f"feature spec applied; {n} cases re-encoded")
                self._publish_mode()
            self.revision += 1
            if on_done:
                on_done(error)

        self.worker.submit(job, done, lane="slow")
        return []

    def library_action(self, action: str, path: str | None = None, on_done=None) -> None:
        """`new` / `open` (switch to the library file `path`), `export` (CSV of the cases to `path`),
        `download` (the CSV as text, for a browser: `on_done(error, text)`; `path` names it), `clear`
        (delete every case of the task). `library_report` says how it went."""
        if action not in ("new", "open", "export", "download", "clear"):
            raise ValueError(f"unknown library action {action!r}")
        if action != "clear" and not path:
            raise ValueError(f"library {action} needs a file path")

        def job():
            from learner.core import Learner
            from learner.library import CaseLibrary

            lib = self.learner.library
            if action == "export":
                return f"{lib.export_csv(path)} cases written to {path}"
            if action == "download":
                out = io.StringIO()
                return lib.write_csv(out), out.getvalue()
            if action == "clear":
                lib.clear()
                self.library_epoch += 1
                self.learner.fit()
                return "all cases deleted"
            if action == "new" and Path(path).exists():
                raise ValueError(f"{path} exists already; open it instead")
            if action == "open" and not Path(path).is_file():
                raise ValueError(f"{path}: no such library file")
            new = CaseLibrary(path, lib.task)
            self.learner = Learner(self.learner.spec, new, self.learner.strategy, self.learner.k,
                                   auto_fit=False)
            self.library_epoch += 1
            lib.close()
            return f"{path} ({new.count('demonstration')} cases)"

        def done(result, error, finished):
            text = None
            if action == "download" and error is None:
                count, text = result
                result = f"{count} cases sent to your browser as {path}"
            self.library_report = f"{action}: {error or result}"
            if error is not None:
                self._error(f"library {action}", error)
            else:
                # an error about the old library's cases, or a refused library action, is now moot
                self._clear_error(*(f"library {a}" for a in ("new", "open", "export", "clear")),
                                  *(("acquire", "revise", "trial", "fit") if action != "export" else ()))
                if action not in ("export", "download"):   # the Library tab reports exports
                    self.note("learner", f"library {action}: {result}")
                self.history.library_size.append((self.now, self.learner.library.count("demonstration")))
                self.library_revision += 1
                self.event("library", action=action, path=path or "", result=str(result))
            self.revision += 1
            if on_done and action == "download":
                on_done(error, text)
            elif on_done:
                on_done(error)

        self.worker.submit(job, done)

    # ---- what the scene draws -----------------------------------------------------------------
    def frame(self) -> FrameView:
        with self.lock:
            game, screen = self.tablet.game, self.tablet.screen
            band = aim = None
            if self.drag is not None and self.drag.grabbed:
                band = pulled_bird_px(screen, self.drag.now_px)
            elif self.phase == "moving" and self.body.finger_on_screen():
                band = pulled_bird_px(screen, self.body.finger_px())
            drawables = game.drawables()
            if band is not None:
                drawables = [held_bird(d, screen, band) for d in drawables]
                reading = screen.launch_for_drag(screen.bird_px(), band)
                aim = None if isinstance(reading, str) else Aim(*reading)
            aiming = game.phase == "aiming"
            view = GameView(screen=screen, drawables=drawables, band_to_px=band,
                            trajectory=[] if aiming else game.trajectory, score=game.score,
                            birds_left=game.birds_left, level_name=self.level_name, phase=game.phase,
                            previous_path=self.previous_path if aiming else [], aim=aim,
                            hint=self.hint(), notice=self.notice())
            darwin_touching = self.phase in ("moving", "retreating")
            return FrameView(game=view, joints=self.body.joints(),
                             finger_px=self.body.finger_px() if darwin_touching else None,
                             finger_on_screen=darwin_touching and self.body.finger_on_screen(),
                             speech=self.speech(), thought=self.thought(), status=self.turn_status(),
                             darwins_turn=self.phase in ("thinking", "moving"))

    def turn_status(self) -> str:
        """Whose turn it is, in the words the tablet's status line and the panel use."""
        phase = self.phase
        if phase == "teacher":
            if self._darwin_turn_at is not None:
                return "Darwin's turn next"
            return "Darwin waits: show him a shot or ask him to play" if self.mode == "darwin" else "your turn"
        if phase == "moving":
            return ("Darwin pulls - touch to stop him" if self.body.finger_on_screen()
                    else "Darwin reaches - touch to stop him")
        if phase == "flying":
            return "Darwin's bird flies" if any(p.kind == "trial" for p in self._pending.values()) else "the bird flies"
        if phase == "over":
            won = self.tablet.game.phase == "won"
            return "level cleared! The next level starts soon" if won else "out of birds: the level starts again soon"
        return {"thinking": "Darwin is thinking - touch to stop him",
                "retreating": "Darwin waits for your shot"}[phase]

    def status(self) -> str:
        return f"{MODE_LABELS[self.mode]} - {self.turn_status()}"


def can_grab(tablet: Tablet, px) -> bool:
    """A touch at `px` picks up the bird: it is on the slingshot and the touch is near it."""
    bx, by = tablet.screen.bird_px()
    return tablet.game.phase == "aiming" and math.hypot(px[0] - bx, px[1] - by) <= TOUCH_RADIUS_PX


def pulled_bird_px(screen, finger_px) -> tuple[float, float]:
    """Where the pulled bird is drawn: under the finger, at most a full pull from the anchor."""
    bx, by = screen.bird_px()
    dx, dy = finger_px[0] - bx, finger_px[1] - by
    length = math.hypot(dx, dy)
    if length <= DRAG_RADIUS_PX:
        return float(finger_px[0]), float(finger_px[1])
    f = DRAG_RADIUS_PX / length
    return bx + dx * f, by + dy * f


def held_bird(d, screen, at_px):
    """The ready bird drawn where the finger holds it (other drawables unchanged)."""
    if d.kind != "bird" or d.state != "ready":
        return d
    x, y = screen.px_to_world(at_px)
    return dataclasses.replace(d, x=x, y=y, circle=(x, y, d.circle[2]))


def packet_topic(packet) -> tuple[str, dict]:
    """The observer topic of a parsed packet and its header fields."""
    if isinstance(packet, StatePacket):
        return "/tablet/state", {k: getattr(packet, k) for k in (
            "seq", "time", "level", "attempt", "score", "birds_left", "pigs_left", "phase")}
    if isinstance(packet, TouchPacket):
        return "/tablet/touch", {"seq": packet.seq, "source": packet.source, "level": packet.level,
                                 "attempt": packet.attempt, "accepted": packet.accepted, "angle": packet.angle,
                                 "power": packet.power, "reason": packet.reason or "",
                                 "duration_s": packet.end[2] - packet.start[2]}
    return "/tablet/shot_result", {k: getattr(packet, k) for k in (
        "seq", "touch_seq", "level", "attempt", "score_gained", "score", "pigs_killed", "blocks_destroyed",
        "won", "lost")}
