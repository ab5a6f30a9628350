"""A recording survives its writer being killed: kill -9 loses at most what came after the last flush and
no library event; SIGTERM and SIGINT leave a finished file. The writer is a real subprocess."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from recording.reader import in_use, is_finished, read_log
from recording.recover import recover, recover_unfinished
from children import Deadline, ctrl_c_as_in_a_terminal

# What every child starts with: a Recorder that reports each flush (after it reached the file) on stdout.
REPORTING = textwrap.dedent("""
    import sys, threading
    from recording.writer import Recorder

    out = threading.Lock()

    def say(*words):
        with out:  # one line per write, whichever thread speaks
            sys.stdout.write(" ".join(map(str, words)) + "\\n")
            sys.stdout.flush()

    class Reporting(Recorder):
        def _flush(self):
            super()._flush()
            say("flushed", self.messages)
""")

# The child: a thread streaming state packets, the main thread committing cases; then it says "ready"
# and keeps streaming.
CHILD = REPORTING + textwrap.dedent("""
    from recording.writer import install_shutdown

    rec = Reporting(sys.argv[1], session_id="crash", flush_interval_s=float(sys.argv[3]))
    if sys.argv[4] == "handlers":
        install_shutdown(rec)
    state = "<state seq='{}' phase='aiming'/>"

    def stream():
        i = 0
        while rec.record("/tablet/state", {"seq": i, "xml": state.format(i)}):
            say("state", i)
            i += 1
            threading.Event().wait(0.002)

    threading.Thread(target=stream, daemon=True).start()
    for c in range(int(sys.argv[2])):
        rec.record("/learner/case_added", {"case_id": c + 1, "library_size": c + 1, "state_xml": state,
                                            "touch_xml": "<touch/>", "provenance": {"source": "teacher"}})
        say("case", c + 1)
    say("ready")
    try:
        sys.stdin.read()
    except KeyboardInterrupt:
        say("interrupted")
        raise SystemExit(130)
""")


def _run_until_ready(path, cases: int, flush_s: float, handlers: bool):
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path), str(cases), str(flush_s),
                             "handlers" if handlers else "plain"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            preexec_fn=ctrl_c_as_in_a_terminal)
    proc.deadline = Deadline(proc)
    lines = []
    for line in proc.stdout:
        lines.append(line.split())
        if lines[-1] == ["ready"]:
            break
    else:
        proc.deadline.check()
        raise AssertionError(f"child ended early: {lines[-5:]}")
    # let it stream past the last case (through at least one timed flush), so the signal lands mid-stream
    states = flushes = 0
    for line in proc.stdout:
        lines.append(line.split())
        states += lines[-1][0] == "state"
        flushes += lines[-1][0] == "flushed"
        if states >= 50 and (flushes >= 1 or flush_s > 1):
            break
    return proc, lines


def _finish(proc, lines):
    lines += [line.split() for line in proc.stdout]
    proc.wait(timeout=30)
    proc.deadline.check()
    return lines


def test_kill_9_keeps_every_flushed_event_and_every_case(tmp_path):
    path = tmp_path / "killed.mcap"
    proc, lines = _run_until_ready(path, cases=5, flush_s=0.2, handlers=False)
    assert in_use(path)  # the live writer holds the lock: startup recovery leaves it alone
    assert recover_unfinished(tmp_path) == []
    from app.cli import main

    assert main(["recover", str(path)]) == 2  # and so does the command, saying why
    os.kill(proc.pid, signal.SIGKILL)
    lines = _finish(proc, lines)
    assert proc.returncode == -signal.SIGKILL
    flushed = max(int(w[1]) for w in lines if w[0] == "flushed")
    last_state_sent = max(int(w[1]) for w in lines if w[0] == "state")
    assert not is_finished(path)

    reports = recover_unfinished(tmp_path)
    assert [r.path for r in reports] == [path] and reports[0].recovered
    got = read_log(path)
    assert got.finished and not got.problems  # now a valid, indexed file
    messages = list(got.log_messages())
    assert len(messages) >= flushed  # every message of every flush
    cases = [m.payload["case_id"] for m in messages if m.topic == "/learner/case_added"]
    assert cases == [1, 2, 3, 4, 5]
    states = [m.payload["seq"] for m in messages if m.topic == "/tablet/state"]
    assert states == list(range(len(states)))  # a prefix, nothing out of order or duplicated
    assert len(states) - 1 <= last_state_sent


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_and_sigint_finish_the_file(tmp_path, signum):
    path = tmp_path / "stopped.mcap"
    proc, lines = _run_until_ready(path, cases=2, flush_s=5.0, handlers=True)
    os.kill(proc.pid, signum)
    lines = _finish(proc, lines)
    if signum == signal.SIGTERM:
        assert proc.returncode == -signal.SIGTERM  # still terminated by the signal, as before
    else:
        assert ["interrupted"] in lines and proc.returncode == 130  # KeyboardInterrupt still raised
    assert is_finished(path)  # readable by the stock reader, nothing to recover
    got = read_log(path)
    assert got.finished and not got.problems
    states = [m.payload["seq"] for m in got.log_messages({"/tablet/state"})]
    sent = [int(w[1]) for w in lines if w[0] == "state"]
    assert states[: len(sent)] == sent  # nothing recorded before the signal was lost
    assert [m.payload["case_id"] for m in got.log_messages({"/learner/case_added"})] == [1, 2]


def test_recover_command_line_on_a_killed_log(tmp_path, capsys):
    from app.cli import main

    path = tmp_path / "cli.mcap"
    proc, lines = _run_until_ready(path, cases=1, flush_s=0.2, handlers=False)
    os.kill(proc.pid, signal.SIGKILL)
    _finish(proc, lines)
    assert main(["recover", str(path)]) == 0
    out = capsys.readouterr().out
    assert "recovered" in out and str(path) in out
    assert is_finished(path)
    assert main(["recover", str(path)]) == 0  # a finished file: nothing to do, says so
    assert "already finished" in capsys.readouterr().out
    assert recover(path).recovered  # recovering a finished file is harmless too


# A teaching session on the real game, learner and SQLite library, recording as the workstation does;
# the parent kills it at a random moment while cases are being committed.
SESSION_CHILD = REPORTING + textwrap.dedent("""
    import random
    from pathlib import Path
    import web_tablet
    from recording.learner_state import SPEC_ATTACHMENT, learner_metadata
    from recording.writer import Attachment
    from learner.core import Learner
    from learner.library import CaseLibrary
    from web_tablet.level import load_level
    from web_tablet.levels import bundled_level_paths
    from web_tablet.tablet import Tablet

    spec = (Path(web_tablet.__file__).parent / "default_spec.xml").read_text()
    learner = Learner(spec, CaseLibrary(sys.argv[2], "slingshot"), auto_fit=False)
    rec = Reporting(sys.argv[1], session_id="killed", flush_interval_s=0.2,
                    attachments=[Attachment(SPEC_ATTACHMENT, spec.encode(), "application/xml")],
                    metadata={"learner": learner_metadata(learner)})
    levels = bundled_level_paths()
    tablet = Tablet(load_level(levels[0]))
    rng = random.Random(int(sys.argv[3]))
    n = 0
    while True:
        if tablet.game.phase in ("won", "lost"):
            n += 1
            tablet.load(load_level(levels[n % len(levels)]), n % len(levels))
        state = tablet.state_packet()
        rec.record("/tablet/state", {"xml": state})
        start, end = tablet.screen.drag_for_launch(rng.uniform(20, 60), rng.uniform(0.6, 1.0))
        touch, result = tablet.touch(start, end, run=True)
        rec.record("/tablet/touch", {"source": "teacher", "xml": touch.packet})
        cid = learner.acquire(state, touch.packet, {"source": "teacher", "level": tablet.level.name})
        say("committed", cid)
        case = learner.library.case(cid)
        rec.record("/learner/case_added", {"case_id": cid, "library_size": len(learner.library),
                                           "state_xml": state, "touch_xml": touch.packet,
                                           "provenance": vars(case.provenance)})
        learner.revise(cid, result)
        o = learner.outcome(result)
        rec.record("/learner/case_revised", {"case_id": cid, "outcome": {"score": o.score, "killed": o.killed,
                                                                          "success": o.success}})
