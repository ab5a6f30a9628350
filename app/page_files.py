"""The files a page may name, and how the page is shown paths.

A page (possibly another machine's, with `--host`) may read and write only inside the working folder
and the case library's folder, and only files of the expected kind. It is never shown the server's
absolute paths: a path inside the working folder is shown relative to it (`logs/library.sqlite`), one
inside the library's folder elsewhere as `…/name`, which may be typed back to mean that folder.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

LIBRARY_MARK = "…/"


class PageFiles:
    def __init__(self, working: Path, library_folder: Path):
        self.working = Path(working).resolve()
        self.library_folder = Path(library_folder).resolve()

    @property
    def roots(self) -> list[Path]:
        return [self.working, self.library_folder]

    def resolve(self, text: str, suffix: str) -> Path:
        """A path typed into the page, accepted only inside one of the roots and with `suffix`."""
        if not isinstance(text, str) or not text.strip():
            raise ValueError("give a file path")
        typed = text.strip()
        if typed.startswith(LIBRARY_MARK):
            path = self.library_folder / typed[len(LIBRARY_MARK):]
        else:
            path = self.working / Path(typed).expanduser()
        resolved = path.resolve()
        if resolved.suffix.lower() != suffix:
            raise ValueError(f"{typed}: must be a {suffix} file")
        if not any(resolved.is_relative_to(r) for r in self.roots):
            raise ValueError(f"{typed}: outside the folders the workstation may use (the working folder"
                             + ("" if self.library_folder == self.working else f" and {LIBRARY_MARK}, the library's")
                             + ")")
        return resolved

    def shown(self, path) -> str:
        """How the page shows `path`."""
        p = Path(os.path.normpath(self.working / path))   # not resolved: a link keeps its own name
        for root, mark in ((self.working, ""), (self.library_folder, LIBRARY_MARK)):
            if p.is_relative_to(root):
                return mark + str(p.relative_to(root)) if p != root else (mark or ".")
        return p.name

    def redact(self, text: str) -> str:
        """`text` (a message, an error) with every absolute path under a root written as shown."""
        def one(m: re.Match) -> str:
            return self.shown(m.group(0))
        roots = sorted({str(r) for r in self.roots}, key=len, reverse=True)
        pattern = "|".join(re.escape(r) + r"(?![^/\s'\"`,;:()<>])(?:/[^\s'\"`,;:()<>]*)?" for r in roots)
        return re.sub(pattern, one, text)
