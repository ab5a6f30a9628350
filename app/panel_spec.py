"""The panel's Spec tab: the feature spec editor (Check / Apply, errors with line:col, load / save of a
spec file, asking before it overwrites one). Functions of the `app.panel.Panel` they are given: they
set its `spec_text`, `spec_status`, `spec_path` and `spec_confirm` and change the session only through
`check_spec` / `apply_spec`; they must not touch the other tabs, the library or the plots, and must not
import `app.panel` (it imports them).
"""
from __future__ import annotations

import html
from pathlib import Path

from app import input_guard as check
from app.panel_confirm import MAX_PATH_CHARS, Confirm

MAX_SPEC_BYTES = 1_000_000
# viser draws a multiline text as at most 6 wrapped lines beside its label; the spec editor is the panel's
# only one, and XML needs room: a tall, scrolling, unwrapped monospace editor across the whole panel, its
# label column dropped (a heading names it). Autosize sets an !important inline height, which a
# min-height still overrides.
SPEC_EDITOR_CSS = """<style>
.mantine-Textarea-input { min-height: 55vh !important; max-height: none !important; overflow: auto !important;
  white-space: pre !important; overflow-wrap: normal !important; font-family: ui-monospace, Menlo, Consolas,
  monospace !important; font-size: 11px !important; line-height: 1.35 !important; }
div:has(> div > .mantine-Textarea-root) > div:first-child:not(:has(.mantine-Textarea-root)) { display: none; }
div:has(> .mantine-Textarea-root), .mantine-Textarea-root { width: 100% !important; flex-grow: 1; }
</style>"""


def build(panel, gui) -> None:
    s = panel.session
    gui.add_html(SPEC_EDITOR_CSS)
    gui.add_markdown("**Feature spec** (XML)")
    panel.spec_text = panel._input(gui.add_text("Feature spec", s.spec_text, multiline=True),
                                   check.text(MAX_SPEC_BYTES), "spec")
    gui.add_button("Check").on_click(lambda e: check_spec(panel))
    gui.add_button("Apply").on_click(lambda e: apply(panel))
    panel.spec_status = gui.add_markdown("")
    panel.spec_path = panel._input(gui.add_text("Spec file", ""), check.text(MAX_PATH_CHARS), "spec file")
    gui.add_button("Load spec").on_click(lambda e: load(panel))
    gui.add_button("Save spec").on_click(lambda e: save(panel))
    panel.spec_confirm = Confirm(gui, "Overwrite", "Keep the file")


def check_spec(panel) -> None:
    errors = panel.session.check_spec(panel.spec_text.value)
    panel.spec_status.content = errors_md(errors) if errors else "**Spec OK** - Apply to use it."


def apply(panel) -> None:
    from learner.spec import SpecError

    def done(error):
        if isinstance(error, SpecError):   # e.g. an XPath too costly on a stored packet
            panel.spec_status.content = errors_md(error.errors) + "\n\nNot applied: the active spec was left in place."
        elif error:
            panel.spec_status.content = (f"**Not applied:** {html.escape(panel.files.redact(str(error)))}"
                                         "\n\nThe active spec was left in place.")
        else:
            panel.spec_status.content = (f"**Applied.** {panel.session.learner.library.count(None)} cases "
                                         "re-encoded, weights retrained.")

    errors = panel.session.apply_spec(panel.spec_text.value, on_done=done)
    if errors:
        panel.spec_status.content = errors_md(errors) + "\n\nThe active spec was left in place."
    else:
        panel.spec_status.content = "Applying: re-encoding the library and retraining..."


def load(panel) -> None:
    try:
        path = panel.files.resolve(panel.spec_path.value, ".xml")
        if path.stat().st_size > MAX_SPEC_BYTES:
            raise ValueError(f"{panel.files.shown(path)}: larger than {MAX_SPEC_BYTES} bytes")
        panel.spec_text.value = path.read_text(encoding="utf-8")
    except (OSError, ValueError) as e:  # UnicodeDecodeError is a ValueError
        panel.spec_status.content = f"**Cannot load:** {html.escape(panel.files.redact(str(e)))}"
        return
    check_spec(panel)


def save(panel) -> None:
    """Save the editor's text; over an existing file only once the page said yes."""
    try:
        path = panel.files.resolve(panel.spec_path.value, ".xml")
    except ValueError as e:
        panel.spec_status.content = f"**Cannot save:** {html.escape(str(e))}"
        return
    text = panel.spec_text.value
    if path.exists():
        panel.spec_confirm.ask(f"**{html.escape(panel.files.shown(path))} exists.** Overwrite it?",
                               lambda: write(panel, path, text))
    else:
        write(panel, path, text)


def write(panel, path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
        panel.spec_status.content = f"Saved to `{html.escape(panel.files.shown(path))}`."
    except OSError as e:
        panel.spec_status.content = f"**Cannot save:** {html.escape(panel.files.redact(str(e)))}"


def errors_md(errors: list[str]) -> str:
    return "**The spec has errors:**\n\n" + "\n".join(f"- `{html.escape(e)}`" for e in errors[:12])
