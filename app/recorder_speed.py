"""The recorder's part of `teachpad bench speed`: what recording costs the app and what a crash loses.

- the producer-side cost of `record()` per message kind (what the 30 Hz loop and the event thread pay);
- the whole CPU cost (caller and writer thread) of a worst-case session stream per 30 Hz frame, as a
  share of the frame period, and the real workstation's CPU with and without recording while Darwin
  plays: the recording overhead on the app (target < 5 %);
- what kill -9 loses: a real subprocess records the stream and library events of every kind, is killed at
  a random moment, the file is recovered, and the loss is the time between the last message it recorded
  and the last one recovered, and any library event whose record() had returned;
- recovery speed and the file size per session hour.
The app includes `section` among its bench sections (bench cannot import the app).
"""
from __future__ import annotations

import os
import random
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FRAME_HZ = 30.0
STATE_EVERY = 3  # state packets at 10 Hz
KILL_RUNS = 5
STATE_XML = ("<state seq='{seq}' time='1.0' level='01-direct' levelIndex='0' attempt='1' score='0' birdsLeft='3' "
             "pigsLeft='2' phase='aiming'><slingshot x='-8.0' y='-2.5' anchorX='-8.15' anchorY='-1.7'/><birds>"
             + "".join(f"<bird id='bird{i}' type='BirdRed' state='waiting' x='-9.{i}' y='-3.2'/>" for i in range(3))
             + "</birds><pigs>" + "".join(f"<pig id='pig{i}' type='BasicSmall' x='{4 + i}.0' y='-3.27' angle='0.0' "
                                         f"health='1.0'/>" for i in range(2))
             + "</pigs><blocks>" + "".join(f"<block id='block{i}' type='RectFat' material='wood' x='5.{i}' y='-2.7' "
                                           f"angle='90.0' health='0.8'/>" for i in range(12)) + "</blocks></state>")
CASE = {"case_id": 1, "library_size": 1, "state_xml": STATE_XML, "touch_xml": "<touch/>",
        "provenance": {"source": "teacher", "level": "01-direct", "session": "bench", "time": 0.0}}


def _frame(rec, transforms, i: int) -> None:
    """What one 30 Hz frame of a session gives the recorder when Darwin moves all the time (the worst
    case: joint states and /tf every frame, a state packet every third)."""
    from robot.model import SITTING_POSE

    q = {**SITTING_POSE, "r_el": -0.5 - 0.3 * ((i % 60) / 60.0)}
    t = rec.now_ns()
    rec.record("/robot/joint_states", transforms.joint_states(q, t), t)
    rec.record("/tf", transforms.frame_transforms(q, t), t)
    if i % STATE_EVERY == 0:
        rec.record("/tablet/state", {"seq": i, "xml": STATE_XML.format(seq=i), "phase": "aiming"})


def _per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n


