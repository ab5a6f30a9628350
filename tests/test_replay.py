"""Replay rebuilds the library and the learner from a recording alone: a scripted session on the real
game, learner and SQLite library is recorded, replayed into a new library and verified against the one
the session wrote."""
from __future__ import annotations

import json
import random
import sqlite3
from pathlib import Path

import pytest

import web_tablet
from app.cli import main
from recording.learner_state import LIBRARY_ATTACHMENT, SPEC_ATTACHMENT, learner_metadata, library_snapshot
from recording.reader import read_log
from recording.replay import ReplayError, replay, verify
from recording.writer import Attachment, Recorder
from learner.core import Learner
from learner.library import CaseLibrary
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.tablet import Tablet

SPEC_XML = (Path(web_tablet.__file__).parent / "default_spec.xml").read_text()
# the same task with one problem feature fewer: applying it re-encodes every case
SMALLER_SPEC = SPEC_XML.replace(SPEC_XML[SPEC_XML.index('    <feature name="level"'):
                                         SPEC_XML.index('    <feature name="birdsLeft"')], "")


class ScriptedSession:
    """What the workstation's session does with the learner and the recorder, step by step."""

    def __init__(self, tmp_path, seed=3, library=None):
        self.library = library or CaseLibrary(tmp_path / "session.sqlite", "slingshot")
        self.learner = Learner(SPEC_XML, self.library, seed=seed, auto_fit=False)
        attachments = [Attachment(SPEC_ATTACHMENT, SPEC_XML.encode(), "application/xml")]
        snapshot = library_snapshot(self.library)
        if snapshot is not None:
            attachments.append(Attachment(LIBRARY_ATTACHMENT, snapshot, "application/json"))
        self.rec = Recorder(tmp_path / "session.mcap", session_id="scripted", attachments=attachments,
                            metadata={"learner": learner_metadata(self.learner)})
        self.levels = bundled_level_paths()
        self.level = 0
        self.tablet = Tablet(load_level(self.levels[0]))
        self.rng = random.Random(seed)
        self.t = 1_000.0
        self.mode()

    def mode(self):
        self.rec.record("/session/mode", {"mode": "teach", "level": self.tablet.level.name,
                                          "level_index": self.level, "strategy": self.learner.strategy,
                                          "k": self.learner.k})

    def _next_level_if_over(self):
        if self.tablet.game.phase in ("won", "lost"):
            self.level = (self.level + 1) % len(self.levels)
            self.tablet.load(load_level(self.levels[self.level]), self.level)
            self.mode()

    def _shoot(self, angle, power, source):
        state = self.tablet.state_packet()
        self.rec.record("/tablet/state", {"xml": state})
        start, end = self.tablet.screen.drag_for_launch(angle, power)
        touch, result = self.tablet.touch(start, end, source=source, run=True)
        self.rec.record("/tablet/touch", {"source": source, "xml": touch.packet, "duration_s": 0.5})
        self.rec.record("/tablet/shot_result", {"xml": result})
        return state, touch.packet, result

    def demonstrate(self):
        state, touch, result = self._shoot(self.rng.uniform(15, 65), self.rng.uniform(0.55, 1.0), "teacher")
        self.t += 7.0
        prov = {"source": "teacher", "level": self.tablet.level.name, "session": "scripted", "time": self.t}
        cid = self.learner.acquire(state, touch, prov)
        case = self.library.case(cid)
        self.rec.record("/learner/case_added", {"case_id": cid, "library_size": len(self.library),
                                                "state_xml": state, "touch_xml": touch, "provenance": prov,
                                                "problem": case.problem, "solution": case.solution})
        self.learner.revise(cid, result)
        o = self.learner.outcome(result)
        self.rec.record("/learner/case_revised", {"case_id": cid, "result_xml": result, "outcome": {
            "score": o.score, "killed": o.killed, "success": o.success, "log_score": o.log_score}})
        self.refit()
        self._next_level_if_over()

    def refit(self):
        self.learner.fit()
        self.rec.record("/learner/weights", {"weights": self.learner.weights, "n_cases": len(self.library),
                                             "method": self.learner.strategy})

    def darwin_turn(self):
        state = self.tablet.state_packet()
        proposal = self.learner.propose(state)
        r = proposal.retrieval
        self.rec.record("/learner/retrieval", {"strategy": r.strategy, "k": self.learner.k, "state_xml": state,
                                               "case_ids": list(r.case_ids), "distances": list(r.distances),
                                               "weights": r.weights, "confidence": r.confidence,
                                               "solution": proposal.solution})
        angle = proposal.solution["angle"]
        power = min(1.0, max(0.05, proposal.solution["power"]))
        _, touch, result = self._shoot(angle, power, "robot")
        self.t += 9.0
        prov = {"source": "robot", "level": self.tablet.level.name, "session": "scripted", "time": self.t}
        reused = r.case_ids[0]
        tid = self.learner.record_trial(state, touch, result, reused=reused, provenance=prov)
        o = self.learner.outcome(result)
        self.rec.record("/learner/trial", {"trial_id": tid, "state_xml": state, "touch_xml": touch,
                                           "provenance": prov, "reused": reused, "result_xml": result,
                                           "outcome": {"score": o.score, "killed": o.killed, "success": o.success},
                                           "retrieved": list(r.case_ids), "strategy": r.strategy})
        self._next_level_if_over()

    def use_strategy(self, strategy, k):
        self.learner.use_strategy(strategy, k)
        self.mode()

    def apply_spec(self, xml):
        self.learner.apply_spec(xml)
        self.rec.record("/learner/spec", {"xml": xml, "sha256": "", "task": self.library.task,
                                          "re_encoded": self.library.count(None)})

    def clear(self):
        self.library.clear()
        self.learner.fit()
        self.rec.record("/session/event", {"event": "library", "details": {"action": "clear"}})

    def close(self):
        self.rec.close()
        weights = self.learner.weights
        self.library.close()
        return weights


