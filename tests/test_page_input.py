"""Values from the page are checked on the server whatever the widget says (app.input_guard), files are
named and shown only relative to the folders the page may use (app.page_files), and nothing is
overwritten without a yes. A real workstation driven over its websocket, as a page (or a script that
speaks its protocol) could."""
from __future__ import annotations

import html
import logging
import math
from pathlib import Path

import pytest
import viser._messages as vm

from app import input_guard as check
from app import tablet_space
from app.page_files import LIBRARY_MARK, PageFiles
from app.server import Workstation
from app.session import Settings
from viser_client import ViserTestClient


@pytest.fixture
def station(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    ws = Workstation(port=0, library_path=tmp_path / "libs" / "library.sqlite", working_folder=work,
                     settings=Settings(turn_after_demo=False, ask_for_help=False)).start()
    yield ws
    ws.stop()


def refused(client, ws, what, send):
    """Send a bad value; wait for its line in the panel; return the line."""
    ws.session.last_error = ""
    send()
    client.wait_for(lambda: ws.session.last_error.startswith(f"{what}: refused") and client.any_markdown(
        html.escape(ws.session.last_error)), what=f"the refusal of {what}")
    return ws.session.last_error


BAD_K = [2.5, 1e308, math.nan, math.inf, -math.inf, None, "3", True, 0, 21, [1]]


def test_bad_values_are_refused_with_a_line_and_change_nothing(station, caplog, capfd):
    ws, s = station, station.session
    caplog.set_level(logging.WARNING)
    before = (s.learner.k, s.learner.strategy, s.mode, s.level_index, s.spec_text,
              s.settings.help_threshold, s.settings.ask_for_help)
    with ViserTestClient(ws.port) as client:
        k = client.gui_uuid("k")
        for value in BAD_K:
            line = refused(client, ws, "k", lambda: client.set_value("k", value))
            assert "refused" in line
            client.wait_for(lambda: client.gui_props(k)["value"] == 1, what="the k widget set back")
        for value in (-5, math.nan, 1.01, "0.5", None):
            refused(client, ws, "help threshold", lambda: client.set_value("Unsure above predicted error", value))
        line = refused(client, ws, "reuse", lambda: client.set_value("Reuse", "\\q"))
        assert "is not one of weighted-mean, best-outcome" in line
        line = refused(client, ws, "mode", lambda: client.set_value("Mode", "Chess"))
        assert "'Chess' is not one of Teach, Darwin plays, Together" in line and "list" not in line
        refused(client, ws, "mode", lambda: client.set_value("Mode", None))
        line = refused(client, ws, "level", lambda: client.set_value("Level", "99. nowhere"))
        assert "is not one of 1. " in line
        refused(client, ws, "strategy", lambda: client.set_value("Strategy", "oracle"))
        refused(client, ws, "Ask for help when unsure", lambda: client.set_value("Ask for help when unsure", "yes"))
        refused(client, ws, "spec", lambda: client.set_value("Feature spec", 42))
        refused(client, ws, "spec", lambda: client.set_value("Feature spec", "x" * 1_000_001))
        # a page may set only values: not an input's range, nor a hidden button's visibility
        client.send(vm.GuiUpdateMessage(k, {"max": 1e308}))
        client.wait_for(lambda: "not max" in s.last_error, what="the refusal of a property")
        yes = client.gui_uuid("Yes, delete every case")
        client.send(vm.GuiUpdateMessage(yes, {"visible": True}))
        client.wait_for(lambda: "not visible" in s.last_error, what="the refusal of a visibility")
        # good values still go through
        client.set_value("k", 3.0)
        client.wait_for(lambda: s.learner.k == 3, what="k = 3")
        client.set_value("Unsure above predicted error", 0.5)
        client.wait_for(lambda: s.settings.help_threshold == 0.5, what="the threshold")
    s.worker.wait_idle()
    after = (3, s.learner.strategy, s.mode, s.level_index, s.spec_text, 0.5, s.settings.ask_for_help)
    assert after == (3, *before[1:5], 0.5, before[6])
    out = capfd.readouterr()
    assert "Traceback" not in out.out + out.err and "never retrieved" not in out.out + out.err
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR], [r.getMessage() for r in caplog.records]


def test_a_hidden_yes_clicked_without_a_question_deletes_nothing(station):
    ws, s = station, station.session
    s.learner.library.add_case(s.tablet.state_packet(), _touch(s), None, {"source": "teacher"})
    with ViserTestClient(ws.port) as client:
        client.click("Yes, delete every case")      # never asked: a page sent the click by itself
        client.click("Keep the cases")
        client.click("Clear library")
        client.wait_for(lambda: client.gui_props(client.gui_uuid("Yes, delete every case")).get("visible"),
                        what="the question")
        client.click("Keep the cases")
        client.wait_for(lambda: not client.gui_props(client.gui_uuid("Keep the cases")).get("visible"),
                        what="the question gone")
        client.click("Yes, delete every case")
    s.worker.wait_idle()
    assert s.learner.library.count("demonstration") == 1


