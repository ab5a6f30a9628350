"""`teachpad serve` at start: a damaged library or spec is refused in one line naming the file and what
is wrong, exit 2, with nothing changed on disk; a library keeps its active spec across restarts, and
`--spec` replaces it only when given."""
from __future__ import annotations

import hashlib
import os
import random
from pathlib import Path

import pytest

from app import cli
from app.defaults import default_spec_path
from app.server import Workstation, active_spec, read_spec
from app.session import Settings
from learner.library import CaseLibrary
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.tablet import Tablet

CASES = 200


@pytest.fixture(scope="module")
def sound_library(tmp_path_factory) -> bytes:
    """The bytes of a real library of CASES demonstrations (each case its own transaction)."""
    path = tmp_path_factory.mktemp("sound") / "library.sqlite"
    spec, text = read_spec(default_spec_path())
    lib = CaseLibrary(path, "slingshot")
    lib.reencode(spec, text=text)
    level = load_level(bundled_level_paths()[0])
    tablet = Tablet(level, 0)
    for i in range(CASES):
        state = tablet.state_packet()
        start, end = tablet.screen.drag_for_launch(20 + i % 40, 0.5 + 0.002 * i)
        touch, _ = tablet.touch(start, end, 0.0, 0.5, "teacher")
        tablet.load(level, 0)
        lib.add_case(state, touch.packet, None, {"source": "teacher"})
    lib.close()
    for side in path.parent.glob("library.sqlite-*"):
        side.unlink()
    return path.read_bytes()


def garbled_middle_page(data: bytes) -> bytes:
    page = int.from_bytes(data[16:18], "big")
    middle = len(data) // 2 // page * page
    noise = random.Random(12).randbytes(page)
    return data[:middle] + noise + data[middle + page:]


