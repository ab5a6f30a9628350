"""`teachpad log summary`: what a session recording says about teaching, as the paper analysed its logs.

Case-library growth, demonstrations and trials per level, Darwin's scores over time, and the teacher's
interaction time per level and per retrieval strategy. *Interaction time* is the session's active time:
the gaps between consecutive interaction events (touches, shot results, cases, trials, mode changes)
that are at most `IDLE_GAP_S` long, each counted for the level and strategy in force at its start, so
a teacher who walked away for lunch does not count. `Tally` keeps the running totals; the recorder uses
the same class live to publish `/learner/metrics`, so the plots in Foxglove and this summary agree.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

IDLE_GAP_S = 60.0
INTERACTION_TOPICS = {"/tablet/touch", "/tablet/shot_result", "/learner/case_added", "/learner/trial",
                      "/session/mode"}


def _outcome_scores(outcome: dict) -> tuple[float | None, float | None]:
    """(score gained, log10(1 + score)) of an outcome; the log score is derived when absent."""
    score = outcome.get("score")
    log_score = outcome.get("log_score")
    if log_score is None and score is not None:
        log_score = math.log10(1.0 + max(0.0, float(score)))
    return score, log_score


class Tally:
    """Running totals of library-changing events, as the `/learner/metrics` payload."""

    def __init__(self):
        self.library_size = 0
        self.demonstrations = 0
        self.trials = 0
        self.revised = 0
        self.successes = 0
        self.log_score_sum = 0.0
        self.last_trial_score: float | None = None
        self.last_trial_log_score: float | None = None

    def observe(self, topic: str, payload: dict) -> dict | None:
        """Update from one event; the new metrics when it changed them, else None."""
        if topic == "/learner/case_added":
            self.demonstrations += 1
            self.library_size = int(payload.get("library_size", self.library_size + 1))
        elif topic == "/learner/case_revised":
            self.revised += 1
        elif topic == "/learner/trial":
            outcome = payload.get("outcome") or {}
            score, log_score = _outcome_scores(outcome)
            self.trials += 1
            self.successes += bool(outcome.get("success"))
            self.last_trial_score, self.last_trial_log_score = score, log_score
            self.log_score_sum += log_score or 0.0
        else:
            return None
        return self.metrics()

    def metrics(self) -> dict:
        return {
            "library_size": self.library_size, "demonstrations": self.demonstrations,
            "trials": self.trials, "revised": self.revised,
            "last_trial_score": self.last_trial_score, "last_trial_log_score": self.last_trial_log_score,
            "mean_trial_log_score": self.log_score_sum / self.trials if self.trials else None,
            "trial_success_rate": self.successes / self.trials if self.trials else None,
        }


@dataclass
class Group:
    """Totals for one level or one strategy."""
    demonstrations: int = 0
    trials: int = 0
    successes: int = 0
    log_scores: list[float] = field(default_factory=list)
    interaction_s: float = 0.0

    def as_dict(self) -> dict:
        n = len(self.log_scores)
        return {"demonstrations": self.demonstrations, "trials": self.trials,
                "trial_successes": self.successes,
                "mean_trial_log_score": round(sum(self.log_scores) / n, 4) if n else None,
                "interaction_s": round(self.interaction_s, 3)}


@dataclass
class Summary:
    path: str
    session_id: str
    finished: bool
    problems: list[str]
    duration_s: float
    messages_by_topic: dict[str, int]
    rows: list[dict]  # the timeline: one row per demonstration, revision, trial, mode change
    by_level: dict[str, Group]
    by_strategy: dict[str, Group]
    interaction_s: float
    teacher_drag_s: float
    final: dict  # the last Tally metrics

    def as_dict(self) -> dict:
        return {"path": self.path, "session_id": self.session_id, "finished": self.finished,
                "problems": self.problems, "duration_s": round(self.duration_s, 3),
                "messages_by_topic": self.messages_by_topic, "final": self.final,
                "interaction_s": round(self.interaction_s, 3), "teacher_drag_s": round(self.teacher_drag_s, 3),
                "by_level": {k: g.as_dict() for k, g in self.by_level.items()},
                "by_strategy": {k: g.as_dict() for k, g in self.by_strategy.items()},
                "timeline": self.rows}


CSV_FIELDS = ["t_s", "event", "level", "strategy", "library_size", "demonstrations", "trials",
              "case_id", "score_gained", "log_score", "success"]


def summarize(recording) -> Summary:
    """The summary of an `recording.reader.Recording`."""
    messages = list(recording.log_messages())
    t0 = messages[0].log_time if messages else 0
    counts: dict[str, int] = {}
    tally = Tally()
    level, strategy = "", ""
    by_level: dict[str, Group] = {}
    by_strategy: dict[str, Group] = {}
    rows: list[dict] = []
    interaction = drag = 0.0
    last_event: tuple[float, str, str] | None = None  # (t, level, strategy) of the previous interaction
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
        if m.topic not in INTERACTION_TOPICS:
            continue
        p = m.payload
        t = (m.log_time - t0) / 1e9
        if last_event is not None and t - last_event[0] <= IDLE_GAP_S:
            gap = t - last_event[0]
            interaction += gap
            by_level.setdefault(last_event[1], Group()).interaction_s += gap
            by_strategy.setdefault(last_event[2], Group()).interaction_s += gap
        if m.topic == "/session/mode":
            level = p.get("level", level)
            strategy = p.get("strategy", strategy) or strategy
        ev_level = p.get("level") or (p.get("provenance") or {}).get("level") or level
        ev_strategy = p.get("strategy") or strategy
        last_event = (t, level, strategy)
        if m.topic == "/tablet/touch" and p.get("source") == "teacher":
            drag += float(p.get("duration_s") or 0.0)
        tally.observe(m.topic, p)
        row = {"t_s": round(t, 3), "level": ev_level, "strategy": ev_strategy,
               "library_size": tally.library_size, "demonstrations": tally.demonstrations,
               "trials": tally.trials}
        if m.topic == "/learner/case_added":
            by_level.setdefault(ev_level, Group()).demonstrations += 1
            by_strategy.setdefault(ev_strategy, Group()).demonstrations += 1
            rows.append({**row, "event": "demonstration", "case_id": p.get("case_id")})
        elif m.topic == "/learner/trial":
            outcome = p.get("outcome") or {}
            score, log_score = _outcome_scores(outcome)
            for g in (by_level.setdefault(ev_level, Group()), by_strategy.setdefault(ev_strategy, Group())):
                g.trials += 1
                g.successes += bool(outcome.get("success"))
                if log_score is not None:
                    g.log_scores.append(log_score)
            rows.append({**row, "event": "trial", "case_id": p.get("trial_id"), "score_gained": score,
                         "log_score": log_score, "success": bool(outcome.get("success"))})
        elif m.topic == "/session/mode":
            rows.append({**row, "event": f"mode:{p.get('mode', '')}"})
    meta = recording.metadata_dict()
    duration = (messages[-1].log_time - t0) / 1e9 if messages else 0.0
    return Summary(str(recording.path), meta.get("session", {}).get("session_id", ""), recording.finished,
                   list(recording.problems), duration, counts, rows, by_level, by_strategy,
                   interaction, drag, tally.metrics())


def write_csv(summary: Summary, out: str | Path) -> None:
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for row in summary.rows:
            w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in CSV_FIELDS})


def plot(summary: Summary, out: str | Path) -> None:
    """A PNG: library growth (cases and trials against time) over Darwin's trial scores."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    t = [r["t_s"] for r in summary.rows]
    ax1.step([0.0] + t, [0] + [r["library_size"] for r in summary.rows], where="post", label="cases in library")
    ax1.step([0.0] + t, [0] + [r["trials"] for r in summary.rows], where="post", label="Darwin's trials")
    ax1.set_ylabel("count")
    ax1.set_title(f"session {summary.session_id or Path(summary.path).stem}: case-library growth")
    ax1.legend(loc="upper left")
    ax1.grid(alpha=0.3)
    trials = [r for r in summary.rows if r["event"] == "trial" and r.get("log_score") is not None]
    for strategy in sorted({r["strategy"] for r in trials}):
        pts = [r for r in trials if r["strategy"] == strategy]
        ax2.plot([r["t_s"] for r in pts], [r["log_score"] for r in pts], "o", label=strategy or "(unknown)")
    for r in summary.rows:
        if r["event"].startswith("mode:"):
            ax2.axvline(r["t_s"], color="grey", lw=0.6, ls=":")
    ax2.set_xlabel("session time (s)")
    ax2.set_ylabel("log10(1 + score)")
    ax2.set_title("Darwin's shots (dotted: mode or level changes)")
    if trials:
        ax2.legend(title="strategy", loc="upper left")
    ax2.grid(alpha=0.3)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def describe(summary: Summary) -> str:
    """The human-readable report."""
    lines = [f"{summary.path}: session {summary.session_id or '?'}, {summary.duration_s:.1f} s, "
             f"{'finished' if summary.finished else 'NOT finished'}"]
    lines += [f"  problem: {p}" for p in summary.problems]
    f = summary.final
    lines.append(f"  library: {f['library_size']} cases from {f['demonstrations']} demonstrations; "
                 f"{f['trials']} trials, mean log score "
                 + ("-" if f["mean_trial_log_score"] is None else f"{f['mean_trial_log_score']:.3f}"))
    lines.append(f"  interaction time {summary.interaction_s:.1f} s (idle gaps over {IDLE_GAP_S:.0f} s left "
                 f"out), teacher dragging {summary.teacher_drag_s:.1f} s")
    for title, groups in (("level", summary.by_level), ("strategy", summary.by_strategy)):
        lines.append(f"  per {title}:")
        for name, g in groups.items():
            d = g.as_dict()
            mean = "-" if d["mean_trial_log_score"] is None else f"{d['mean_trial_log_score']:.3f}"
            lines.append(f"    {name or '(none)':<24} {d['demonstrations']:>4} demos {d['trials']:>4} trials "
                         f"mean log score {mean:>6}  interaction {d['interaction_s']:8.1f} s")
    lines.append("  messages: " + ", ".join(f"{k} {v}" for k, v in sorted(summary.messages_by_topic.items())))
    return "\n".join(lines)
