"""The panel's yes/no question (`Confirm`), shown before a file action that cannot be undone, and the
longest file path a panel field takes (`MAX_PATH_CHARS`). It owns only these widgets and this limit:
it must not touch the session, the files or any tab, and imports nothing of the app."""
from __future__ import annotations

MAX_PATH_CHARS = 4096


class Confirm:
    """A question with a yes and a no button, shown while one action waits for its answer. A yes with
    nothing asked (a page can click a hidden button) does nothing."""

    def __init__(self, gui, yes: str, no: str):
        self.question = gui.add_markdown("", visible=False)
        self.yes = gui.add_button(yes, color="red", visible=False)
        self.no = gui.add_button(no, visible=False)
        self._action = None
        self.yes.on_click(lambda e: self._answer(True))
        self.no.on_click(lambda e: self._answer(False))

    def ask(self, question: str, action, yes: str | None = None, no: str | None = None) -> None:
        self._action = action
        self.question.content = question
        if yes:
            self.yes.label = yes
        if no:
            self.no.label = no
        self._show(True)

    def _answer(self, yes: bool) -> None:
        action, self._action = self._action, None
        self._show(False)
        if yes and action is not None:
            action()

    def _show(self, visible: bool) -> None:
        self.question.visible = self.yes.visible = self.no.visible = visible

