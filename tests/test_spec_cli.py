"""`teachpad spec check FILE [--packet SAMPLE.xml]`: exit 0 and a summary, or exit 1 and the problems."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from app.cli import main
from learner_specs import SMALL_SPEC

DEFAULT_SPEC = Path(__file__).resolve().parent.parent / "web_tablet" / "default_spec.xml"


def test_good_spec_prints_a_summary(capsys):
    assert main(["spec", "check", str(DEFAULT_SPEC)]) == 0
    out = capsys.readouterr().out
    assert "spec 'slingshot' is valid" in out
    assert "pigs: pointset, metric pointset, learned" in out and "angle: float, metric circular" in out
    assert "retrieval adaptive, k=1" in out


def test_good_spec_with_sample_packets(tmp_path, capsys):
    spec = tmp_path / "toy.xml"
    spec.write_text(SMALL_SPEC)
    state = tmp_path / "state.xml"
    state.write_text('<state score="3"><pigs><pig x="1" y="2"/></pigs></state>')
    touch = tmp_path / "touch.xml"
    touch.write_text('<touch><launch angle="12.5"/></touch>')
    assert main(["spec", "check", str(spec), "--packet", str(state), "--packet", str(touch)]) == 0
    assert "2 sample packet(s) extract cleanly" in capsys.readouterr().out


def test_bad_spec_exits_1_with_located_messages(tmp_path, capsys):
    spec = tmp_path / "bad.xml"
    spec.write_text(SMALL_SPEC.replace('name="range"', 'name="cosine"').replace('scale="3"', 'scale="big"'))
    assert main(["spec", "check", str(spec)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"{spec}:5:15: ") and "unknown metric 'cosine'" in lines[0]
    assert lines[1].startswith(f"{spec}:11:") and "scale='big'" in lines[1]


def test_sample_packet_problems_exit_1(tmp_path, capsys):
    spec = tmp_path / "toy.xml"
    spec.write_text(SMALL_SPEC)
    state = tmp_path / "state.xml"
    state.write_text('<state><pigs/></state>')
    assert main(["spec", "check", str(spec), "--packet", str(state)]) == 1
    (line,) = capsys.readouterr().out.splitlines()
    assert line.startswith(f"{spec}:4:7: ") and "'score'" in line and str(state) in line


def test_missing_file_exits_1(tmp_path, capsys):
    assert main(["spec", "check", str(tmp_path / "nope.xml")]) == 1
    assert "cannot read" in capsys.readouterr().out


def test_as_a_command():
    done = subprocess.run([sys.executable, "-m", "app", "spec", "check", str(DEFAULT_SPEC)],
                          capture_output=True, text=True)
    assert done.returncode == 0 and "is valid" in done.stdout