def teach(tmp_path, **kw) -> tuple[ScriptedSession, dict]:
    s = ScriptedSession(tmp_path, **kw)
    for _ in range(8):
        s.demonstrate()
    for _ in range(3):
        s.darwin_turn()
    s.use_strategy("knn", 3)
    s.darwin_turn()
    s.use_strategy("adaptive", 2)
    s.apply_spec(SMALLER_SPEC)
    for _ in range(3):
        s.demonstrate()
    s.darwin_turn()
    return s, s.close()


def test_replay_rebuilds_the_same_library_and_weights(tmp_path):
    session, weights = teach(tmp_path)
    result = replay(read_log(session.rec.path), tmp_path / "replayed.sqlite")
    try:
        assert result.mismatches == []
        assert (result.demonstrations, result.trials, result.revisions, result.specs) == (11, 5, 11, 1)
        assert result.fits_checked == 11 and result.retrievals == 5 and result.strategy_changes == 2
        assert verify(result.library, tmp_path / "session.sqlite") == []
        assert result.learner.weights == weights  # exactly: same cases, same fits, same seeds
        assert result.learner.spec.problem_names == ["score", "birdsLeft", "pigsLeft", "pigs"]
        assert (result.learner.strategy, result.learner.k) == ("adaptive", 2)
    finally:
        result.library.close()


def test_verify_finds_a_changed_library(tmp_path):
    session, _ = teach(tmp_path)
    db = sqlite3.connect(tmp_path / "session.sqlite")
    db.execute("UPDATE cases SET score = score + 1 WHERE id = 3")
    db.commit()
    db.close()
    result = replay(read_log(session.rec.path))
    try:
        differences = verify(result.library, tmp_path / "session.sqlite")
        assert len(differences) == 1 and differences[0].startswith("case 3: outcome differs")
        assert verify(result.library, tmp_path / "nope.sqlite") == [f"{tmp_path / 'nope.sqlite'}: no such library file"]
    finally:
        result.library.close()


