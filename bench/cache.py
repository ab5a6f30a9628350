"""A disk cache for what the bench computes again and again from the same inputs: level variants and the
oracle's searches. An entry is named by a digest of its inputs and of the source of the code that
computes it (the game, the shot search, the variants, the teachers and the bench's protocols), so
changing either makes a new entry rather than reusing a stale one. Entries are written whole (a
temporary file renamed into place), so a crash, or two processes making the same entry at once, never
leave half of one. Delete the folder to start afresh; nothing else is kept there.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Callable

import bench
import web_tablet

DEFAULT_DIR = Path("logs/cache")
_CODE: str | None = None


BENCH_SOURCES = ("teachers.py", "protocol.py", "unseen.py")  # what the cached results are computed by


def code_digest() -> str:
    """A digest of the source the cached results depend on: every module of `web_tablet` (physics,
    levels, search, variants) and the bench's teachers, protocol and unseen-state protocol."""
    global _CODE
    if _CODE is None:
        h = hashlib.sha256()
        tablet = sorted(Path(web_tablet.__file__).resolve().parent.glob("*.py"))
        here = Path(bench.__file__).resolve().parent
        for path in tablet + [here / name for name in BENCH_SOURCES]:
            h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
        _CODE = h.hexdigest()[:16]
    return _CODE


def digest(**inputs) -> str:
    """The name of an entry: its inputs (JSON-able) and the code digest."""
    text = json.dumps({"code": code_digest(), **inputs}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def file_digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_whole(path: Path, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder, renamed into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class DiskCache:
    """JSON entries under `root/<kind>/<name>.json`, and files an entry owns under `root/<kind>/<name>/`."""

    def __init__(self, root=DEFAULT_DIR):
        self.root = Path(root)
        self.hits = 0
        self.misses = 0

    def folder(self, kind: str, name: str) -> Path:
        return self.root / kind / name

    def fetch(self, kind: str, name: str, make: Callable[[], dict]) -> dict:
        """The entry `name` of `kind`, made with `make()` (and stored) if it is not there yet."""
        path = self.root / kind / f"{name}.json"
        if path.is_file():
            try:
                value = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                value = None
            if value is not None:
                self.hits += 1
                return value
        self.misses += 1
        value = make()
        write_whole(path, (json.dumps(value, indent=1) + "\n").encode())
        return value
