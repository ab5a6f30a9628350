"""Damaged recordings are reported, never crashed on: truncated anywhere, garbage, empty, a flipped byte."""
from __future__ import annotations

import pytest
from mcap.reader import make_reader

from app.cli import main
from recording.reader import LogError, is_finished, read_log
from recording.recover import recover, recover_unfinished
from recording.writer import Recorder

CASE = {"state_xml": "<state/>", "touch_xml": "<touch/>", "provenance": {"source": "teacher"}}


@pytest.fixture
def finished_log(tmp_path):
    """A small finished recording with several chunks (a library event closes each)."""
    path = tmp_path / "good.mcap"
    with Recorder(path, session_id="good", flush_interval_s=3600) as rec:
        for c in range(1, 6):
            for i in range(30):
                rec.record("/tablet/state", {"seq": c * 100 + i, "xml": f"<state seq='{c * 100 + i}'/>"})
            rec.record("/learner/case_added", {**CASE, "case_id": c, "library_size": c})
    return path


def test_every_truncation_is_read_as_far_as_it_is_intact(finished_log, tmp_path):
    data = finished_log.read_bytes()
    full = read_log(finished_log)
    assert full.finished and len(full.messages) == 5 * 32
    previous = -1
    for cut in [*range(8, len(data) - 9, 97), *range(len(data) - 9, len(data))]:  # the closing magic too
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(data[:cut])
        got = read_log(part)  # never raises for an MCAP prefix
        assert not got.finished and got.problems
        assert str(part) in got.problems[0]
        n = len(got.messages)
        assert n >= previous  # a longer prefix never holds less
        previous = n
        assert [m.data for m in got.messages] == [m.data for m in full.messages[:n]]
    assert previous == len(full.messages)  # the last prefixes (summary cut) keep all messages


def test_recovery_of_a_truncated_file_keeps_whole_chunks(finished_log, tmp_path):
    data = finished_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    report = recover(cut)
    assert report.recovered and report.discarded_bytes > 0 and report.problems
    got = read_log(cut)
    assert got.finished and len(got.messages) == report.messages
    cases = [m.payload["case_id"] for m in got.log_messages({"/learner/case_added"})]
    assert cases == list(range(1, len(cases) + 1)) and cases  # whole chunks: every case up to the cut


def test_garbage_and_empty_files_are_reported(tmp_path, capsys):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"this is not a recording at all" * 10)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogError, match=r"garbage\.mcap: not an MCAP file"):
        read_log(garbage)
    with pytest.raises(LogError, match=r"empty\.mcap: empty file"):
        read_log(empty)
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "missing.mcap")
    reports = recover_unfinished(tmp_path)  # what start-up does: report, leave the files alone
    assert sorted(r.path.name for r in reports) == ["empty.mcap", "garbage.mcap"]
    assert not any(r.recovered for r in reports)
    assert garbage.read_bytes().startswith(b"this is not")
    assert main(["log", "summary", str(garbage)]) == 2
    assert "not an MCAP file" in capsys.readouterr().out
    assert main(["recover", str(empty)]) == 2
    assert "empty file" in capsys.readouterr().out


def test_a_corrupted_chunk_is_skipped_and_named(finished_log, tmp_path):
    data = bytearray(finished_log.read_bytes())
    full = read_log(finished_log)
    with open(finished_log, "rb") as f:
        second = make_reader(f).get_summary().chunk_indexes[1]
    data[second.chunk_start_offset + second.chunk_length - 10] ^= 0xFF  # inside its compressed data
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(data))
    got = read_log(bad)
    assert any(f"byte {second.chunk_start_offset} of" in p and "chunk" in p for p in got.problems)
    assert len(got.messages) == len(full.messages) - 32  # the second case and its 30 states and metrics
    report = recover(bad)  # the index promises more than the copy can hold: both kept
    assert report.recovered and not report.replaced and is_finished(report.out)
    assert bad.read_bytes() == bytes(data)


def test_garbage_after_a_valid_prefix(finished_log, tmp_path):
    data = finished_log.read_bytes()
    with open(finished_log, "rb") as f:
        third = make_reader(f).get_summary().chunk_indexes[2]
    mixed = tmp_path / "mixed.mcap"
    mixed.write_bytes(data[: third.chunk_start_offset] + b"\xff" * 5000)  # garbage where chunk 3 was
    got = read_log(mixed)
    assert got.problems and "unreadable" in got.problems[-1]
    assert f"byte {third.chunk_start_offset} of" in got.problems[-1]
    assert [m.payload["case_id"] for m in got.log_messages({"/learner/case_added"})] == [1, 2]
    assert recover(mixed).recovered


def test_recover_to_another_file_keeps_the_original(finished_log, tmp_path):
    data = finished_log.read_bytes()
    cut = tmp_path / "orig.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    before = cut.read_bytes()
    out = tmp_path / "fixed.mcap"
    assert main(["recover", str(cut), "-o", str(out)]) == 0
    assert cut.read_bytes() == before and is_finished(out)


def test_a_lost_first_chunk_keeps_the_later_messages(finished_log, tmp_path):
    """The first chunk carries the channel definitions; in an unfinished file (no summary repeats them)
    they are restored from the topic table."""
    data = bytearray(finished_log.read_bytes())
    with open(finished_log, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    first, last = chunks[0], chunks[-1]
    data[first.chunk_start_offset + first.chunk_length - 10] ^= 0xFF
    bad = tmp_path / "first.mcap"
    bad.write_bytes(bytes(data[:last.chunk_start_offset + last.chunk_length]))  # killed after its last chunk
    got = read_log(bad)
    assert any(f"byte {first.chunk_start_offset} of" in p for p in got.problems)
    assert any("restored from the topic table" in p for p in got.problems)
    cases = [m.payload["case_id"] for m in got.log_messages({"/learner/case_added"})]
    assert cases == [2, 3, 4, 5]  # only the first chunk's case is gone
    report = recover(bad)  # a damaged chunk: the copy goes beside the original
    assert report.recovered and not report.replaced and is_finished(report.out)