def test_a_library_that_had_cases_at_start_is_replayed_too(tmp_path):
    first = tmp_path / "first"
    first.mkdir()
    session, _ = teach(first)
    second = tmp_path / "second"
    second.mkdir()
    s = ScriptedSession(second, library=CaseLibrary(first / "session.sqlite", "slingshot"))
    s.demonstrate()
    s.darwin_turn()
    weights = s.close()
    result = replay(read_log(s.rec.path))
    try:
        assert result.start_cases == 16 and result.mismatches == []
        assert verify(result.library, first / "session.sqlite") == []
        assert result.learner.weights == weights
    finally:
        result.library.close()


def test_replay_reports_a_recording_that_disagrees(tmp_path):
    """A recording whose encodings do not match what its packets encode to is flagged, not trusted."""
    s = ScriptedSession(tmp_path)
    s.demonstrate()
    state = s.tablet.state_packet()
    s.rec.record("/learner/case_added", {"case_id": 99, "library_size": 2, "state_xml": state,
                                         "touch_xml": s.library.case(1).solution_xml, "provenance": {"source": "teacher"},
                                         "problem": {"score": -1}})
    s.close()
    result = replay(read_log(s.rec.path))
    try:
        assert any("replayed id 2, recorded 99" in m for m in result.mismatches)
        assert any("problem encodes to" in m for m in result.mismatches)
    finally:
        result.library.close()


