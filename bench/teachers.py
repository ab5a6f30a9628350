"""Simulated teachers with the habits of the paper's participants, each choosing a launch (angle, power)
for the game state in front of it. All randomness comes from the generator passed in, so a teacher
seeded the same way plays the same shots.

- **Novice**: aims at a pig with the tablet's ballistic helper (the low arc through the pig nearest the
  slingshot, now and then another pig or the high arc), with motor noise on angle and power, and
  sometimes an exploratory shot anywhere.
- **Skilled**: tries a few candidate shots in its head (the low and high arcs through each pig, and
  small variations of them) by simulating them from the current state, plays the best, with little
  noise. "In its head" is a snapshot/restore of the game: the real game state is left as it was.
- **Oracle**: the upper limit, never a participant: searches a grid of angle x power by simulation from
  the state (plus the skilled teacher's candidates), refines around the best, plays it exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from web_tablet.ballistics import solutions_through

ANGLE_RANGE = (-10.0, 80.0)  # degrees a teacher ever aims in
POWER_RANGE = (0.2, 1.0)


@dataclass(frozen=True)
class Shot:
    angle: float
    power: float
    kind: str  # how the teacher chose it: "aimed", "explore", "searched"


def _clip(angle: float, power: float) -> tuple[float, float]:
    return float(np.clip(angle, *ANGLE_RANGE)), float(np.clip(power, *POWER_RANGE))


def pig_points(game) -> list[tuple[float, float]]:
    """The pigs a teacher can see, nearest to the slingshot first."""
    sx = game.anchor[0]
    pts = [(float(p.body.position.x), float(p.body.position.y)) for p in game.things("pig")]
    return sorted(pts, key=lambda xy: abs(xy[0] - sx))


def arcs(game, target, power: float = 1.0) -> list[tuple[float, float]]:
    """(angle, power) of the low then the high arc through `target` at this pull, as the tablet's
    helper gives them."""
    return [(float(a), float(p)) for a, p in solutions_through(game, target, power)]


def imagined_scores(game, shots: list[tuple[float, float]]) -> list[tuple[int, int]]:
    """What each shot would gain from the current state, (score, pigs killed), each simulated and
    undone: the game is left in the state it was in."""
    snap = game.snapshot()
    out = []
    try:
        for angle, power in shots:
            o = game.launch(angle, power)
            out.append((int(o.score_gained), int(o.pigs_killed)))
            game.restore(snap)
    finally:
        game.restore(snap)
    return out


def best_of(game, shots: list[tuple[float, float]]) -> tuple[tuple[int, int], tuple[float, float]]:
    """The shot that would gain most (ties: the first listed), with what it would gain."""
    scored = imagined_scores(game, shots)
    i = max(range(len(shots)), key=lambda j: (scored[j], -j))
    return scored[i], shots[i]


@dataclass(frozen=True)
class Novice:
    """A first-time player: aims with the helper, shaky hands, curious."""
    angle_sd: float = 4.0  # motor noise, degrees
    power_sd: float = 0.06  # motor noise, pull fraction
    explore_p: float = 0.15  # chance of an exploratory shot anywhere
    other_pig_p: float = 0.3  # chance of aiming at a pig other than the nearest
    high_arc_p: float = 0.15  # chance of choosing the high arc when there is one
    name: str = "novice"

    def choose(self, game, rng: np.random.Generator) -> Shot:
        pigs = pig_points(game)
        if not pigs or rng.random() < self.explore_p:
            return Shot(*_clip(rng.uniform(5, 70), rng.uniform(0.5, 1.0)), "explore")
        target = pigs[int(rng.integers(len(pigs)))] if rng.random() < self.other_pig_p else pigs[0]
        options = arcs(game, target)
        if not options:
            return Shot(*_clip(rng.uniform(5, 70), 1.0), "explore")
        angle, power = options[1] if len(options) > 1 and rng.random() < self.high_arc_p else options[0]
        return Shot(*_clip(angle + rng.normal(0, self.angle_sd), power + rng.normal(0, self.power_sd)), "aimed")


CANDIDATE_POWERS = (1.0, 0.8)  # pulls a skilled player tries the helper's arcs with
NUDGE_DEG = 1.5  # and each arc a little lower and higher (the structure in front of or behind the pig)


def candidates(game, per_arc_variations: int = 1, max_pigs: int = 3) -> list[tuple[float, float]]:
    """The shots a skilled player considers: both arcs through each of the nearest pigs at a full and
    a lighter pull, each nudged a little lower and higher."""
    out: list[tuple[float, float]] = []
    for target in pig_points(game)[:max_pigs]:
        for pull in CANDIDATE_POWERS:
            for angle, power in arcs(game, target, pull):
                out.append((angle, power))
                for i in range(1, per_arc_variations + 1):
                    out += [(angle - NUDGE_DEG * i, power), (angle + NUDGE_DEG * i, power)]
    return list(dict.fromkeys(_clip(a, p) for a, p in out))


@dataclass(frozen=True)
class Skilled:
    """An experienced player: imagines a handful of shots, plays the best one steadily."""
    angle_sd: float = 1.0
    power_sd: float = 0.015
    variations: int = 1  # nudges of each arc tried, each way (0: the arcs only)
    max_pigs: int = 3
    name: str = "skilled"

    def choose(self, game, rng: np.random.Generator) -> Shot:
        options = candidates(game, self.variations, self.max_pigs)
        if not options:
            return Shot(*_clip(45.0, 1.0), "explore")
        angle, power = best_of(game, options)[1]
        return Shot(*_clip(angle + rng.normal(0, self.angle_sd), power + rng.normal(0, self.power_sd)), "searched")


@dataclass(frozen=True)
class Oracle:
    """The upper limit: a grid search over angle x power by simulation, refined around the best."""
    angles: tuple[float, ...] = tuple(np.arange(0.0, 76.0, 5.0))
    powers: tuple[float, ...] = (0.55, 0.7, 0.85, 1.0)
    refine: float = 2.5  # degrees; power steps are refine / 50
    name: str = "oracle"

    def choose(self, game, rng: np.random.Generator | None = None) -> Shot:
        options = [(float(a), p) for a in self.angles for p in self.powers] + candidates(game)
        gain, (a0, p0) = best_of(game, options)
        local = [_clip(a0 + da, p0 + dp) for da in (-self.refine, 0.0, self.refine)
                 for dp in (-self.refine / 50, 0.0, self.refine / 50) if (da, dp) != (0.0, 0.0)]
        local_gain, local_best = best_of(game, local)
        return Shot(*(local_best if local_gain > gain else (a0, p0)), "searched")


TEACHERS = {"novice": Novice, "skilled": Skilled, "oracle": Oracle}


def make_teacher(name: str):
    try:
        return TEACHERS[name]()
    except KeyError:
        raise ValueError(f"unknown teacher {name!r}; known: {', '.join(TEACHERS)}") from None
