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

This module owns making a variant (drawing candidates until one passes) and writing variants with
their manifest; it must not touch how a level is grouped (`web_tablet.variant_layout`), settled
(`web_tablet.variant_rest`), moved (`web_tablet.variant_moves`) or checked (`web_tablet.variant_checks`),
whose names it re-exports for the modules and tests that import them from here.
"""
from __future__ import annotations

import json
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from web_tablet.level import Level, load_level
from web_tablet.variant_checks import REST_SECONDS, VIEW_CHANGES, VIEW_TOLERANCE, check  # noqa: F401
from web_tablet.variant_layout import (MIN_GAP, SLING_CLEAR, SUPPORT_GAP, VIEW_MARGIN, Layout,  # noqa: F401
                                       clusters, nothing_moves)
from web_tablet.variant_moves import ATTEMPTS, SHIFT, SHOWN, Options, Plan, apply, describe, draw, overlap  # noqa: F401
from web_tablet.variant_rest import DRIFT, TURN_DEG, at_rest, drift, settled_objects, with_objects  # noqa: F401

MIN_MOVE = 0.3  # a variant moves some group at least this far


class VariantError(ValueError):
    """A level that gives no variants at all; the message says why."""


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
