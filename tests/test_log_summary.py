"""`teachpad log summary`: growth, demonstrations, trials, scores and interaction time from a recording
with a controlled clock, so every number is known in advance."""
from __future__ import annotations

import csv
import json
import math

import pytest
from PIL import Image

from app.cli import main
from recording.reader import read_log
from recording.summary import IDLE_GAP_S, summarize
from recording.writer import Recorder

CASE = {"state_xml": "<state/>", "touch_xml": "<touch/>", "provenance": {"source": "teacher"}}


def trial(score, success, strategy):
    return {"state_xml": "<state/>", "touch_xml": "<touch/>", "provenance": {"source": "robot"},
            "outcome": {"score": score, "success": success}, "strategy": strategy}


@pytest.fixture
def recording(tmp_path):
    path = tmp_path / "2026-01-01T00-00-00-sum.mcap"
    rec = Recorder(path, session_id="sum")
    clock = {"t": 0.0}
    rec.now_ns = lambda: int(1e18 + clock["t"] * 1e9)
    events = [
        (0, "/session/mode", {"mode": "teach", "level": "01-direct", "strategy": "adaptive", "k": 4}),
        (5, "/tablet/touch", {"source": "teacher", "xml": "<touch/>", "duration_s": 0.6}),
        (6, "/learner/case_added", {**CASE, "case_id": 1, "library_size": 1}),
        (10, "/tablet/shot_result", {"xml": "<shotResult/>"}),
        (12, "/learner/trial", trial(10000.0, True, "adaptive")),
        (12 + IDLE_GAP_S + 28, "/tablet/touch", {"source": "teacher", "xml": "<touch/>", "duration_s": 0.4}),
        (101, "/learner/case_added", {**CASE, "case_id": 2, "library_size": 2}),
        (102, "/session/mode", {"mode": "darwin", "level": "02-tower", "strategy": "knn", "k": 4}),
        (110, "/learner/trial", trial(0.0, False, "knn")),
        (111, "/tablet/state", {"xml": "<state/>"}),  # not an interaction
    ]
    for t, topic, payload in events:
        clock["t"] = t
        rec.record(topic, payload)
    rec.close()
    return path


def test_summary_numbers(recording):
    s = summarize(read_log(recording))
    assert s.session_id == "sum" and s.finished and s.duration_s == pytest.approx(111)
    assert s.final["library_size"] == 2 and s.final["demonstrations"] == 2 and s.final["trials"] == 2
    assert s.final["mean_trial_log_score"] == pytest.approx(math.log10(10001) / 2)
    # active time: every gap up to IDLE_GAP_S between interactions, the 88 s pause left out
    assert s.interaction_s == pytest.approx(5 + 1 + 4 + 2 + 1 + 1 + 8)
    assert s.by_level["01-direct"].interaction_s == pytest.approx(14)
    assert s.by_level["02-tower"].interaction_s == pytest.approx(8)
    assert s.by_strategy["adaptive"].interaction_s == pytest.approx(14)
    assert s.by_strategy["knn"].as_dict() == {"demonstrations": 0, "trials": 1, "trial_successes": 0,
                                              "mean_trial_log_score": 0.0, "interaction_s": 8.0}
    assert s.by_level["01-direct"].demonstrations == 2 and s.by_level["01-direct"].trials == 1
    assert s.teacher_drag_s == pytest.approx(1.0)
    assert [r["event"] for r in s.rows] == ["mode:teach", "demonstration", "trial", "demonstration",
                                            "mode:darwin", "trial"]
    assert [r["library_size"] for r in s.rows] == [0, 1, 1, 2, 2, 2]


def test_summary_command_writes_csv_and_png(recording, tmp_path, capsys):
    out_csv, png = tmp_path / "timeline.csv", tmp_path / "growth.png"
    assert main(["log", "summary", str(recording), "--csv", str(out_csv), "--png", str(png)]) == 0
    text = capsys.readouterr().out
    assert "2 cases from 2 demonstrations; 2 trials" in text and "interaction time 22.0 s" in text
    rows = list(csv.DictReader(out_csv.open()))
    assert [r["event"] for r in rows][1:3] == ["demonstration", "trial"]
    assert rows[2]["score_gained"] == "10000.0" and rows[2]["strategy"] == "adaptive"
    with Image.open(png) as im:
        assert im.size[0] > 600 and im.size[1] > 400
    assert main(["log", "summary", str(recording), "--json", "--png", str(png)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["by_strategy"]["adaptive"]["trials"] == 1 and report["final"]["trials"] == 2


def test_summary_of_an_unfinished_log_says_so(recording, tmp_path, capsys):
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert main(["log", "summary", str(cut), "--png", str(tmp_path / "c.png")]) == 0
    out = capsys.readouterr().out
    assert "NOT finished" in out and "problem:" in out


def test_layout_names_only_recorded_fields(tmp_path, capsys):
    out = tmp_path / "layout.json"
    assert main(["log", "layout", "-o", str(out)]) == 0
    layout = json.loads(out.read_text())
    urdf = layout["configById"]["3D!darwin"]["layers"]["darwin"]
    assert urdf["layerId"] == "foxglove.Urdf" and urdf["filePath"].endswith("darwin.urdf")
    paths = [p["value"] for panel in layout["configById"].values() for p in panel.get("paths", [])]
    assert "/learner/metrics.library_size" in paths
    from recording.layout import _path

    with pytest.raises(ValueError, match="does not write"):
        _path("/learner/metrics", "no_such_field", "x")


def test_readme_documents_every_topic():
    from pathlib import Path

    from recording.topics import TOPICS

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme[readme.index("## Recordings"):]
    for t in TOPICS.values():
        assert f"| `{t.name}` | `{t.schema_name}` | {'yes' if t.library_changing else ''} |" in section
