"""Level variants, in the way Phy-Q's task templates vary a template: the same level with its pigs and
whole structures moved, so a player (or Darwin) meets states it was never shown.

A variant starts from the level as the game plays it: settled, and written out until settling it again
moves nothing. Its groups are the structures (`web_tablet.structures`: touching blocks, TNT and pigs)
and the pigs and crates standing alone, merged while their boxes come within `MIN_GAP` (a pig under a
roof moves with the roof). A unit is groups and the platforms they touch, joined while they touch
(touching platforms count as one): it moves as one. A variant:
- moves every unit sideways by up to `shift` units, keeping `MIN_GAP` from everything else, clear of
  the slingshot's pull area and inside the tablet's view; a group standing on one of its unit's
  platforms, and touching nothing else, may also move along it;
- optionally (`mirror`) mirrors the spacing: the units' order is reversed, each unit itself unchanged;
- optionally (`raise_platforms`) raises each unit clear of the ground by up to that much;
- keeps the birds, the slingshot, the pigs and the blocks with their materials; nothing is added or lost.
A candidate is settled by the game, written at rest, read back, and must pass: nothing moved more than
`DRIFT` units (or, not being round, turned more than `TURN_DEG`) while settling, when read back, or in
`REST_SECONDS` more at rest; the world came to rest; the tablet's view, and so the slingshot's pull area
on screen, is the original's; something moved at least `MIN_MOVE`; and every pig is reachable: a search
by simulation (`web_tablet.search.reachable_pigs`) finds a shot from the start that hurts it, and a
shot that scores. Up to `attempts` candidates are drawn; a variant none passes reports why, and a level
that can give none (it never comes to rest, nothing can move, a pig no shot reaches even in the level
itself) raises `VariantError` saying why.

Variant i of a level depends only on the level, the seed, i and the options (its generator is seeded by
(seed, i, the level's content)), so it is the same whichever other variants are made, on the same
machine and software.
"""
from __future__ import annotations

import hashlib
import json
import math
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from web_tablet import catalog
from web_tablet.game import SETTLE_SECONDS, Game
from web_tablet.level import Camera, Level, LevelObject, load_level, parse_level
from web_tablet.screen import Screen
from web_tablet.search import reachable_pigs
from web_tablet.structures import Box, box_of, touching_groups

SHIFT = 1.5  # default: most units a group moves sideways
ATTEMPTS = 40  # default: candidates drawn per variant
MIN_GAP = 0.25  # units kept between groups, and between a group and a platform it does not stand on
SUPPORT_GAP = 0.08  # a box this close above the ground or a platform stands on it
SLING_CLEAR = 1.5  # units right of the launch anchor kept free of moved groups
VIEW_MARGIN = 0.5  # units kept inside the tablet's view
DRIFT = 0.1  # most units an object may move while the variant settles or rests
TURN_DEG = 5.0  # most degrees a non-round object may turn meanwhile
REST_SECONDS = 2.0  # the variant is watched at rest this long after settling
MIN_MOVE = 0.3  # a variant moves some group at least this far
VIEW_TOLERANCE = 1e-6  # the view's left, top (world units) and scale (pixels per unit), relative


class VariantError(ValueError):
    """A level that gives no variants at all; the message says why."""


@dataclass(frozen=True)
class Options:
    shift: float = SHIFT
    mirror: bool = False
    raise_platforms: float = 0.0
    attempts: int = ATTEMPTS

    def __post_init__(self):
        for name in ("shift", "raise_platforms"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 20.0):
                raise ValueError(f"{name} {v!r} must be a number of units in [0, 20]")
        if not (isinstance(self.attempts, int) and 1 <= self.attempts <= 10_000):
            raise ValueError(f"attempts {self.attempts!r} must be a whole number in [1, 10000]")


@dataclass
class Variant:
    """Variant `index` of a level: the level (None when it could not be made), what was moved, what the
    checks found, or why it could not be made."""
    index: int
    level: Level | None
    moves: list[str] = field(default_factory=list)
    checks: dict = field(default_factory=dict)
    reason: str | None = None
    attempts: int = 0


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


@dataclass
class Plan:
    """A candidate: how far each group and each platform group moves, (dx, dy) in units."""
    groups: dict
    platforms: dict

    def biggest(self) -> float:
        return max([math.hypot(*m) for m in (*self.groups.values(), *self.platforms.values())] + [0.0])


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


def _degrees(radians: float) -> float:
    d = math.degrees(radians) % 360.0
    return d - 360.0 if d > 180.0 else d


def _platform_box(i: int, p: LevelObject) -> _PlatformBox:
    hw, hh = p.extent()
    return _PlatformBox(f"platform{i}", "platform", p.x - hw, p.y - hh, p.x + hw, p.y + hh,
                        level_top=abs(p.rotation % 180.0) < 1e-6)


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


