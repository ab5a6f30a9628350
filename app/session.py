"""The teaching session: one tablet, one Darwin, one learner, any number of browsers. `Session` is the
composition: it holds the session's state and its lock and delegates each concept to its module:
whose turn it is (app.turns: modes `teach`, `darwin`, `together` and the turn phases), the teacher's
shots and what the learner keeps of them (app.acquisition: case, revision, trial, refit), Darwin's turn
(app.darwin_turn: retrieve, plan, gesture), his words and the tablet's notices (app.speech), the
panel's learner, spec and library actions (app.learner_actions) and the frame the scene draws
(app.frame). This module owns the levels, the modes, the observers and the 30 Hz tick; it must not hold
the logic of the pieces it delegates to.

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

import random
import secrets
import threading
from dataclasses import dataclass, field
from pathlib import Path

from app import acquisition, darwin_turn, learner_actions, speech as voice, turns
from app.events import EventBus
from app.frame import FrameView, pulled_bird_px, session_frame  # noqa: F401  (pulled_bird_px: as before)
from app.inflight import settle
from app.motion import MotionPlayer
from app.turns import MODE_LABELS, MODES, PHASES  # noqa: F401  (the panel imports them from here)
from app.worker import LearnerThread
from web_tablet.level import LevelError, load_level
from web_tablet.packets import ShotResultPacket, StatePacket, TouchPacket, parse_packet
from web_tablet.tablet import DEFAULT_SAMPLE_HZ, Tablet

CLOSE_ROUNDS = 10               # close(): at most this many rounds of waiting for and announcing jobs


@dataclass
class Settings:
    turn_after_demo: bool = True     # Teach mode: Darwin takes a turn after each demonstration
    ask_for_help: bool = True        # low retrieval confidence: ask for a demonstration
    help_threshold: float = 0.35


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
            turns.abort_darwin(self, say=False)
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
            turns.reset(self)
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

    # ---- words (app.speech) ------------------------------------------------------------------
    def say(self, text: str, event: str = "", emotion: str = "neutral", gesture: str = "") -> None:
        voice.say(self, text, event, emotion, gesture)

    def note(self, speaker: str, text: str) -> None:
        voice.note(self, speaker, text)

    def speech(self) -> str:
        return voice.speech(self)

    def thought(self) -> str:
        return voice.thought(self)

    def notice(self) -> str:
        return voice.notice(self)

    def hint(self) -> str:
        return voice.hint(self)

    # ---- the teacher's shots and the cases they become (app.acquisition) -----------------------
    def teacher_drag_start(self, px) -> bool:
        return acquisition.drag_start(self, px)

    def teacher_drag_move(self, px) -> None:
        acquisition.drag_move(self, px)

    def teacher_drag_cancel(self) -> None:
        acquisition.drag_cancel(self)

    def teacher_drag_end(self, px) -> str | None:
        return acquisition.drag_end(self, px)

    def remote_touch(self, packet, xml: str) -> None:
        acquisition.remote_touch(self, packet, xml)

    def _acquire(self, state_xml: str, touch_xml: str, touch, released: float | None) -> None:
        acquisition.acquire(self, state_xml, touch_xml, touch, released)

    def _react(self, result, kind: str) -> None:
        acquisition.react(self, result, kind)

    def refit(self) -> None:
        """Learn the retrieval weights again, on the slow lane."""
        acquisition.refit(self)

    # ---- turns (app.turns) and Darwin's turn (app.darwin_turn) --------------------------------
    def start_darwin_turn(self) -> None:
        darwin_turn.start(self)

    def interrupt(self) -> None:
        """The teacher reached for the tablet during Darwin's turn: stop at once, retreat, wait."""
        with self.lock:
            turns.interrupt(self)

    def _behave(self, event: str) -> None:
        darwin_turn.behave(self, event)

    def turn_status(self) -> str:
        return turns.turn_status(self)

    def status(self) -> str:
        return f"{MODE_LABELS[self.mode]} - {self.turn_status()}"

    # ---- the 30 Hz loop -----------------------------------------------------------------------
    def tick(self, dt: float) -> None:
        """Advance everything by `dt` seconds of session time (game, Darwin's motion, pauses)."""
        with self.lock:
            self.now += dt
            self.worker.drain()
            darwin_turn.advance_body(self, dt)
            for xml in self.tablet.step(dt):
                self._on_tablet_packet(xml)
            turns.timers(self)

    def _on_tablet_packet(self, xml: str) -> None:
        packet = parse_packet(xml)
        self._publish_packet(xml, packet)
        if isinstance(packet, StatePacket):
            self._last_state_xml = xml
        elif isinstance(packet, ShotResultPacket):
            acquisition.on_shot_result(self, packet, xml)

    def _publish_packet(self, xml: str, packet=None) -> None:
        packet = packet or parse_packet(xml)
        topic, fields = packet_topic(packet)
        self.publish(topic, {**fields, "xml": xml})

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

    # ---- learner settings, spec, library (app.learner_actions) --------------------------------
    def set_learner(self, strategy: str | None = None, k: int | None = None) -> None:
        """Switch the retrieval strategy (adaptive / knn / random: the paper's Robots A, B, C) or k."""
        learner_actions.set_learner(self, strategy, k)

    @property
    def spec_text(self) -> str:
        """The active spec as the user wrote it (comments kept)."""
        return self._spec_text

    def check_spec(self, text: str) -> list[str]:
        return learner_actions.check_spec(self, text)

    def apply_spec(self, text: str, on_done=None) -> list[str]:
        return learner_actions.apply_spec(self, text, on_done)

    def library_action(self, action: str, path: str | None = None, on_done=None) -> None:
        learner_actions.library_action(self, action, path, on_done)

    # ---- what the scene draws (app.frame) -----------------------------------------------------
    def frame(self) -> FrameView:
        return session_frame(self)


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
