"""Recovery of damaged recordings: the corpus of `log_corpus` (header bytes overwritten, corrupt length
fields, a garbled chunk, the first third zeroed, decompression bombs). Each case keeps every message of
every intact chunk and at least everything mcap's own readers could read; the original is replaced only
when nothing is lost by it, otherwise both are kept and the report says so."""
from __future__ import annotations

import pytest
from mcap.reader import make_reader

import log_corpus
from app.cli import main
from recording.reader import is_finished, read_log
from recording.recover import recover, recover_unfinished


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return log_corpus.record_session(tmp_path_factory.mktemp("corpus") / "clean.mcap")


@pytest.fixture(scope="module")
def cases(clean):
    return {c.name: c for c in log_corpus.corpus(clean)}


CASE_NAMES = [
    "header bytes overwritten (killed log)",
    "corrupt chunk length mid-file (killed log)",
    "corrupt chunk length mid-file (finished log)",
    "corrupt message-index length mid-file (killed log)",
    "garbled chunk (finished log)",
    "first third zeroed (finished log)",
    "256 MB zstd bomb chunk (killed log)",
    "32 MB chunk of zeros, size and CRC right (killed log)",
    "chunk of messages declaring 1 kB, decompressing to 32 MB (killed log)",
]


def test_the_corpus_is_the_one_named_here(cases):
    assert sorted(cases) == sorted(CASE_NAMES)


def _stock_messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        return [(m.log_time, m.data) for _, _, m in reader.iter_messages(log_time_order=False)]


@pytest.mark.parametrize("name", CASE_NAMES)
def test_recovery_keeps_every_intact_chunk_and_all_mcap_could_read(clean, cases, name, tmp_path):
    case = cases[name]
    path = tmp_path / "damaged.mcap"
    path.write_bytes(case.data)
    before = log_corpus.stock_readable(case.baseline or case.data, tmp_path)
    intact = log_corpus.chunk_messages(clean, case.intact)
    genuine = [(m.log_time, m.data) for m in read_log(clean).messages]

    got = read_log(path)
    mine = [(m.log_time, m.data) for m in got.messages]
    assert set(intact) <= set(mine)  # every message of every intact chunk
    assert before <= set(mine)       # never less than mcap's own readers got
    assert mine == [m for m in genuine if m in set(mine)]  # nothing invented, repeated or reordered
    assert got.damaged != case.lossless and got.problems

    report = recover(path)
    assert report.recovered and report.messages == len(mine)
    assert _stock_messages(report.out) == mine  # a finished, indexed file with all of it
    if case.lossless:  # nothing lost by replacing: repaired in place, even a finished log
        assert report.replaced and report.out == path and report.lossless
    else:  # both kept, and the report says why
        assert not report.replaced and path.read_bytes() == case.data
        assert report.out == path.with_name("damaged.recovered.mcap")
        assert "kept as it was" in report.describe()
        assert recover_unfinished(tmp_path) == []  # the next start does not do it again
        assert sorted(p.name for p in tmp_path.glob("*.mcap")) == ["damaged.mcap", "damaged.recovered.mcap"]


def test_a_finished_log_with_a_damaged_chunk_is_repaired_beside_itself(cases, tmp_path, capsys):
    case = cases["garbled chunk (finished log)"]
    path = tmp_path / "finished.mcap"
    path.write_bytes(case.data)
    assert is_finished(path)  # the stock reader finds its summary: nothing looks wrong from outside
    assert main(["recover", str(path)]) == 1  # something could not be read
    out = capsys.readouterr().out
    assert "kept as it was" in out and "38 of the 1140 messages its index promises" in out
    assert path.read_bytes() == case.data and is_finished(tmp_path / "finished.recovered.mcap")


def test_a_finished_log_with_a_corrupt_length_is_repaired_in_place(cases, tmp_path, capsys):
    path = tmp_path / "finished.mcap"
    path.write_bytes(cases["corrupt chunk length mid-file (finished log)"].data)
    assert main(["recover", str(path)]) == 0
    assert "recovered in place" in capsys.readouterr().out
    got = read_log(path)
    assert got.finished and not got.problems and len(got.messages) == 1140
    assert main(["recover", str(path)]) == 0
    assert "already finished, every record intact" in capsys.readouterr().out


def test_the_first_third_zeroed_keeps_every_later_chunk_and_says_what_is_gone(cases, clean, tmp_path):
    """mcap's readers read nothing (no magic); the scan finds every chunk after the zeros and the summary,
    which says what the zeros took."""
    case = cases["first third zeroed (finished log)"]
    path = tmp_path / "zeroed.mcap"
    path.write_bytes(case.data)
    assert log_corpus.stock_readable(case.data, tmp_path) == set()
    got = read_log(path)
    kept = len(log_corpus.chunk_messages(clean, case.intact))
    assert got.finished and len(got.messages) == kept > 0
    assert got.missing() == [f"{1140 - kept} of the 1140 messages its index promises",
                             "3 of the 3 attachments its index promises",
                             "4 of the 4 metadata records its index promises"]
    assert len(got.problems) == 2  # the magic, then the zeros up to the first intact chunk


def test_decompression_is_bounded_by_the_declared_size(cases, tmp_path):
    for name, says in [("256 MB zstd bomb chunk (killed log)", "declares 268435456 bytes uncompressed"),
                       ("32 MB chunk of zeros, size and CRC right (killed log)", "chunk holds opcode 0x00"),
                       ("chunk of messages declaring 1 kB, decompressing to 32 MB (killed log)",
                        "decompresses to more than the 1024 bytes it declares")]:
        path = tmp_path / "bomb.mcap"
        path.write_bytes(cases[name].data)
        got = read_log(path)
        assert any(says in p for p in got.problems), (name, got.problems)
        assert not any(m.data == b"x" for m in got.messages)  # none of the bomb's messages kept
