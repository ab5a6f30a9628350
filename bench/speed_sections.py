"""The registry of the speed sections bench owns. Each part has a module `bench/speed_<part>.py` with a
function `section() -> list[Measurement]`; a part that is not installed is left out, not an error."""
from __future__ import annotations

import importlib

PARTS = ("physics", "learner", "robot")


def _load() -> dict:
    sections = {}
    for part in PARTS:
        try:
            module = importlib.import_module(f"bench.speed_{part}")
        except ModuleNotFoundError as e:
            if e.name != f"bench.speed_{part}":
                raise
            continue
        sections[part] = module.section
    return sections


SECTIONS: dict = _load()
