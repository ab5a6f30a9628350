"""The panel's Library tab: the case library file (new, open, export CSV on the server or as a
download, clear with confirmation). Functions of the `app.panel.Panel` they are given: they set its
`library_info`, `library_path`, `export_path`, `library_confirm` and `library_status` and change the
library only through `session.library_action`; they must not touch the other tabs or draw the plots
(`Panel.refresh` fills `library_info` and `library_status`), and must not import `app.panel`.
"""
from __future__ import annotations

import html
from pathlib import Path

from app import input_guard as check
from app.panel_confirm import MAX_PATH_CHARS, Confirm


def build(panel, gui) -> None:
    s = panel.session
    panel.library_info = gui.add_markdown("")
    path = Path(s.learner.library.path)
    panel.library_path = panel._input(gui.add_text("Library file", panel.files.shown(path)),
                                      check.text(MAX_PATH_CHARS), "library file")
    gui.add_button("New library").on_click(lambda e: act(panel, "new", panel.library_path.value, ".sqlite"))
    gui.add_button("Open library").on_click(lambda e: act(panel, "open", panel.library_path.value, ".sqlite"))
    gui.add_button("Export CSV").on_click(lambda e: download_csv(panel, e.client))
    panel.export_path = panel._input(gui.add_text("CSV file", panel.files.shown(path.with_suffix(".csv"))),
                                     check.text(MAX_PATH_CHARS), "CSV file")
    gui.add_button("Save CSV on the server").on_click(
        lambda e: act(panel, "export", panel.export_path.value, ".csv"))
    gui.add_button("Clear library").on_click(lambda e: panel.library_confirm.ask(
        "**Delete every case of this library?**", lambda: s.library_action("clear"),
        "Yes, delete every case", "Keep the cases"))
    panel.library_confirm = Confirm(gui, "Yes, delete every case", "Keep the cases")
    panel.library_status = gui.add_markdown("")


def act(panel, action: str, text: str, suffix: str) -> None:
    try:
        path = panel.files.resolve(text, suffix)
    except ValueError as e:
        panel.session.last_error = f"library {action}: {e}"
        panel.session.revision += 1
        return
    run = lambda: panel.session.library_action(action, str(path))  # noqa: E731
    if action == "export" and path.exists():
        return panel.library_confirm.ask(f"**{html.escape(panel.files.shown(path))} exists.** Overwrite it?",
                                         run, "Overwrite", "Keep the file")
    run()


def download_csv(panel, client) -> None:
    """Every case as CSV, offered to the browser that asked as a download."""
    name = Path(panel.export_path.value.strip() or "cases.csv").with_suffix(".csv").name

    def done(error, text):
        if error is None and client is not None:
            client.send_file_download(name, text.encode("utf-8"), save_immediately=True)

    panel.session.library_action("download", name, on_done=done)
