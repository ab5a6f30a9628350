"""What Darwin says and what the tablet tells the teacher: his lines over his head (queued so each stays
up long enough to read), his thought bubble while he thinks, the notice that says why the tablet refused
a drag, and the first hint. It owns only the words and how long they are shown; it reads the session's
clock, phase and drag and writes the session's conversation, but must not touch the game, the learner,
the turn or Darwin's body (his reactions are chosen by app.motion; this module only voices them)."""
from __future__ import annotations

from dataclasses import dataclass

SPEECH_MIN_S = 2.5              # a line is shown at least this long before the next one replaces it
NOTICE_SECONDS = 3.0            # why a drag was refused stays on the tablet this long
FIRST_HINT = "Drag the bird back and let go"
# what the teacher is told when the tablet refuses a drag (web_tablet.screen.Refusal, Tablet._refusal)
REFUSALS = {"not-near-bird": "Start the drag on the bird", "too-short": "Pull the bird further back",
            "backward": "Pull back, away from the pigs", "bird-flying": "Wait until the bird has landed",
            "level-over": "The level is over; the next one starts in a moment"}


@dataclass
class Said:
    text: str
    at: float


def reading_seconds(text: str) -> float:
    """How long a line stays up when nothing follows it: long enough to read it twice."""
    return max(4.0, 1.5 + 0.08 * len(text))


def say(s, text: str, event: str = "", emotion: str = "neutral", gesture: str = "") -> None:
    """Darwin says `text`: it goes over his head at once, or after the line still being read (each
    line stays up at least SPEECH_MIN_S), and into the conversation now."""
    if not text:
        return
    now = s.now
    if s._said is not None and now - s._said.at < SPEECH_MIN_S:
        s._speech_queue = s._speech_queue[-1:] + [text]   # at most two lines wait
    else:
        s._said = Said(text, now)
    s.history.conversation.append((now, "Darwin", text))
    s.revision += 1
    s.publish("/robot/behavior", {"event": event, "emotion": emotion, "speech": text, "gesture": gesture})


def voice(s, reaction) -> None:
    """Say one of Darwin's reactions or behaviours (app.motion), with its event, emotion and gesture."""
    say(s, reaction.speech, event=reaction.event, emotion=reaction.emotion, gesture=reaction.gesture)


def note(s, speaker: str, text: str) -> None:
    s.history.conversation.append((s.now, speaker, text))
    s.revision += 1


def speech(s) -> str:
    """The line over Darwin's head now ("" when he is silent)."""
    said, now = s._said, s.now
    if s._speech_queue and (said is None or now - said.at >= SPEECH_MIN_S):
        said = s._said = Said(s._speech_queue.pop(0), now)
    if said and now - said.at < reading_seconds(said.text):
        return said.text
    return ""


def thought(s) -> str:
    """Darwin's thought bubble: shown while he thinks about his shot."""
    return s._thought if s.phase == "thinking" else ""


def notice(s) -> str:
    """Why the tablet refused the teacher's last drag, for a few seconds after it."""
    n = s._notice
    return n.text if n is not None and s.now - n.at < NOTICE_SECONDS else ""


def hint(s) -> str:
    """The one-line instruction, until the teacher's first shot."""
    return FIRST_HINT if s.teacher_shots == 0 and s.phase == "teacher" and s.drag is None else ""


def refused(s, reason: str) -> None:
    """The tablet refused the teacher's drag: say why on the tablet and in the conversation."""
    text = REFUSALS.get(reason, reason)
    s._notice = Said(text, s.now)
    note(s, "tablet", f"drag refused: {text}")