def test_replay_command_line(tmp_path, capsys):
    session, _ = teach(tmp_path)
    out = tmp_path / "out.sqlite"
    assert main(["replay", str(session.rec.path), "--library", str(out), "--verify",
                 str(tmp_path / "session.sqlite"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["cases_in_library"] == 11 and report["trials_in_library"] == 5 and report["differences"] == []
    assert CaseLibrary(out, "slingshot").count(None) == 16
    assert main(["replay", str(session.rec.path), "--library", str(out)]) == 2  # never into an existing file
    assert "exists already" in capsys.readouterr().out
    assert main(["replay", str(session.rec.path)]) == 0
    assert "replay matches the recording" in capsys.readouterr().out


def test_a_recording_without_a_spec_is_refused(tmp_path):
    with Recorder(tmp_path / "nospec.mcap", session_id="n") as rec:
        rec.record("/tablet/state", {"xml": "<state/>"})
    with pytest.raises(ReplayError, match="names no feature spec"):
        replay(read_log(tmp_path / "nospec.mcap"))


def test_a_cleared_library_is_replayed_and_a_switched_one_reported(tmp_path):
    s = ScriptedSession(tmp_path)
    s.demonstrate()
    s.demonstrate()
    s.clear()
    s.demonstrate()
    s.rec.record("/session/event", {"event": "library", "details": {"action": "open", "path": "other.sqlite"}})
    weights = s.close()
    result = replay(read_log(s.rec.path))
    try:
        assert result.clears == 1 and len(result.library) == 1
        assert verify(result.library, tmp_path / "session.sqlite") == []
        assert result.learner.weights == weights
        assert len(result.mismatches) == 1 and "switched to library 'other.sqlite' (open)" in result.mismatches[0]
    finally:
        result.library.close()


def test_replay_of_a_file_that_is_not_a_recording(tmp_path, capsys):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x00" * 100)
    assert main(["replay", str(bad)]) == 2
    assert "not an MCAP file" in capsys.readouterr().out


def _retrieval_payload(state, proposal, k):
    r = proposal.retrieval
    return {"strategy": r.strategy, "k": k, "state_xml": state, "case_ids": list(r.case_ids),
            "distances": list(r.distances), "weights": r.weights, "confidence": r.confidence,
            "solution": proposal.solution, "seed": r.seed, "fit": r.fit}


def _weights_payload(fit):
    return {"weights": fit.weights, "n_cases": fit.n_cases, "n_trials": fit.n_trials, "fit": fit.number,
            "method": "adaptive"}


def test_fits_and_retrievals_that_crossed_in_the_session_replay_exactly(tmp_path):
    """The session fits on one thread and retrieves on another: a fit may be recorded after a case it
    never saw, before a retrieval that still used the model before it, or after one that already used
    it. Each fit says what it saw and each retrieval which fit answered it, so replay makes them again."""
    s = ScriptedSession(tmp_path)
    s.learner.use_strategy("adaptive", 2)
    s.mode()
    for _ in range(8):
        s.demonstrate()
    start = s.tablet.state_packet()  # three more demonstrations of one state: they tie
    for angle in (30.0, 45.0, 60.0):
        tablet = Tablet(load_level(s.levels[s.level]), s.level)
        state = tablet.state_packet()
        start_px, end_px = tablet.screen.drag_for_launch(angle, 0.8)
        touch, _ = tablet.touch(start_px, end_px, run=True)
        cid = s.learner.acquire(state, touch.packet, {"source": "teacher", "session": "scripted"})
        s.rec.record("/learner/case_added", {"case_id": cid, "library_size": len(s.library), "state_xml": state,
                                             "touch_xml": touch.packet, "provenance": vars(s.library.case(cid).provenance)})
    fit_a = s.learner.fit(n_cases=len(s.library) - 1)  # a fit that began before the last case was committed
    s.rec.record("/learner/weights", _weights_payload(fit_a))
    r1 = s.learner.propose(state, seed=11)  # answered by fit A ...
    fit_b = s.learner.fit()  # ... while fit B ran, and was announced first
    s.rec.record("/learner/weights", _weights_payload(fit_b))
    by_b = s.learner.propose(state, seed=11).retrieval  # what fit B would have answered
    s.rec.record("/learner/retrieval", _retrieval_payload(state, r1, 2))
    fit_c = s.learner.fit()
    r2 = s.learner.propose(start, seed=12)  # answered by fit C, announced before C was
    s.rec.record("/learner/retrieval", _retrieval_payload(start, r2, 2))
    s.rec.record("/learner/weights", _weights_payload(fit_c))
    r3 = s.learner.propose(state, seed=13)
    s.rec.record("/learner/retrieval", _retrieval_payload(state, r3, 2))
    assert r1.retrieval.fit < fit_b.number and r2.retrieval.fit == fit_c.number
    assert (by_b.confidence, by_b.distances) != (r1.retrieval.confidence, r1.retrieval.distances)
    assert r1.retrieval.distances[0] == r1.retrieval.distances[1]  # a tie, broken by the seed
    weights = s.close()
    result = replay(read_log(s.rec.path))
    try:
        assert result.mismatches == [] and result.retrievals == 3
        assert result.learner.weights == weights
    finally:
        result.library.close()
    recorded = [m.payload for m in read_log(s.rec.path).log_messages({"/learner/retrieval"})]
    recorded[0]["seed"] = 12  # another tie-break than the session's: replay must notice
    assert _replays_with_mismatch(tmp_path, s.rec.path, recorded)


def _replays_with_mismatch(tmp_path, path, retrievals) -> bool:
    """Rewrite the recording with these retrieval payloads; does `teachpad replay` exit 1?"""
    from recording.recover import rewrite

    got = read_log(path)
    it = iter(retrievals)
    for i, m in enumerate(got.messages):
        if got.channels[m.channel_id].topic == "/learner/retrieval":
            got.messages[i] = type(m)(m.channel_id, m.log_time, json.dumps(next(it)).encode(),
                                      m.publish_time, m.sequence)
    changed = tmp_path / "changed.mcap"
    with open(changed, "wb") as f:
        rewrite(got, f)
    return main(["replay", str(changed)]) == 1
