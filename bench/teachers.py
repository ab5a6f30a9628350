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

from web_tablet.search import arcs, best_of, candidates, clip, oracle_shot, pig_points


@dataclass(frozen=True)
class Shot:
    angle: float
    power: float
    kind: str  # how the teacher chose it: "aimed", "explore", "searched"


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
            return Shot(*clip(rng.uniform(5, 70), rng.uniform(0.5, 1.0)), "explore")
        target = pigs[int(rng.integers(len(pigs)))] if rng.random() < self.other_pig_p else pigs[0]
        options = arcs(game, target)
        if not options:
            return Shot(*clip(rng.uniform(5, 70), 1.0), "explore")
        angle, power = options[1] if len(options) > 1 and rng.random() < self.high_arc_p else options[0]
        return Shot(*clip(angle + rng.normal(0, self.angle_sd), power + rng.normal(0, self.power_sd)), "aimed")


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
            return Shot(*clip(45.0, 1.0), "explore")
        best = best_of(game, options)
        angle, power = best.angle, best.power
        return Shot(*clip(angle + rng.normal(0, self.angle_sd), power + rng.normal(0, self.power_sd)), "searched")


@dataclass(frozen=True)
class Oracle:
    """The upper limit: a grid search over angle x power by simulation, refined around the best
    (`web_tablet.search.oracle_shot`)."""
    name: str = "oracle"

    def choose(self, game, rng: np.random.Generator | None = None) -> Shot:
        best = oracle_shot(game)
        return Shot(best.angle, best.power, "searched")


TEACHERS = {"novice": Novice, "skilled": Skilled, "oracle": Oracle}


def make_teacher(name: str):
    try:
        return TEACHERS[name]()
    except KeyError:
        raise ValueError(f"unknown teacher {name!r}; known: {', '.join(TEACHERS)}") from None