def section():
    from bench.speed import Measurement
    from app.log_reader import read_log, recover
    from app.recorder import Recorder
    from app.recorder_tf import RobotTransforms

    out: list[Measurement] = []
    sec = "recorder"
    with tempfile.TemporaryDirectory() as d:
        tr = RobotTransforms()
        with Recorder(Path(d) / "calls.mcap", session_id="bench") as rec:
            state = _per_call(lambda i: rec.record("/tablet/state", {"seq": i, "xml": STATE_XML}), 2000)
            from robot.model import SITTING_POSE

            tf = _per_call(lambda i: rec.record("/tf", tr.frame_transforms(SITTING_POSE, i)), 500)
            case = _per_call(lambda i: rec.record("/learner/case_added", {**CASE, "case_id": i}), 100)
        out += [Measurement(sec, "record() of a state packet (caller)", state * 1e6, "us"),
                Measurement(sec, "record() of /tf, FK included (caller)", tf * 1e6, "us"),
                Measurement(sec, "record() of a case, until flushed (caller)", case * 1e3, "ms")]

        frames = 900  # 30 s of session
        with Recorder(Path(d) / "stream.mcap", session_id="bench") as rec:
            cpu0, wall0 = time.process_time(), time.perf_counter()
            for i in range(frames):
                _frame(rec, tr, i)
            rec.close()  # the writer thread's work is part of the cost
            cpu = time.process_time() - cpu0
            wall = time.perf_counter() - wall0
        size = (Path(d) / "stream.mcap").stat().st_size
        per_frame = cpu / frames
        out += [Measurement(sec, "CPU per 30 Hz frame, Darwin moving (all threads)", per_frame * 1e3, "ms",
                            note=f"wall {wall / frames * 1e3:.2f} ms"),
                Measurement(sec, "recording overhead on the 33.3 ms frame", 100 * per_frame * FRAME_HZ, "%",
                            target="< 5 %"),
                Measurement(sec, "file size per session hour, Darwin moving", size / (frames / FRAME_HZ) * 3600 / 1e6,
                            "MB")]

        ab = {False: [], True: []}
        for i in range(AB_PAIRS):  # alternated, so a slow spell of the machine hits both
            for record in (False, True):
                ab[record].append(workstation_cpu(Path(d) / f"{i}", record))
        off, on = statistics.median(ab[False]), statistics.median(ab[True])
        out += [Measurement(sec, "workstation CPU per second, Darwin playing, not recording", off * 1e3, "ms/s"),
                Measurement(sec, "workstation CPU per second, Darwin playing, recording", on * 1e3, "ms/s"),
                Measurement(sec, "recording overhead on the workstation's CPU", 100 * (on - off) / off, "%",
                            target="< 5 %", note=f"medians of {AB_PAIRS} alternated runs of {AB_SECONDS:.0f} s; "
                            "the spread between runs is of the same order")]

        runs = [kill9_loss(Path(d) / f"killed{i}.mcap", seed=i) for i in range(KILL_RUNS)]
        lost = sorted(r["lost_s"] for r in runs)
        out += [Measurement(sec, f"kill -9: time lost, median of {KILL_RUNS} kills", statistics.median(lost) * 1e3,
                            "ms", target="<= 1000 ms", note=f"worst {lost[-1] * 1e3:.0f} ms; "
                            f"{sum(r['lost_messages'] for r in runs)} of {sum(r['sent'] for r in runs)} stream "
                            f"messages, {sum(r['events_lost'] for r in runs)} of {sum(r['events'] for r in runs)} "
                            "library events (cases, revisions, trials, fits, specs, clears) lost"),
                Measurement(sec, "kill -9: recovery of the killed file", statistics.median(
                    r["recover_s"] for r in runs) * 1e3, "ms")]

        big = Path(d) / "big.mcap"
        with Recorder(big, session_id="bench", flush_interval_s=3600) as rec:
            for i in range(20000):
                rec.record("/tablet/state", {"seq": i, "xml": STATE_XML.format(seq=i)})
        data = big.read_bytes()
        big.write_bytes(data[: len(data) - 200])  # footer and summary gone
        t0 = time.perf_counter()
        report = recover(big)
        dt = time.perf_counter() - t0
        if not report.recovered or len(read_log(big).messages) != 20000:
            raise RuntimeError(f"recovery benchmark lost messages: {report.describe()}")
        out.append(Measurement(sec, "recovery of 20k state packets", 20000 / dt / 1e3, "k msg/s",
                               note=f"{len(data) / 1e6:.1f} MB in {dt:.2f} s"))
    return out


def library_event(n: int) -> tuple[str, dict]:
    """The n-th library event of the kill -9 child, every kind in turn, each carrying `n`."""
    kinds = [("/learner/case_added", {**CASE, "case_id": n}),
             ("/learner/case_revised", {"case_id": n, "outcome": {"score": 100.0, "killed": 1, "success": False}}),
             ("/learner/trial", {"trial_id": n, "state_xml": STATE_XML, "touch_xml": "<touch/>",
                                 "provenance": {"source": "robot"}, "outcome": {"score": 0.0}}),
             ("/learner/weights", {"weights": {"level": 0.5, "pigs": 1.5}, "n_cases": n}),
             ("/learner/spec", {"xml": "<taskSpec/>", "sha256": "0" * 64, "re_encoded": n}),
             ("/session/event", {"event": "library", "details": {"action": "clear"}})]
    name, payload = kinds[(n - 1) % len(kinds)]
    return name, {**payload, "bench_n": n}


