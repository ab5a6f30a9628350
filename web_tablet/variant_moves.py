"""Drawing a level variant's moves: the options, a random placement of every unit sideways (mirrored
and raised if asked) and of each group along its platform, keeping `MIN_GAP` and the limits of
`web_tablet.variant_layout`, the check that moved things do not come too close, the moved level, and
the description of what moved. It owns `Options`, `Plan`, `SHIFT`, `ATTEMPTS` and `SHOWN`; it must not
settle, check or write a candidate (`web_tablet.variant_checks`, `variants`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from web_tablet.level import Level
from web_tablet.structures import Box
from web_tablet.variant_layout import MIN_GAP, Layout, _gap, _shift_box
from web_tablet.variant_rest import with_objects

SHIFT = 1.5  # default: most units a group moves sideways
ATTEMPTS = 40  # default: candidates drawn per variant
SHOWN = 0.005  # the least move a variant's description tells (it prints units to two decimals)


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
class Plan:
    """A candidate: how far each group and each platform group moves, (dx, dy) in units."""
    groups: dict
    platforms: dict

    def biggest(self) -> float:
        return max([math.hypot(*m) for m in (*self.groups.values(), *self.platforms.values())] + [0.0])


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


def describe(layout: Layout, plan: Plan, opts: Options) -> list[str]:
    """What a candidate moves, unit by unit, and each group moved along its platform."""
    def text(dx, dy):
        return f"{dx:+.2f} units sideways" + (f", {dy:+.2f} up" if abs(dy) >= SHOWN else "")

    out = ["spacing mirrored"] if opts.mirror else []
    for u in layout.units:
        move = plan.platforms[u.platforms[0]] if u.platforms else plan.groups[u.groups[0]]
        out.append(f"{u.label}: {text(*move)}")
        for g in (g for sliders in u.sliders(layout).values() for g in sliders):
            own = (plan.groups[g][0] - move[0], plan.groups[g][1] - move[1])
            if math.hypot(*own) >= SHOWN:
                out.append(f"{layout.groups[g].label}: {text(*own)} along its platform")
    return out
