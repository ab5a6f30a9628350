"""The checks of a case library's file before it is opened: a folder, another kind of file, a file cut
short or damaged pages are refused with a one-line `LibraryError`. It owns `LibraryError` and the
wording of database problems; it must not write the file nor know the library's tables."""
from __future__ import annotations

import sqlite3
from pathlib import Path
from urllib.parse import quote


class LibraryError(ValueError):
    pass


SQLITE_MAGIC = b"SQLite format 3\x00"


def check_file(path: Path) -> None:
    """Refuse, before anything is written, a library path that is not a sound SQLite file: a folder,
    another kind of file, a file cut short, or one whose pages are damaged (SQLite's quick_check,
    read-only and `immutable`, so not even a journal file is made). A path that does not exist yet is
    fine: the library is created there."""
    if path.is_dir():
        raise LibraryError(f"{path}: is a folder, not a case library file")
    if not path.exists():
        return
    try:
        with open(path, "rb") as f:
            header = f.read(100)
    except OSError as e:
        raise LibraryError(f"{path}: cannot read the case library ({e.strerror})") from None
    if not header:
        return   # an empty file: SQLite makes a new database in it
    if not header.startswith(SQLITE_MAGIC) or len(header) < 100:
        raise LibraryError(f"{path}: not a case library (not an SQLite database file)")
    page_size = int.from_bytes(header[16:18], "big")
    page_size = 65536 if page_size == 1 else page_size
    pages, counter, valid_for = (int.from_bytes(header[o:o + 4], "big") for o in (28, 24, 92))
    size = path.stat().st_size
    if valid_for == counter and size < pages * page_size:
        raise LibraryError(f"{path}: the case library is cut short ({size} bytes of the {pages * page_size} "
                           "its header counts)")
    uri = f"file:{quote(str(path.resolve()))}?mode=ro&immutable=1"
    try:
        db = sqlite3.connect(uri, uri=True)
        try:
            problems = [r[0] for r in db.execute("PRAGMA quick_check(3)")]
        finally:
            db.close()
    except sqlite3.Error as e:
        raise LibraryError(f"{path}: {_db_problem(e)}") from None
    if problems != ["ok"]:
        raise LibraryError(f"{path}: the case library is damaged ({problems[0]})")


def _db_problem(e: sqlite3.Error) -> str:
    text = str(e)
    if "malformed" in text or "not a database" in text or isinstance(e, sqlite3.DatabaseError) and not isinstance(
            e, sqlite3.OperationalError):
        return f"the case library is damaged ({text})"
    if "readonly" in text or "read-only" in text or "unable to open" in text:
        return f"cannot write the case library ({text}; can its folder be written?)"
    return f"cannot use the case library ({text})"
