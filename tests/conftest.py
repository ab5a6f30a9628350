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