def _label(objects, members) -> str:
    """How a moved group is named in a variant's description."""
    if len(members) == 1:
        tid, o = objects[members[0]]
        return f"{tid} ({o.material + ' ' if o.material else ''}{o.type} at x={o.x:.2f})"
    kinds = Counter(objects[i][1].kind for i in members)
    parts = [f"{kinds[k]} {k}{'s' if kinds[k] > 1 else ''}" for k in ("block", "pig", "tnt") if kinds[k]]
    lo, hi = (f"{f(objects[i][1].x for i in members):.2f}" for f in (min, max))
    return f"the {' and '.join(parts)} at x={lo}" + (f"..{hi}" if hi != lo else "")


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


# ---------------------------------------------------------------- drawing a candidate


def _free_spans(lo: float, hi: float, blocked: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """[lo, hi] without the blocked open intervals."""
    spans = [(lo, hi)] if hi >= lo else []
    for a, b in blocked:
        spans = [piece for s0, s1 in spans for piece in ((s0, min(s1, a)), (max(s0, b), s1)) if piece[1] >= piece[0]]
    return spans


def _uniform(rng, spans) -> float:
    lengths = np.array([b - a for a, b in spans])
    if lengths.sum() <= 1e-12:
        return float(spans[int(rng.integers(len(spans)))][0])
    k = int(rng.choice(len(spans), p=lengths / lengths.sum()))
    return float(rng.uniform(*spans[k]))


def _place(rng, items: list[tuple[object, Box, float, str]], lo: float, hi: float, opts: Options,
           obstacles: list[Box]) -> dict | str:
    """Sideways moves for boxes (key, box, dy, label) within [lo, hi], left to right (mirrored first if
    asked), each within `shift` of where it starts, keeping `MIN_GAP` from the obstacles and from the
    boxes placed before it: {key: (dx, dy)}, or why one found no room."""
    if not items:
        return {}
    first, last = min(b.left for _, b, _, _ in items), max(b.right for _, b, _, _ in items)
    start = {key: (first + last - b.right if opts.mirror else b.left) for key, b, _, _ in items}
    placed, moves = list(obstacles), {}
    order = sorted(items, key=lambda item: start[item[0]])
    for n, (key, b, dy, label) in enumerate(order):
        width = b.right - b.left
        blocked = [(o.left - width - MIN_GAP, o.right + MIN_GAP) for o in placed
                   if o.bottom < b.top + dy + MIN_GAP and o.top > b.bottom + dy - MIN_GAP]
        # leave room on the right for the boxes still to place beside this one
        reserve = sum(r.right - r.left + MIN_GAP for _, r, r_dy, _ in order[n + 1:]
                      if r.bottom + r_dy < b.top + dy + MIN_GAP and r.top + r_dy > b.bottom + dy - MIN_GAP)
        spans = _free_spans(max(lo, start[key] - opts.shift),
                            min(hi - width - reserve, start[key] + opts.shift), blocked)
        if not spans:
            return f"no room to place {label}"
        left = _uniform(rng, spans)
        moves[key] = (left - b.left, dy)
        placed.append(_shift_box(b, left - b.left, dy))
    return moves


def draw(layout: Layout, rng, opts: Options) -> Plan | str:
    """One random placement of everything that moves, or why it found no room."""
    lo, hi, top = layout.bounds
    items = []
    for k, u in enumerate(layout.units):
        dy = 0.0
        if not u.grounded and opts.raise_platforms > 0:
            dy = float(rng.uniform(0.0, max(0.0, min(opts.raise_platforms, top - u.box.top))))
        items.append((k, u.box, dy, u.label))
    placed = _place(rng, items, lo, hi, opts, layout.fixed)
    if isinstance(placed, str):
        return placed
    plan = Plan({g: (0.0, 0.0) for g in range(len(layout.groups))}, {})
    for k, (dx, dy) in placed.items():
        u = layout.units[k]
        plan.groups.update({g: (dx, dy) for g in u.groups})
        plan.platforms.update({p: (dx, dy) for p in u.platforms})
        for p, sliders in u.sliders(layout).items():
            surface = _shift_box(layout.platform_box(p), dx, dy)
            boxes = [(g, _shift_box(layout.groups[g].box, dx, dy), 0.0, layout.groups[g].label) for g in sliders]
            lo_p = max(min(surface.left, min(b.left for _, b, _, _ in boxes)), lo)
            hi_p = min(max(surface.right, max(b.right for _, b, _, _ in boxes)), hi)
            others = [_shift_box(layout.groups[g].box, dx, dy) for g in u.groups if g not in sliders]
            along = _place(rng, boxes, lo_p, hi_p, opts, others)
            if isinstance(along, str):
                return along
            plan.groups.update({g: (dx + ddx, dy) for g, (ddx, _) in along.items()})
    return plan


def overlap(layout: Layout, plan: Plan) -> str | None:
    """Whether two groups, or a group and a platform it does not stand on, that moved apart from each
    other come too close, or anything rises out of the view."""
    boxes = {g: _shift_box(grp.box, *plan.groups[g]) for g, grp in enumerate(layout.groups)}
    gs = sorted(boxes)
    for i, a in enumerate(gs):
        for b in gs[i + 1:]:
            if plan.groups[a] != plan.groups[b] and _gap(boxes[a], boxes[b]) < MIN_GAP:
                return f"{layout.groups[a].label} would come near {layout.groups[b].label}"
    for p, members in enumerate(layout.platform_groups):
        move = plan.platforms.get(p, (0.0, 0.0))
        for j in members:
            pb = _shift_box(layout.platform_boxes[j], *move)
            for g in gs:
                if layout.groups[g].support != p and plan.groups[g] != move and _gap(boxes[g], pb) < MIN_GAP:
                    return f"{layout.groups[g].label} would come near platform{j}"
    for g in gs:
        if boxes[g].top > layout.bounds[2] and plan.groups[g][1] > 0:
            return f"{layout.groups[g].label} would rise out of the view"
    return None


def apply(layout: Layout, plan: Plan) -> Level:
    """The level at rest with the groups and platforms moved."""
    objs = [o for _, o in layout.objects]
    for g, (dx, dy) in plan.groups.items():
        for i in layout.groups[g].members:
            objs[i] = replace(objs[i], x=objs[i].x + dx, y=objs[i].y + dy)
    platforms = list(layout.level.platforms)
    for p, (dx, dy) in plan.platforms.items():
        for j in layout.platform_groups[p]:
            platforms[j] = replace(platforms[j], x=platforms[j].x + dx, y=platforms[j].y + dy)
    return with_objects(layout.level, objs, path=f"<variant of {layout.original.path}>", platforms=platforms,
                        repairs=[], warnings=[])


# ---------------------------------------------------------------- checking a candidate


def _settled(level: Level) -> tuple[Level, Game] | tuple[str, str]:
    """The candidate settled, written at rest and read back, with its game, or (kind, why not): it
    must come to rest, move no more than `DRIFT` on the way, stay so when read back, and stay so for
    `REST_SECONDS` more."""
    game = Game(level)
    if not game.settled():
        return "unsettled", f"the world is still moving after {SETTLE_SECONDS:g} s of settling"
    moved = drift(level, game)
    if moved:
        return "unstable", f"{moved} while settling"
    written = at_rest(level, game)
    final = Game(written)
    moved = drift(written, final) if final.settled() else "the world is moving again"
    if moved:
        return "unstable", f"{moved} when it is read back at rest"
    watch = final.snapshot()
    final.step(REST_SECONDS)
    moved = drift(written, final)
    final.restore(watch)
    if moved:
        return "unstable", f"{moved} within {REST_SECONDS:g} s at rest"
    return written, final


def _same_view(a: Screen, b: Screen) -> bool:
    pairs = ((a.left, b.left), (a.top, b.top), (a.scale, b.scale), (a.anchor[0], b.anchor[0]),
             (a.anchor[1], b.anchor[1]))
    return all(abs(x - y) <= VIEW_TOLERANCE * max(1.0, abs(x)) for x, y in pairs)


def _keep_view(layout: Layout, level: Level) -> Level | None:
    """The level with the original's view on the tablet, widening the camera's least width to the
    original's view if the objects moved in from the edge; None if the view cannot be kept."""
    if _same_view(Screen.from_level(level), layout.screen):
        return level
    cam = level.camera
    width = layout.screen.world_width
    if width <= cam.max_width:
        wider = replace(level, camera=Camera(cam.x, cam.y, width, cam.max_width))
        if _same_view(Screen.from_level(wider), layout.screen):
            return wider
    return None


VIEW_CHANGES = "the tablet's view (and the slingshot's pull area on it) would change"


def check(layout: Layout, level: Level) -> tuple[Level, dict] | tuple[str, str]:
    """Settle, re-write and check a candidate: (the level at rest, what the checks found) or (kind, why)."""
    kept = _keep_view(layout, level)
    if kept is None:
        return "view", VIEW_CHANGES
    rest = _settled(kept)
    if isinstance(rest[0], str):
        return rest
    written, game = rest
    if not _same_view(Screen.from_level(written), layout.screen):
        return "view", VIEW_CHANGES
    reach = reachable_pigs(game)
    if reach.unreached:
        return "unreachable", f"no shot from the start hurts {reach.unreached[0]}"
    if written.pigs and (reach.best is None or reach.best.score <= 0):
        return "unreachable", "no shot from the start scores"

    def shot(s):
        return {"angle": round(s.angle, 3), "power": round(s.power, 4), "score": s.score}

    return written, {"pigs_hit_by": {pid: shot(s) for pid, s in reach.pigs.items()},
                     "best_shot": None if reach.best is None else shot(reach.best)}


def describe(layout: Layout, plan: Plan, opts: Options) -> list[str]:
    """What a candidate moves, unit by unit, and each group moved along its platform."""
    def text(dx, dy):
        return f"{dx:+.2f} units sideways" + (f", {dy:+.2f} up" if abs(dy) > 1e-9 else "")

    out = ["spacing mirrored"] if opts.mirror else []
    for u in layout.units:
        move = plan.platforms[u.platforms[0]] if u.platforms else plan.groups[u.groups[0]]
        out.append(f"{u.label}: {text(*move)}")
        for g in (g for sliders in u.sliders(layout).values() for g in sliders):
            own = (plan.groups[g][0] - move[0], plan.groups[g][1] - move[1])
            if math.hypot(*own) > 1e-9:
                out.append(f"{layout.groups[g].label}: {text(*own)} along its platform")
    return out


def make_variant(layout: Layout, index: int, seed: int = 0, opts: Options = Options()) -> Variant:
    """Variant `index` of the layout's level, drawn with the generator seeded by (seed, index, level)."""
    refusal = layout.refusal()
    if refusal:
        raise VariantError(refusal)
    rng = np.random.default_rng([seed, index, layout.digest])
    failures: Counter = Counter()
    examples: dict = {}
    for attempt in range(1, opts.attempts + 1):
        plan = draw(layout, rng, opts)
        if isinstance(plan, str):
            kind, why = "no room", plan
        elif plan.biggest() < MIN_MOVE:
            kind, why = "unchanged", f"nothing moved {MIN_MOVE:g} units or more"
        elif overlap(layout, plan):
            kind, why = "overlap", overlap(layout, plan)
        else:
            result = check(layout, apply(layout, plan))
            if not isinstance(result[0], str):
                return Variant(index, result[0], describe(layout, plan, opts), result[1], attempts=attempt)
            kind, why = result
        failures[kind] += 1
        examples.setdefault(kind, why)
    summary = "; ".join(f"{n} {kind} (e.g. {examples[kind]})" for kind, n in failures.most_common())
    return Variant(index, None, reason=f"none of {opts.attempts} candidates passed the checks: {summary}",
                   attempts=opts.attempts)


def nothing_moves(layout: Layout) -> str:
    if not layout.groups and not layout.platform_groups:
        return "the level has no blocks, pigs, TNT or platforms to move"
    return ("nothing can move: every structure and pig touches two supports or a platform's side, or stands "
            "too close to the slingshot")


# ---------------------------------------------------------------- files


def variant_path(out_dir, index: int, level: Level) -> Path:
    """Where variant `index` of a level is written: `DIR/vNN/<level file name>`, so it keeps the level's
    name, and `DIR/vNN/` holds a playable set of variant NN of every level written there."""
    return Path(out_dir) / f"v{index:02d}" / f"{level.name}.xml"


def manifest_path(out_dir, level: Level) -> Path:
    return Path(out_dir) / f"{level.name}.variants.json"


def write_variants(level_path, n: int, out_dir, seed: int = 0, opts: Options = Options(),
                   first: int = 1) -> list[Variant]:
    """Make variants first..first+n-1 of a level file, write each that could be made, and a manifest
    `DIR/<level>.variants.json` of what was moved and checked, or why a variant could not be made.
    Raises `LevelError` for an unreadable level, `VariantError` when nothing in it can move."""
    level = load_level(level_path)
    layout = Layout(level)
    variants = [make_variant(layout, i, seed, opts) for i in range(first, first + n)]
    out_dir = Path(out_dir)
    entries = []
    for v in variants:
        entry = {"index": v.index, "attempts": v.attempts}
        if v.level is not None:
            path = variant_path(out_dir, v.index, level)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(v.level.to_xml(), encoding="utf-8")
            entry.update(file=str(path.relative_to(out_dir)), moves=v.moves, checks=v.checks)
        else:
            entry["reason"] = v.reason
        entries.append(entry)
    out_dir.mkdir(parents=True, exist_ok=True)
    manifest = {"level": str(level_path), "name": level.name, "seed": seed, "options": asdict(opts),
                "lost_while_settling": layout.lost, "variants": entries}
    manifest_path(out_dir, level).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    return variants