def test_save_asks_before_overwriting(station, tmp_path):
    ws, s = station, station.session
    victim = tmp_path / "work" / "victim.xml"
    victim.write_text("<mine/>\n")
    with ViserTestClient(ws.port) as client:
        client.set_value("Spec file", "victim.xml")
        client.wait_for(lambda: ws.panel.spec_path.value == "victim.xml", what="the path on the server")
        client.click("Save spec")
        question = client.wait_for(lambda: client.any_markdown("exists"), what="the question")
        assert "victim.xml" in question and str(tmp_path) not in question
        client.click("Keep the file")
        client.wait_for(lambda: not client.any_markdown("exists") or not ws.panel.spec_confirm.yes.visible,
                        what="the question answered")
        assert victim.read_text() == "<mine/>\n"
        client.click("Save spec")
        client.wait_for(lambda: ws.panel.spec_confirm.yes.visible, what="the question again")
        client.click("Overwrite")
        client.wait_for(lambda: client.any_markdown("Saved to"), what="the save")
        assert victim.read_text() == s.spec_text
        assert "`victim.xml`" in client.any_markdown("Saved to")


def test_the_page_is_never_shown_an_absolute_server_path(station, tmp_path):
    ws, s = station, station.session
    with ViserTestClient(ws.port) as client:
        assert client.gui_value("Library file") == f"{LIBRARY_MARK}library.sqlite"
        client.set_value("Library file", f"{LIBRARY_MARK}missing.sqlite")
        client.wait_for(lambda: ws.panel.library_path.value.endswith("missing.sqlite"), what="the path")
        client.click("Open library")
        client.wait_for(lambda: client.any_markdown("no such library file"), what="the refusal")
        assert f"{LIBRARY_MARK}missing.sqlite" in client.any_markdown("no such library file")
        client.set_value("CSV file", "cases.csv")
        client.wait_for(lambda: ws.panel.export_path.value == "cases.csv", what="the CSV path")
        client.click("Save CSV on the server")
        client.wait_for(lambda: client.any_markdown("cases written to"), what="the export")
        client.click("Save CSV on the server")      # a second time: the file exists now
        client.wait_for(lambda: client.any_markdown("cases.csv exists"), what="the question")
        client.set_value("Spec file", "/etc/passwd.xml")
        client.click("Load spec")
        client.wait_for(lambda: client.any_markdown("Cannot load"), what="the refusal")
        client.wait_for(lambda: client.any_markdown("demonstrations"), what="the library line")
        sent = repr(client.gui)
    assert (tmp_path / "work" / "cases.csv").exists()
    assert str(tmp_path) not in sent and str(Path.cwd()) not in sent


def test_page_files_resolve_and_show(tmp_path):
    files = PageFiles(tmp_path / "work", tmp_path / "libs")
    assert files.resolve("a.xml", ".xml") == (tmp_path / "work" / "a.xml").resolve()
    assert files.resolve(f"{LIBRARY_MARK}l.sqlite", ".sqlite") == (tmp_path / "libs" / "l.sqlite").resolve()
    for bad, why in (("../x.xml", "outside"), ("/etc/x.xml", "outside"), (f"{LIBRARY_MARK}../x.xml", "outside"),
                     ("a.txt", "must be a .xml"), ("  ", "give a file path")):
        with pytest.raises(ValueError, match=why):
            files.resolve(bad, ".xml")
    assert files.shown(tmp_path / "work" / "logs" / "l.sqlite") == "logs/l.sqlite"
    assert files.shown(tmp_path / "libs" / "l.sqlite") == f"{LIBRARY_MARK}l.sqlite"
    assert files.shown("/elsewhere/x.sqlite") == "x.sqlite"
    text = f"[Errno 13] Permission denied: '{tmp_path}/work/a.xml'; and {tmp_path}/libs/b.csv, {tmp_path}/workshop"
    assert files.redact(text) == ("[Errno 13] Permission denied: 'a.xml'; and …/b.csv, "
                                  f"{tmp_path}/workshop")


@pytest.mark.parametrize("checker, good, bad", [
    (check.whole(1, 20), [(1, 1), (20.0, 20)], [2.5, 0, 21, math.nan, math.inf, None, True, "3", 1e308]),
    (check.number(0, 1), [(0, 0.0), (0.35, 0.35)], [-5, math.nan, 1.5, None, False]),
    (check.choice(("a", "b")), [("a", "a")], ["c", None, 1, "\\q"]),
    (check.flag, [(True, True)], [1, "true", None]),
    (check.like((1.0, 2.0)), [([3, 4], (3, 4))], [[1], [1, math.nan], "12"]),
])
def test_checks(checker, good, bad):
    for value, expected in good:
        assert checker(value) == expected
    for value in bad:
        with pytest.raises(ValueError):
            checker(value)


def _touch(session) -> str:
    result, _ = session.tablet.touch(session.tablet.screen.bird_px(), (10.0, 400.0), 0.0, 0.4, "teacher")
    return result.packet


def test_a_drag_with_non_finite_points_is_ignored(station):
    ws, s = station, station.session
    with ViserTestClient(ws.port) as client:
        client.wait_for(lambda: ws.server.get_clients(), what="the client registered")
        bird = tablet_space.px_to_world(ws.scene.pose, s.tablet.screen.bird_px(), 0.0004)
        client.drag("/tablet/screen", [bird, (math.nan, 0.0, 0.0), (math.nan, math.inf, 0.0)])
        before = dict(client.camera)
        client.click("Tablet view")              # a later message: the drag has been handled by then
        client.wait_for(lambda: client.camera != before, what="the tablet view")
    assert s.drag is None and not s.last_error      # released where it was last seen: the bird, no shot
    assert not s.learner.library.count("demonstration")