CHILD = """
import sys
from app.recorder import Recorder
from app.recorder_speed import _frame, library_event
from app.recorder_tf import RobotTransforms
rec = Recorder(sys.argv[1], session_id="killed")
tr = RobotTransforms()
i = n = 0
while True:
    _frame(rec, tr, i)
    if i % 60 == 0:  # a library event every 2 s: the 0.5 s timer bounds the loss between them
        n += 1
        rec.record(*library_event(n))
    sys.stdout.write(f"{i} {rec.now_ns()} {n}\\n")
    sys.stdout.flush()
    i += 1
    t = (i / 30.0) - (rec.now_ns() - rec._t0_wall) / 1e9
    if t > 0:
        import time; time.sleep(t)
"""


def kill9_loss(path: Path, seed: int | None = None) -> dict:
    """Run a recording subprocess at the app's rates (a library event of every kind in turn, one every
    2 s), kill -9 it 3-8 s in, recover, measure the loss: stream time, and library events whose record()
    had returned."""
    from app.log_reader import read_log, recover
    from app.recorder import is_library_event

    frames = random.Random(seed).randint(90, 240)
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True)
    last = None
    for line in proc.stdout:
        last = line.split()
        if int(last[0]) >= frames:
            break
    os.kill(proc.pid, signal.SIGKILL)
    for line in proc.stdout:  # anything it managed to say before it died
        last = line.split()
    proc.wait()
    sent_frames, sent_t, events = int(last[0]) + 1, int(last[1]), int(last[2])
    t0 = time.perf_counter()
    report = recover(path)
    recover_s = time.perf_counter() - t0
    got = read_log(path)
    recovered_t = max((m.log_time for m in got.messages), default=0)
    recorded = {m.payload.get("bench_n") for m in got.log_messages() if is_library_event(m.topic, m.payload)}
    streamed = sent_frames * 2 + -(-sent_frames // STATE_EVERY)  # joint states and /tf, state packets
    in_file = sum(1 for m in got.log_messages({"/robot/joint_states", "/tf", "/tablet/state"}))
    return {"lost_s": max(0.0, (sent_t - recovered_t) / 1e9), "sent": streamed,
            "lost_messages": max(0, streamed - in_file), "events": events,
            "events_lost": len(set(range(1, events + 1)) - recorded), "recover_s": recover_s,
            "recovered": report.recovered}


AB_SECONDS = 5.0
AB_PAIRS = 2


def workstation_cpu(tmp: Path, record: bool) -> float:
    """Process CPU seconds per wall second of a workstation with one client while Darwin plays turn
    after turn (the session's busiest state: motion, joint states and /tf at 30 Hz), recording or not."""
    from app.server import Workstation
    from app.session import Settings
    from app.speed import Browser, _teacher_shot, _wait

    tmp.mkdir(parents=True, exist_ok=True)
    tag = "on" if record else "off"
    ws = Workstation(port=0, library_path=tmp / f"ab-{tag}.sqlite", logs_dir=tmp / f"ab-{tag}" if record else None,
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    try:
        client = Browser(ws.port)
        _wait(lambda: ws.server.get_clients())
        s = ws.session
        _wait(lambda: s.phase == "teacher" and s.tablet.game.phase == "aiming", 30)
        _teacher_shot(s)
        s.worker.wait_idle()
        c0, t0 = time.process_time(), time.perf_counter()
        while time.perf_counter() - t0 < AB_SECONDS:
            _wait(lambda: s.phase in ("teacher", "over"), 30)
            if s.phase == "over" or s.tablet.game.phase != "aiming":
                s.restart_level()
            s.start_darwin_turn()
            _wait(lambda: s.phase not in ("teacher",), 2)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        client.close()
    finally:
        ws.stop()
    return cpu / wall