""")


@pytest.mark.parametrize("seed", [1, 2])
def test_kill_9_mid_teaching_recovers_every_committed_case(tmp_path, seed):
    from recording.replay import replay, verify
    from learner.library import CaseLibrary

    path, library = tmp_path / "teach.mcap", tmp_path / "library.sqlite"
    proc = subprocess.Popen([sys.executable, "-c", SESSION_CHILD, str(path), str(library), str(seed)],
                            stdout=subprocess.PIPE, text=True)
    deadline = Deadline(proc)
    kill_after = 3 + seed * 2  # kill right after a commit: before its case reaches the recording
    lines = []
    for line in proc.stdout:
        lines.append(line.split())
        if lines[-1] == ["committed", str(kill_after)]:
            os.kill(proc.pid, signal.SIGKILL)
            break
    lines += [line.split() for line in proc.stdout]
    proc.wait(timeout=30)
    deadline.check()
    assert proc.returncode == -signal.SIGKILL
    flushed = max(int(w[1]) for w in lines if w[0] == "flushed")

    report = recover(path)
    assert report.recovered and report.messages >= flushed
    got = read_log(path)
    with CaseLibrary(library, "slingshot") as lib:
        committed = [c.id for c in lib.cases()]
        revised = [c.id for c in lib.cases() if c.outcome is not None]
    assert len(committed) >= kill_after
    in_log = [m.payload["case_id"] for m in got.log_messages({"/learner/case_added"})]
    assert in_log == committed  # every committed case, in order, none twice
    assert sorted(m.payload["case_id"] for m in got.log_messages({"/learner/case_revised"})) == revised
    from_library = [m.payload["case_id"] for m in got.log_messages({"/learner/case_added"})
                    if m.payload.get("recovered")]
    assert all(i >= kill_after for i in from_library)  # what was recorded before the kill stays as recorded
    result = replay(got)  # and the recovered log rebuilds that library exactly
    try:
        assert result.mismatches == [] and verify(result.library, library) == []
    finally:
        result.library.close()


def test_sigterm_to_teachpad_serve_leaves_a_finished_recording(tmp_path):
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    logs = tmp_path / "logs"
    proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port), "--logs", str(logs),
                             "--library", str(tmp_path / "library.sqlite")], stdout=subprocess.PIPE, text=True,
                            preexec_fn=ctrl_c_as_in_a_terminal)
    deadline = Deadline(proc)
    path = None
    for line in proc.stdout:
        if line.startswith("teachpad: recording to "):
            path = line.split("recording to ", 1)[1].strip()
        if "the workstation is at" in line:
            break
    assert path is not None, "serve did not say where it records"
    os.kill(proc.pid, signal.SIGTERM)
    proc.communicate(timeout=60)
    deadline.check()
    assert proc.returncode == -signal.SIGTERM
    assert is_finished(path)
    got = read_log(path)
    events = [m.payload["event"] for m in got.log_messages({"/session/event"})]
    assert events[0] == "session_start" and events[-1] == "session_end"
    assert {a.name for a in got.attachments} >= {"feature_spec.xml", "darwin.urdf"}
    assert got.metadata_dict()["learner"]["task"] == "slingshot"