def tree(folder: Path) -> dict:
    """Every file and folder under `folder`: its bytes' hash, or its mode."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else oct(p.stat().st_mode)
            for p in sorted(folder.rglob("*"))}


def serve(capsys, *args) -> tuple[int, list[str]]:
    code = cli.main(["serve", "--port", "0", "--no-record", *map(str, args)])
    out = capsys.readouterr()
    return code, [line for line in (out.out + out.err).splitlines() if line.strip()]


@pytest.mark.parametrize("case, make, expected", [
    ("garbled", lambda p, d: p.write_bytes(garbled_middle_page(d)), "the case library is damaged"),
    ("truncated", lambda p, d: p.write_bytes(d[:-1000]), "the case library is cut short"),
    ("folder", lambda p, d: p.mkdir(), "is a folder, not a case library file"),
    ("read-only folder", lambda p, d: (p.mkdir(), p.chmod(0o555)), "is a folder, not a case library file"),
    ("not sqlite", lambda p, d: p.write_bytes(b"PK\x03\x04" + d[4:2000]), "not an SQLite database file"),
    ("inside a file", lambda p, d: p.parent.write_text("x"), "notes"),
])
def test_a_damaged_library_is_refused_in_one_line_and_left_as_it_was(tmp_path, capsys, sound_library,
                                                                       case, make, expected):
    path = tmp_path / "lib.sqlite" if case != "inside a file" else tmp_path / "notes" / "lib.sqlite"
    make(path, sound_library)
    before = tree(tmp_path)
    try:
        code, lines = serve(capsys, "--library", path)
        after = tree(tmp_path)
    finally:
        if path.is_dir():
            path.chmod(0o755)
    assert code == 2
    (line,) = [x for x in lines if x.startswith("teachpad serve:")]
    assert str(path) in line and expected in line, line
    assert not any("Traceback" in x or "sqlite3." in x for x in lines), lines
    assert after == before, "a refused library is left exactly as it was"


def test_the_sound_library_opens(tmp_path, sound_library):
    path = tmp_path / "lib.sqlite"
    path.write_bytes(sound_library)
    with CaseLibrary(path, "slingshot") as lib:
        assert lib.count("demonstration") == CASES


@pytest.mark.parametrize("content, expected", [
    (random.Random(3).randbytes(300), r"spec.xml:1:1: "),
    (b"<taskSpec name='x'><problem>\n</taskSpec>", r"spec.xml:2:"),
    (b"\xef\xbb\xbf<taskSpec name='x'>\xff\xfe</taskSpec>", r"spec.xml:1:"),
])
def test_a_damaged_spec_is_refused_in_one_line_naming_its_place(tmp_path, capsys, content, expected):
    spec = tmp_path / "spec.xml"
    spec.write_bytes(content)
    code, lines = serve(capsys, "--library", tmp_path / "lib.sqlite", "--spec", spec)
    assert code == 2
    (line,) = [x for x in lines if x.startswith("teachpad serve:")]
    assert f"{spec.parent}/{expected}" in line, line
    assert not any("Traceback" in x or "codec" in x for x in lines)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.xml"], "nothing else was made"


def changed_spec(text: str) -> str:
    """The bundled spec with k = 3 and a comment: another spec, written by hand."""
    assert 'k="1"' in text
    return text.replace('k="1"', 'k="3"').replace("<taskSpec", "<!-- taught with k = 3 -->\n<taskSpec", 1)


def test_the_applied_spec_survives_a_restart_and_spec_replaces_it(tmp_path):
    library = tmp_path / "library.sqlite"
    settings = Settings(turn_after_demo=False, ask_for_help=False)
    ws = Workstation(port=0, library_path=library, settings=settings)
    try:
        assert "bundled default spec" in ws.spec_origin
        applied = changed_spec(ws.session.spec_text)
        done = []
        assert ws.session.apply_spec(applied, on_done=done.append) == []
        ws.session.worker.wait_idle()
        ws.session.tick(0.0)                      # delivers the job's result
        assert done == [None] and ws.session.learner.spec.k == 3
    finally:
        ws.stop()
    with CaseLibrary(library, "slingshot") as lib:
        history = len(lib.spec_history())
    ws = Workstation(port=0, library_path=library, settings=settings)   # no --spec: the library's own
    try:
        assert ws.session.learner.spec.k == 3 and ws.session.spec_text == applied   # comment kept
        assert "the library's active spec" in ws.spec_origin
    finally:
        ws.stop()
    with CaseLibrary(library, "slingshot") as lib:
        assert len(lib.spec_history()) == history, "nothing re-encoded at restart"
    ws = Workstation(port=0, library_path=library, spec_path=default_spec_path(), settings=settings)
    try:
        assert ws.session.learner.spec.k == 1 and "replacing the library's spec" in ws.spec_origin
    finally:
        ws.stop()
    with CaseLibrary(library, "slingshot") as lib:
        assert len(lib.spec_history()) == history + 1 and lib.spec.k == 1


def test_active_spec_says_where_the_spec_comes_from(tmp_path):
    default = read_spec(default_spec_path())
    with CaseLibrary(tmp_path / "a.sqlite", "slingshot") as lib:
        spec, text, origin = active_spec(lib, None, None)
        assert spec == default[0] and text == default[1] and "the library had none" in origin
        assert lib.spec_text == default[1]
        again = active_spec(lib, None, None)
        assert again[0] == spec and "the library's active spec" in again[2] and "0 cases" in again[2]
        other = (tmp_path / "other.xml")
        other.write_text(changed_spec(default[1]))
        spec, text, origin = active_spec(lib, read_spec(other), other)
        assert spec.k == 3 and str(other) in origin and "replacing" in origin
        spec, text, origin = active_spec(lib, read_spec(other), other)
        assert "the same as the library's" in origin


class _CtrlC:
    """Stands for `threading` in app.serve_cli: its wait for Ctrl-C ends at once."""
    class Event:
        def wait(self):
            raise KeyboardInterrupt


def test_serve_says_which_spec_it_uses(tmp_path, capsys, monkeypatch):
    from app import serve_cli

    monkeypatch.setattr(serve_cli, "threading", _CtrlC)
    library = tmp_path / "library.sqlite"
    code, lines = serve(capsys, "--library", library)
    assert code == 0 and any("feature spec: the bundled default spec (the library had none)" in x for x in lines)
    code, lines = serve(capsys, "--library", library)
    assert code == 0 and any("feature spec: the library's active spec (applied " in x for x in lines)
