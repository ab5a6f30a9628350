"""Structures: the groups of blocks, TNT and pigs that touch one another, as a player counts them.

Two objects touch when their bounding boxes come within `TOUCH_GAP` of each other; touching is
transitive, so a tower and the pig on it are one structure. A bounding box is never smaller than its
object, so two structures closer than the gap may count as one, but one structure is never split in
two (what the level variants rely on when they move a structure whole). A structure holds at least one
block: a pig or a TNT crate alone is not one. Platforms are static scenery, not part of any structure.
Ids are numbered from left to right.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk

TOUCH_GAP = 0.05  # world units
MEMBER_KINDS = ("block", "tnt", "pig")


@dataclass(frozen=True)
class Box:
    """An object's axis-aligned bounding box in world units."""
    id: str
    kind: str
    left: float
    bottom: float
    right: float
    top: float


@dataclass(frozen=True)
class Structure:
    id: str
    members: tuple[str, ...]  # object ids, in the game's order
    left: float
    bottom: float
    right: float
    top: float
    blocks: int
    pigs: int
    tnts: int

    @property
    def centre(self) -> tuple[float, float]:
        return (self.left + self.right) / 2, (self.bottom + self.top) / 2


def box_of(thing) -> Box:
    """The bounding box of a live game object, read from its body and shape (nothing is changed)."""
    body, shape = thing.body, thing.shape
    if isinstance(shape, pymunk.Circle):
        c, r = body.local_to_world(shape.offset), shape.radius
        return Box(thing.id, thing.kind, c.x - r, c.y - r, c.x + r, c.y + r)
    pts = [body.local_to_world(v) for v in shape.get_vertices()]
    xs, ys = [p.x for p in pts], [p.y for p in pts]
    return Box(thing.id, thing.kind, min(xs), min(ys), max(xs), max(ys))


def touching_groups(boxes: list[Box], gap: float = TOUCH_GAP) -> list[list[int]]:
    """Indices of the boxes in each connected group of touching boxes, groups ordered by their first
    member, members in the order given."""
    n = len(boxes)
    if n == 0:
        return []
    a = np.array([(b.left, b.bottom, b.right, b.top) for b in boxes], float)
    left, bottom, right, top = a.T
    near = ((left[:, None] - gap <= right[None, :]) & (left[None, :] - gap <= right[:, None])
            & (bottom[:, None] - gap <= top[None, :]) & (bottom[None, :] - gap <= top[:, None]))
    label = np.full(n, -1)
    groups = []
    for start in range(n):
        if label[start] >= 0:
            continue
        label[start] = len(groups)
        members, frontier = [start], [start]
        while frontier:
            found = np.flatnonzero(near[frontier].any(axis=0) & (label < 0))
            label[found] = len(groups)
            members += found.tolist()
            frontier = found.tolist()
        groups.append(sorted(members))
    return groups


def structures(game) -> list[Structure]:
    """The structures of the game as it stands, numbered from left to right."""
    boxes = [box_of(t) for t in game.things() if t.kind in MEMBER_KINDS]
    found = []
    for group in touching_groups(boxes):
        members = [boxes[i] for i in group]
        kinds = [b.kind for b in members]
        if "block" not in kinds:
            continue
        found.append((min(b.left for b in members), min(b.bottom for b in members),
                      max(b.right for b in members), max(b.top for b in members),
                      tuple(b.id for b in members), kinds))
    found.sort(key=lambda s: (s[0], s[1]))
    return [Structure(f"structure{i}", ids, l, b, r, t, kinds.count("block"), kinds.count("pig"),
                      kinds.count("tnt"))
            for i, (l, b, r, t, ids, kinds) in enumerate(found)]
