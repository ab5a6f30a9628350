"""The movable parts of a level for its variants: the level as the game plays it, at rest
(`web_tablet.variant_rest`), split into groups (structures, and pigs and crates standing alone, merged
while within `MIN_GAP`), the platforms they stand on, the units that move as one, what stays near the
slingshot, the limits a moved box keeps to, and how each is named in a variant's description. It owns
the box helpers and `MIN_GAP`, `SUPPORT_GAP`, `SLING_CLEAR`, `VIEW_MARGIN`; it must not draw, apply or
check a move, nor write files (`web_tablet.variant_moves`, `variant_checks`, `variants`).
"""
from __future__ import annotations

import hashlib
from collections import Counter
from dataclasses import dataclass

from web_tablet import catalog
from web_tablet.game import Game
from web_tablet.level import Level, LevelObject
from web_tablet.screen import Screen
from web_tablet.search import reachable_pigs
from web_tablet.structures import Box, box_of, touching_groups
from web_tablet.variant_rest import at_rest, drift, settled_objects

MIN_GAP = 0.25  # units kept between groups, and between a group and a platform it does not stand on
SUPPORT_GAP = 0.08  # a box this close above the ground or a platform stands on it
SLING_CLEAR = 1.5  # units right of the launch anchor kept free of moved groups
VIEW_MARGIN = 0.5  # units kept inside the tablet's view


@dataclass
class _Group:
    """A cluster of objects that moves as one, and what it stands on."""
    members: list[int]  # indices into Layout.objects
    box: Box  # union of the members' boxes
    label: str
    support: object = None  # "ground", a platform group's index, or None (it stays where it is)


@dataclass
class _Unit:
    """What moves as one across the level: groups and the platforms they touch, joined while they touch.
    A unit on the ground moves sideways; one clear of the ground may also be raised. A group standing on
    one of the unit's platforms, and touching nothing else, may also move along it."""
    box: Box
    label: str
    groups: list[int]
    platforms: list[int]  # platform groups
    grounded: bool

    def sliders(self, layout) -> dict[int, list[int]]:
        """{platform group: the groups that may move along it}."""
        out: dict = {}
        for g in self.groups:
            if layout.groups[g].support in self.platforms:
                out.setdefault(layout.groups[g].support, []).append(g)
        return out


@dataclass(frozen=True)
class _PlatformBox(Box):
    level_top: bool = True  # an unrotated platform: its box's top is its surface


def _union(boxes: list[Box], id_: str = "", kind: str = "") -> Box:
    return Box(id_, kind, min(b.left for b in boxes), min(b.bottom for b in boxes),
               max(b.right for b in boxes), max(b.top for b in boxes))


def _shift_box(b: Box, dx: float, dy: float) -> Box:
    return Box(b.id, b.kind, b.left + dx, b.bottom + dy, b.right + dx, b.top + dy)


def _gap(a: Box, b: Box) -> float:
    """The distance between two boxes (0 or less when they overlap)."""
    return max(a.left - b.right, b.left - a.right, a.bottom - b.top, b.bottom - a.top)


def _platform_box(i: int, p: LevelObject) -> _PlatformBox:
    hw, hh = p.extent()
    return _PlatformBox(f"platform{i}", "platform", p.x - hw, p.y - hh, p.x + hw, p.y + hh,
                        level_top=abs(p.rotation % 180.0) < 1e-6)


def _label(objects, members) -> str:
    """How a moved group is named in a variant's description."""
    if len(members) == 1:
        tid, o = objects[members[0]]
        return f"{tid} ({o.material + ' ' if o.material else ''}{o.type} at x={o.x:.2f})"
    kinds = Counter(objects[i][1].kind for i in members)
    parts = [f"{kinds[k]} {k}{'s' if kinds[k] > 1 else ''}" for k in ("block", "pig", "tnt") if kinds[k]]
    return f"the {' and '.join(parts)} at " + ", ".join(
        _span(axis, [getattr(objects[i][1], axis) for i in members]) for axis in ("x", "y"))


def _span(axis: str, values: list[float]) -> str:
    """`x=1.00..2.50`, or `x=1.00` when all are the same: with both axes, structures stacked one above
    the other (same x) are told apart."""
    lo, hi = f"{min(values):.2f}", f"{max(values):.2f}"
    return f"{axis}={lo}" + (f"..{hi}" if hi != lo else "")


def clusters(boxes: list[Box], gap: float) -> list[list[int]]:
    """The touching groups of `boxes`, merged while the boxes around two groups come within `gap`
    (a pig under a roof, a crate beside a tower): each cluster moves as one."""
    groups = touching_groups(boxes)
    while True:
        merged = touching_groups([_union([boxes[i] for i in g]) for g in groups], gap)
        if len(merged) == len(groups):
            return groups
        groups = [sorted(i for k in m for i in groups[k]) for m in merged]


