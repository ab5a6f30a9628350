"""Shared test fixtures. Tests that read the project's shared notes and real level files skip with a
reason when `../shared` (or $TEACHPAD_SHARED) is absent, so a bare clone still passes."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _shared_dir() -> Path | None:
    candidates = [os.environ.get("TEACHPAD_SHARED"), REPO.parent / "shared"]
    for c in candidates:
        if c and (Path(c) / "levels" / "sciencebirds").is_dir():
            return Path(c)
    return None


SHARED = _shared_dir()


@pytest.fixture
def shared_dir() -> Path:
    if SHARED is None:
        pytest.skip("../shared (real Science Birds level files) is not beside this checkout")
    return SHARED


@pytest.fixture
def sciencebirds_levels(shared_dir) -> list[Path]:
    return sorted(p for p in (shared_dir / "levels" / "sciencebirds").rglob("*.xml")
                  if not p.name.endswith("_solution.xml"))


@pytest.fixture
def make_station(tmp_path):
    """`make_station(time_scale, **Workstation arguments)`: a workstation started on free ports (a real
    viser server, the game, the learner on a SQLite file, Darwin), stopped after the test. Darwin takes
    his turn only when asked and never asks for help, unless `settings` says otherwise."""
    from app.server import Workstation
    from app.session import Settings

    made = []

    def make(time_scale: float = 1.0, **kwargs):
        kwargs.setdefault("settings", Settings(turn_after_demo=False, ask_for_help=False))
        name = "library.sqlite" if not made else f"library{len(made)}.sqlite"
        ws = Workstation(port=0, library_path=tmp_path / name, time_scale=time_scale, **kwargs).start()
        made.append(ws)
        return ws

    yield make
    for ws in made:
        ws.stop()
