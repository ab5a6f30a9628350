"""Settling for level variants: the level's blocks, pigs and TNT as a settled game has them, the level
written out at rest and read back, and how far anything drifted from where a level put it. It owns
`DRIFT` and `TURN_DEG`; it must not touch how variants are grouped, moved, checked or written
(`web_tablet.variant_layout`, `variant_moves`, `variant_checks`, `variants`).
"""
from __future__ import annotations

import math
from dataclasses import replace

from web_tablet import catalog
from web_tablet.game import Game
from web_tablet.level import Level, LevelObject, parse_level

DRIFT = 0.1  # most units an object may move while the variant settles or rests
TURN_DEG = 5.0  # most degrees a non-round object may turn meanwhile


def _degrees(radians: float) -> float:
    d = math.degrees(radians) % 360.0
    return d - 360.0 if d > 180.0 else d


def settled_objects(level: Level, game: Game) -> tuple[list[tuple[str, LevelObject]], list[str]]:
    """The level's blocks, pigs and TNT as the game has them now, with their game ids, and the ids of
    those the game no longer has."""
    live = {t.id: t for t in game.things()}
    objects, lost = [], []
    for kind, group in (("block", level.blocks), ("pig", level.pigs), ("tnt", level.tnts)):
        for i, o in enumerate(group):
            t = live.get(f"{kind}{i}")
            if t is None:
                lost.append(f"{kind}{i}")
                continue
            p = t.body.position
            objects.append((t.id, replace(o, x=round(p.x, 4), y=round(p.y, 4),
                                          rotation=round(_degrees(t.body.angle), 3))))
    return objects, lost


def with_objects(level: Level, objects: list[LevelObject], **changes) -> Level:
    by_kind = {k: [o for o in objects if o.kind == k] for k in ("block", "pig", "tnt")}
    return replace(level, blocks=by_kind["block"], pigs=by_kind["pig"], tnts=by_kind["tnt"], **changes)


def at_rest(level: Level, game: Game) -> Level:
    """The level as the settled game has it, written out and read back (what a file would hold)."""
    placed = [o for _, o in settled_objects(level, game)[0]]
    return replace(parse_level(with_objects(level, placed).to_xml().encode(), level.path), name=level.name)


def drift(level: Level, game: Game) -> str | None:
    """How the object that moved farthest from where `level` puts it moved, if it moved more than
    `DRIFT` or (not being round) turned more than `TURN_DEG`, or which object is lost."""
    placed, lost = settled_objects(level, game)
    if lost:
        return f"{lost[0]} left the world"
    for (tid, now), then in zip(placed, [*level.blocks, *level.pigs, *level.tnts]):
        d = math.hypot(now.x - then.x, now.y - then.y)
        turn = abs((now.rotation - then.rotation + 180.0) % 360.0 - 180.0)
        round_ = now.kind == "pig" or (now.kind == "block" and catalog.BLOCK_TYPES[now.type].shape == "circle")
        if d > DRIFT or (turn > TURN_DEG and not round_):
            return f"{tid} moved {d:.2f} units" + ("" if round_ else f" and turned {turn:.1f} degrees")
    return None