class Layout:
    """A level as the game plays it, at rest, split into what may move and where."""

    def __init__(self, level: Level):
        self.original = level
        # mixed into each variant's generator, so that variant i of two levels is not moved alike
        self.digest = int.from_bytes(hashlib.sha256(level.to_xml().encode()).digest()[:8], "little")
        self.level, game, self.unrest, self.lost = self._settle(level)
        self.objects = settled_objects(self.level, game)[0]
        live = {t.id: t for t in game.things()}
        self.boxes = [box_of(live[tid]) for tid, _ in self.objects]
        self.platform_boxes = [_platform_box(i, p) for i, p in enumerate(level.platforms)]
        self.platform_groups = touching_groups(self.platform_boxes)
        platform_of = {j: p for p, members in enumerate(self.platform_groups) for j in members}
        self.groups = [self._group(members, platform_of) for members in clusters(self.boxes, MIN_GAP)]
        self.screen = Screen.from_level(level)
        self.bounds = self._bounds()
        self.units, self.fixed = self._units()
        self._unreachable: list[str] | None = None

    @staticmethod
    def _settle(level: Level, tries: int = 3) -> tuple[Level, Game, str | None, list[str]]:
        """The level at rest: settled and written out until settling it again moves nothing (what the
        player sees at the start), its game, why it does not come to rest (or None), and the objects of
        the file that the game loses while settling (out of the world)."""
        game = Game(level)
        lost = settled_objects(level, game)[1]
        for _ in range(tries):
            rest = at_rest(level, game)
            game = Game(rest)
            moved = drift(rest, game) if game.settled() else "the world is still moving"
            if moved is None:
                return rest, game, None, lost
            level = rest
        return level, game, f"the level does not come to rest in this game ({moved} each time it settles)", lost

    def _group(self, members: list[int], platform_of: dict) -> _Group:
        g = _Group(members, _union([self.boxes[i] for i in members]), _label(self.objects, members))
        supports = set()
        for i in members:
            b = self.boxes[i]
            if b.bottom <= catalog.GROUND_Y + SUPPORT_GAP:
                supports.add("ground")
            for j, pb in enumerate(self.platform_boxes):
                if _gap(b, pb) <= SUPPORT_GAP:
                    on_top = b.bottom >= pb.top - SUPPORT_GAP and pb.level_top
                    supports.add(platform_of[j] if on_top else ("side", j))
        one = next(iter(supports)) if len(supports) == 1 else None
        g.support = None if isinstance(one, tuple) else one
        return g

    def _bounds(self) -> tuple[float, float, float]:
        """Left and right limits for a moved box, and the highest its top may reach: inside the view, no
        farther from the camera than what the view shows now, clear of the slingshot."""
        s, cam = self.screen, self.level.camera
        reach = max(abs(x - cam.x) for x in Screen.points_shown(self.level)[0])
        left = max(s.left + VIEW_MARGIN, cam.x - reach, s.anchor[0] + SLING_CLEAR)
        right = min(s.left + s.world_width - VIEW_MARGIN, cam.x + reach)
        return left, right, s.top - VIEW_MARGIN

    def platform_box(self, p: int) -> Box:
        return _union([self.platform_boxes[j] for j in self.platform_groups[p]])

    def _units(self) -> tuple[list[_Unit], list[Box]]:
        """What moves across the level (groups joined to the platforms they touch), and the boxes of what
        stays: anything too near the slingshot."""
        n, m = len(self.groups), len(self.platform_groups)
        nodes = [grp.box for grp in self.groups] + [self.platform_box(p) for p in range(m)]
        parent = list(range(n + m))

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for g in range(n):
            for p in range(m):
                if self._touches(g, p):
                    parent[root(g)] = root(n + p)
        components: dict = {}
        for i in range(n + m):
            components.setdefault(root(i), []).append(i)
        units, fixed = [], []
        for members in sorted(components.values()):
            groups, platforms = [i for i in members if i < n], [i - n for i in members if i >= n]
            box = _union([nodes[i] for i in members])
            if box.left < self.bounds[0]:
                fixed += [nodes[i] for i in members]
                continue
            on_ground = [self.boxes[i].bottom for g in groups for i in self.groups[g].members]
            on_ground += [self.platform_box(p).bottom for p in platforms]
            names = [", ".join(f"platform{j}" for j in self.platform_groups[p]) for p in platforms]
            riders = "; ".join(self.groups[g].label for g in groups)
            label = riders if not names else ", ".join(names) + (f" with {riders}" if riders else "")
            units.append(_Unit(box, label, groups, platforms,
                               grounded=min(on_ground) <= catalog.GROUND_Y + SUPPORT_GAP))
        return units, fixed

    def refusal(self) -> str | None:
        """Why the level can give no variant at all, or None."""
        if self.unrest:
            return self.unrest
        if not self.units:
            return nothing_moves(self)
        if self.unreachable():
            return (f"no shot from the start hurts {self.unreachable()[0]} even in the level itself, so no "
                    "variant of it can have every pig reachable")
        return None

    def unreachable(self) -> list[str]:
        """The pigs no shot from the start hurts in the level itself (searched once)."""
        if self._unreachable is None:
            self._unreachable = reachable_pigs(Game(self.level)).unreached
        return self._unreachable

    def _touches(self, g: int, p: int) -> bool:
        return any(_gap(self.boxes[i], self.platform_boxes[j]) <= SUPPORT_GAP
                   for i in self.groups[g].members for j in self.platform_groups[p])


def nothing_moves(layout: Layout) -> str:
    if not layout.groups and not layout.platform_groups:
        return "the level has no blocks, pigs, TNT or platforms to move"
    return ("nothing can move: every structure and pig touches two supports or a platform's side, or stands "
            "too close to the slingshot")
