"""Checking a level variant: the candidate settled by the game, written at rest and read back, stable
for `REST_SECONDS` more, the tablet's view (and so the slingshot's pull area on it) the original's,
and every pig reachable by the search (`web_tablet.search.reachable_pigs`) with a shot that scores.
It owns `REST_SECONDS`, `VIEW_TOLERANCE` and `VIEW_CHANGES`; it must not group, draw or move anything,
nor write files (`web_tablet.variant_layout`, `variant_moves`, `variants`).
"""
from __future__ import annotations

from dataclasses import replace

from web_tablet.game import SETTLE_SECONDS, Game
from web_tablet.level import Camera, Level
from web_tablet.screen import Screen
from web_tablet.search import reachable_pigs
from web_tablet.variant_layout import Layout
from web_tablet.variant_rest import at_rest, drift

REST_SECONDS = 2.0  # the variant is watched at rest this long after settling
VIEW_TOLERANCE = 1e-6  # the view's left, top (world units) and scale (pixels per unit), relative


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
