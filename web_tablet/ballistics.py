"""Where a launched bird flies, where its flight first meets the world (its aim), and which launches pass
through a given world point.

The flight is the game's own: released `power` x the drag radius behind the anchor at 10 x power
units/s (`web_tablet.launch.launch_state`), under the single gravity `catalog.G`, integrated by Chipmunk's
fixed step (position first, then velocity), which gives exactly
    p(t) = p0 + v0 t - (0, G/2) t (t - dt)      at every step time t = n dt,
so a trajectory computed here lies on the simulated one until the first contact.
"""
from __future__ import annotations

import math

from web_tablet import catalog
from web_tablet.game import Game, check_launch, launch_state
from web_tablet.level import Level

ANGLE_SAMPLES = 360
BISECTIONS = 60


def _anchor(level_or_game) -> tuple[float, float]:
    if isinstance(level_or_game, Game):
        return level_or_game.anchor
    if isinstance(level_or_game, Level):
        return level_or_game.slingshot.anchor
    raise TypeError(f"expected a Level or a Game, got {type(level_or_game).__name__}")


def position_at(anchor, angle_deg: float, power: float, t: float) -> tuple[float, float]:
    """The free-flying bird's centre `t` seconds after release."""
    (x0, y0), (vx, vy) = launch_state(anchor, angle_deg, power)
    return x0 + vx * t, y0 + vy * t - 0.5 * catalog.G * t * (t - catalog.DT)


def trajectory(level_or_game, angle_deg: float, power: float, seconds: float = 6.0) -> list[tuple[float, float]]:
    """Step-by-step free-flight points (the release point first) for `seconds`."""
    anchor = _anchor(level_or_game)
    n = int(round(seconds / catalog.DT))
    return [position_at(anchor, angle_deg, power, k * catalog.DT) for k in range(n + 1)]


def _miss(anchor, angle_deg: float, power: float, target) -> float | None:
    """Height of the flight above the target when it reaches the target's x (None: never reaches it)."""
    (x0, _), (vx, _) = launch_state(anchor, angle_deg, power)
    if vx <= 1e-12:
        return None
    t = (target[0] - x0) / vx
    if t <= 0:
        return None
    return position_at(anchor, angle_deg, power, t)[1] - target[1]


def solutions_through(level_or_game, target_xy, power: float | None = None) -> list[tuple[float, float]]:
    """The (angle degrees, power) launches whose flight passes through `target_xy`, low arc first
    (usually two, one or none). `power` defaults to full power."""
    anchor = _anchor(level_or_game)
    p = 1.0 if power is None else float(power)
    check_launch(0.0, p)
    tx, ty = float(target_xy[0]), float(target_xy[1])
    if not (math.isfinite(tx) and math.isfinite(ty)):
        raise ValueError(f"target {target_xy!r} is not a finite point")
    lo, hi = -90.0 + 1e-6, 90.0 - 1e-6
    angles = [lo + (hi - lo) * i / ANGLE_SAMPLES for i in range(ANGLE_SAMPLES + 1)]
    misses = [_miss(anchor, a, p, (tx, ty)) for a in angles]
    found = []
    for a0, a1, m0, m1 in zip(angles, angles[1:], misses, misses[1:]):
        if m0 is None or m1 is None or (m0 > 0) == (m1 > 0):
            continue
        for _ in range(BISECTIONS):
            mid = 0.5 * (a0 + a1)
            mm = _miss(anchor, mid, p, (tx, ty))
            if mm is None:
                break
            if (mm > 0) == (m0 > 0):
                a0, m0 = mid, mm
            else:
                a1 = mid
        found.append((0.5 * (a0 + a1), p))
    return found


def first_contact(game: Game, angle_deg: float, power: float, seconds: float = 6.0) -> tuple[float, float]:
    """The aim of a launch in the game's present state: the bird's centre at the first step its free
    flight touches a live object, a platform or the ground (the last free-flight point if it touches
    nothing within `seconds`, or leaves the world)."""
    bird = game.next_bird() or "BirdRed"
    radius = catalog.BIRD_TYPES[bird].radius
    half = game.level.half_width
    points = trajectory(game, angle_deg, power, seconds)
    for p in points[1:]:
        if abs(p[0]) > half or game.touches(p, radius):
            return p
    return points[-1]


def launch_through(level_or_game, target_xy, power: float, near_angle: float) -> tuple[float, float] | None:
    """The launch at this `power` whose flight passes through `target_xy`, on the arc nearest
    `near_angle` (None when no launch at this power reaches it)."""
    options = solutions_through(level_or_game, target_xy, power)
    return min(options, key=lambda o: abs(o[0] - near_angle)) if options else None


def solution_launch(solution: dict, game: Game | None = None) -> tuple[float, float]:
    """The launch (angle degrees, power) of a solution. With the `game` in front of the player and an
    `aim` in the solution (the point the shot should first meet, as the learner adapted it to this
    state), the launch at the solution's power through that point on the arc nearest its angle."""
    angle, power = float(solution["angle"]), float(solution["power"])
    aim = solution.get("aim")
    if game is not None and aim:
        through = launch_through(game, aim[0], min(max(power, 1e-3), 1.0), angle)
        if through is not None:
            return float(through[0]), float(through[1])
    return angle, power
