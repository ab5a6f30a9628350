"""Searching for shots by simulation: what a shot would do from the game's current state, imagined on a
snapshot and undone, so the game is left as it was. The skilled teacher and the oracle (`bench.teachers`)
choose their shots with it, and the level variants (`web_tablet.variants`) check with it that every pig
can still be reached.

- `candidates`: the shots a skilled player considers: the helper's low and high arcs through each of the
  nearest pigs at a full and a lighter pull, each nudged a little lower and higher.
- `oracle_shot`: a grid over angle x power plus those candidates, refined around the best.
- `reachable_pigs`: for each pig, a shot from the current state that hurts it (kills or damages it),
  and a shot that scores.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from web_tablet.ballistics import solutions_through

ANGLE_RANGE = (-10.0, 80.0)  # degrees a player ever aims in
POWER_RANGE = (0.2, 1.0)
CANDIDATE_POWERS = (1.0, 0.8)  # pulls a skilled player tries the helper's arcs with
NUDGE_DEG = 1.5  # and each arc a little lower and higher (the structure in front of or behind the pig)
GRID_ANGLES = tuple(float(a) for a in np.arange(0.0, 76.0, 5.0))
GRID_POWERS = (0.55, 0.7, 0.85, 1.0)
REFINE_DEG = 2.5  # the oracle's refinement step; power steps are REFINE_DEG / 50


@dataclass(frozen=True)
class Imagined:
    """What one shot would do from the state it was imagined in."""
    angle: float
    power: float
    score: int  # score gained
    killed: int  # pigs killed
    pigs_hit: frozenset = frozenset()  # ids of the pigs it killed or damaged

    @property
    def gain(self) -> tuple[int, int]:
        """How shots are ranked: score gained, then pigs killed."""
        return self.score, self.killed


def clip(angle: float, power: float) -> tuple[float, float]:
    return float(np.clip(angle, *ANGLE_RANGE)), float(np.clip(power, *POWER_RANGE))


def pig_points(game) -> list[tuple[float, float]]:
    """The pigs a player can see, nearest to the slingshot first."""
    sx = game.anchor[0]
    pts = [(float(p.body.position.x), float(p.body.position.y)) for p in game.things("pig")]
    return sorted(pts, key=lambda xy: abs(xy[0] - sx))


def arcs(game, target, power: float = 1.0) -> list[tuple[float, float]]:
    """(angle, power) of the low then the high arc through `target` at this pull, as the tablet's
    helper gives them."""
    return [(float(a), float(p)) for a, p in solutions_through(game, target, power)]


def _pig_health(game) -> dict[str, float]:
    return {p.id: p.hp for p in game.things("pig")}


def imagining(game, shots):
    """Yield what each shot would do from the current state, each simulated and undone; however the
    caller stops, the game is left in the state it was in."""
    snap = game.snapshot()
    before = _pig_health(game)
    try:
        for angle, power in shots:
            o = game.launch(angle, power)
            after = _pig_health(game)
            hit = frozenset(pid for pid, hp in before.items() if after.get(pid, 0.0) < hp)
            game.restore(snap)
            yield Imagined(angle, power, int(o.score_gained), int(o.pigs_killed), hit)
    finally:
        game.restore(snap)


def imagine(game, shots: list[tuple[float, float]]) -> list[Imagined]:
    """What each shot would do from the current state (see `imagining`)."""
    return list(imagining(game, shots))


def best_of(game, shots: list[tuple[float, float]]) -> Imagined:
    """The shot that would gain most (ties: the first listed)."""
    scored = imagine(game, shots)
    return max(enumerate(scored), key=lambda js: (js[1].gain, -js[0]))[1]


def candidates(game, per_arc_variations: int = 1, max_pigs: int | None = 3,
               powers: tuple[float, ...] = CANDIDATE_POWERS) -> list[tuple[float, float]]:
    """The shots a skilled player considers: both arcs through each of the nearest `max_pigs` pigs (all
    when None) at each pull, each nudged `per_arc_variations` times a little lower and higher."""
    out: list[tuple[float, float]] = []
    for target in pig_points(game)[:max_pigs]:
        for pull in powers:
            for angle, power in arcs(game, target, pull):
                out.append((angle, power))
                for i in range(1, per_arc_variations + 1):
                    out += [(angle - NUDGE_DEG * i, power), (angle + NUDGE_DEG * i, power)]
    return list(dict.fromkeys(clip(a, p) for a, p in out))


def grid() -> list[tuple[float, float]]:
    return [(a, p) for a in GRID_ANGLES for p in GRID_POWERS]


def oracle_shot(game) -> Imagined:
    """The best shot of a grid search over angle x power and the skilled candidates, refined around the
    best by one step each way in angle and power."""
    best = best_of(game, grid() + candidates(game))
    a0, p0 = best.angle, best.power
    local = [clip(a0 + da, p0 + dp) for da in (-REFINE_DEG, 0.0, REFINE_DEG)
             for dp in (-REFINE_DEG / 50, 0.0, REFINE_DEG / 50) if (da, dp) != (0.0, 0.0)]
    refined = best_of(game, local)
    return refined if refined.gain > best.gain else best


@dataclass(frozen=True)
class Reach:
    """Which shot first hurt each pig (None: none did) and the best shot tried."""
    pigs: dict
    best: Imagined | None

    @property
    def unreached(self) -> list[str]:
        return [pid for pid, shot in self.pigs.items() if shot is None]


def reachable_pigs(game) -> Reach:
    """For every pig, the first shot found that hurts it (kills or damages it) from the current state.
    Tries the arcs through every pig first, then the oracle's grid, and stops once every pig is hurt and
    some shot has scored."""
    found: dict[str, Imagined | None] = {p.id: None for p in game.things("pig")}
    best = None
    for shot in imagining(game, candidates(game, max_pigs=None) + grid()):
        for pid in shot.pigs_hit:
            if found[pid] is None:
                found[pid] = shot
        if best is None or shot.gain > best.gain:
            best = shot
        if all(found.values()) and best.score > 0:
            break
    return Reach(found, best)
