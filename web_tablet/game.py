"""The slingshot game: a Science Birds level simulated with pymunk, headless and deterministic.

Where the three Science Birds code lines differ, this game chooses (tables in `web_tablet.catalog`):
- Geometry of blocks, TNT, platforms and pigs: SB-orig, because most level files (IratusAves-style
  generators, the 2016-2020 competitions) were written against its sizes. Pigs are circles of the
  prefab size; SquareHole and TriangleHole are solid as in SB-orig (the hole is only drawn).
- Damage, hit points, densities, defences, bird colliders and multipliers: SB-PhyQ, the only version
  whose damage depends on mass and material coherently (SB-orig's material HP factors never take
  effect and SB-ANU's pigs die at the first touch). Damage per hit = max(|v_rel| x m_attacker x 11.22 x
  0.5 - defence, 0), the attacker being the body moving faster along v_rel; a bird's own hit uses
  11.22 x its material multiplier. Explosions fall off linearly to their radius (SB-PhyQ). The black
  bird gets the TNT's blast damage (SB-PhyQ's 20 would make it weaker than a red bird).
- Scoring: the AIBIRDS builds (SB-ANU / SB-PhyQ): 5000 per pig, 500 per block, 10 x round(damage)
  for a bird's hit that does not destroy (when above 10), 10000 per unused bird on a win; the score is
  frozen once the level is decided.
- Gravity: one space gravity of 9.81 x 0.48 for every body. 0.48 is the bird's launch gravity scale in
  all versions and SB-PhyQ's block scale (SB-orig blocks use 0.5); a single gravity keeps the flight
  exactly ballistic (`web_tablet.ballistics` reproduces it to the step) and needs no per-body Python
  callback. No linear drag (SB-PhyQ). Instead of SB-PhyQ's angular drag (in Chipmunk it would take a
  per-body Python callback every step), round bodies (circles, pigs, birds), which would otherwise roll forever, get a rolling
  resistance: a zero-rate motor to the ground whose torque is capped at 0.15 m g r, solved in C. A pig
  stops on a gently sloped platform as Unity's polygon pigs do; a Circle still rolls down a ramp.
- Contacts: Box2D mixes friction as sqrt(f1 f2) and restitution as max(r1, r2); Chipmunk multiplies.
  Shapes therefore carry sqrt(friction), which makes the product Box2D's mix exactly; static ground and
  platforms carry elasticity 1 so a body bounces off them with its own bounciness (Box2D's max with 0).
  Between two moving bodies the product rule remains (small bounciness values, little difference).
- Stepping: fixed 0.02 s, 20 solver iterations (Unity's 100 are not needed by Chipmunk's warm-started
  solver for these stacks), collision slop 0.005 units, sleeping after 0.5 s idle as in Unity.
- Level start: the world settles, until every body sleeps or for at most `SETTLE_SECONDS`, with every
  object immortal (SB-PhyQ's 2-s immortality, extended to the settling itself), so that levels written
  from nominal sizes, or generated structures that sag, do not kill their own pigs before the first shot.
  Asleep, not merely slow: a structure creeping below `SETTLE_SPEED` stays awake, crushes pigs once the
  immortality ends (a 109-object generated level lost 6 of its 18 pigs in 10 s without a shot), and
  costs the solver every step of every shot, where a sleeping one costs nothing until a shot reaches it.
- Turnover and the end: a shot resolves when every bird of it has come to rest or left the world and
  the world has settled (all bodies asleep or below `SETTLE_SPEED`), or after `SHOT_TIME_CAP`. Win and
  loss are decided then. Objects whose x leaves +-width x 8.75 are destroyed and score (SB-orig).
- Birds: launch velocity 10 x pull fraction from the pulled position (1-unit pull radius around the
  anchor), set analytically (no frame-rate-dependent drag). Specials on `tap()`: blue splits into three
  (+10, 0, -10 degrees, the intended spread), yellow gets an impulse of 4 along its velocity, black
  explodes (also on impact), white drops an egg that explodes on impact and is thrown up itself.
  Blue, yellow and white powers work only before the bird's first collision, black's at any time.
- Randomness: none in the physics. `seed` drives only the cosmetic idle hops of the waiting birds.

The game is composed of: web_tablet.world (the space, the objects and materials, stepping),
web_tablet.damage (damage and scoring), web_tablet.launch (launches and the birds' powers) and
web_tablet.checkpoint (checkpoints, snapshots, determinism). This module owns `Game`, the one face of
all of them (state, actions, snapshots, drawing); it must not hold physics, damage or launch rules.
"""
from __future__ import annotations

import math

import pymunk

from web_tablet import catalog, checkpoint
from web_tablet.damage import ShotOutcome
from web_tablet.launch import LaunchError, check_launch, launch_state  # noqa: F401  (the game's names)
from web_tablet.level import Level
from web_tablet.world import CHECK_EVERY, SETTLE_MIN_SECONDS, SETTLE_SECONDS, Drawable, Thing, World

PHASES = ("aiming", "flying", "won", "lost")
QUEUE_SPACING = 0.5          # units between waiting birds


def queue_position(sling, slot: int, radius: float) -> tuple[float, float]:
    """Where the `slot`-th waiting bird sits on the ground behind the slingshot (slot 1 is next)."""
    return sling[0] - 0.1 - QUEUE_SPACING * slot, catalog.GROUND_Y + radius


class Game:
    """One level being played. Headless: `launch()` runs a shot to rest; real time: `fire()`, `step()`."""

    def __init__(self, level: Level, seed: int = 0):
        self.level = level
        self.seed = seed
        self._w = World(level, seed)
        self._settle()
        self._checkpoint: bytes | None = None    # pickled world every restore starts from; None: due
        self._log: list[tuple[int, str, tuple]] = []     # actions since the checkpoint: (step, name, args)

    def _settle(self) -> None:
        w = self._w
        w.immortal = True
        min_steps = round(SETTLE_MIN_SECONDS / catalog.DT)
        for i in range(round(SETTLE_SECONDS / catalog.DT)):
            w.step_once()
            if i >= min_steps and i % CHECK_EVERY == 0 and w.asleep():
                break
        w.remove_out_of_world()
        w.immortal = False
        w.time = 0.0
        w.steps = 0

    # --- state ---------------------------------------------------------------------------------

    @property
    def phase(self) -> str:
        return self._w.phase

    @property
    def score(self) -> int:
        return self._w.score

    @property
    def birds_left(self) -> int:
        """Birds not yet fired (the ready one included)."""
        return len(self._w.queue)

    @property
    def attempt(self) -> int:
        return self._w.attempt

    @property
    def time(self) -> float:
        return self._w.time

    @property
    def trajectory(self) -> list[tuple[float, float]]:
        return list(self._w.trajectory)

    @property
    def anchor(self) -> tuple[float, float]:
        return self._w.anchor

    @property
    def pigs_left(self) -> int:
        return sum(1 for t in self._w.things.values() if t.kind == "pig")

    def things(self, kind: str | None = None) -> list[Thing]:
        """Live objects (in id order of creation), optionally of one kind."""
        return [t for t in self._w.things.values() if t.alive and (kind is None or t.kind == kind)]

    def settled(self) -> bool:
        return self._w.settled()

    def next_bird(self) -> str | None:
        """The type of the bird on (or next for) the slingshot; None when none is left."""
        return self._w.queue[0] if self._w.queue else None

    def touches(self, point, radius: float) -> bool:
        """Whether a ball of `radius` centred at `point` would touch a live object, a platform or the ground."""
        hits = self._w.space.point_query((float(point[0]), float(point[1])), float(radius), pymunk.ShapeFilter())
        return any(not h.shape.sensor for h in hits)

    # --- snapshots -----------------------------------------------------------------------------

    def _live(self) -> World:
        """The world to advance or snapshot. When a checkpoint is due (the level has settled or a shot
        has resolved) the world is first rebuilt from its own pickle, snapshot or not, so that every game
        continues from a rebuilt world. Due, not taken at once: a shot imagined and then undone by
        `restore()` never pays for it."""
        if self._checkpoint is None:
            self._checkpoint, self._w = checkpoint.rebuilt(self._w)
            self._log = []
        return self._w

    def snapshot(self) -> bytes:
        """The exact game state: the last checkpoint, the actions since and the steps taken. The live world
        goes on as it would have, so taking a snapshot changes nothing."""
        w = self._live()
        return checkpoint.snapshot(self.level.path, self._checkpoint, self._log, w)

    def restore(self, snap: bytes) -> None:
        """Return to a snapshot: rebuild its checkpoint and replay the actions and steps since."""
        self._w, self._checkpoint, self._log = checkpoint.restore(snap, self.level.path)

    # --- actions -------------------------------------------------------------------------------

    def launch(self, angle_deg: float, power: float, tap_at: float | None = None) -> ShotOutcome:
        """Fire and simulate until the shot resolves. `tap_at`: seconds after launch to use the power."""
        w = self._live()
        w.fire(angle_deg, power, tap_at)
        while True:
            out = w.step_once()
            if out is not None:
                w.acc = 0.0
                self._checkpoint = None
                return out

    def fire(self, angle_deg: float, power: float) -> None:
        """Start a shot without stepping (real-time play)."""
        w = self._live()
        w.fire(angle_deg, power)
        self._log.append((w.steps, "fire", (angle_deg, power)))

    def tap(self) -> bool:
        w = self._live()
        used = w.tap()
        if used:
            self._log.append((w.steps, "tap", ()))
        return used

    def step(self, seconds: float) -> list[ShotOutcome]:
        """Advance game time by `seconds` in fixed steps (the remainder carries over); resolved shots."""
        if not math.isfinite(seconds) or seconds < 0:
            raise ValueError(f"step seconds {seconds!r} must be a finite number >= 0")
        if self._w.phase in ("won", "lost"):
            return []
        w = self._live()
        w.acc += seconds
        events = []
        while w.acc >= catalog.DT - 1e-12:
            w.acc -= catalog.DT
            out = w.step_once()
            if out is not None:
                events.append(out)
                self._checkpoint = None
                if w.phase in ("won", "lost"):
                    w.acc = 0.0
                    break
                w = self._live()
        return events

    # --- drawing -------------------------------------------------------------------------------

    def drawables(self) -> list[Drawable]:
        """Everything on screen in world units: platforms, blocks, TNT, pigs, birds, the slingshot."""
        w = self._w
        out: list[Drawable] = [Drawable("slingshot", "slingshot", "Slingshot", "", w.sling[0], w.sling[1], 0.0, 1.0)]
        out += w.platforms
        out += [self._drawable(t) for t in self.things()]
        out += self._queued_birds()
        return out

    def birds(self) -> list[Drawable]:
        """The birds only: flying ones (with eggs) first, then the ready and the waiting ones."""
        return [self._drawable(t) for t in self.things() if t.kind in ("bird", "egg")] + self._queued_birds()

    @staticmethod
    def _drawable(t: Thing) -> Drawable:
        b = t.body
        d = Drawable(t.kind, t.id, t.type, t.material, b.position.x, b.position.y, math.degrees(b.angle), t.health,
                     state="flying" if t.kind in ("bird", "egg") else "")
        if isinstance(t.shape, pymunk.Circle):
            d.circle = (b.position.x, b.position.y, t.shape.radius)
        else:
            d.polygon = [tuple(b.local_to_world(v)) for v in t.shape.get_vertices()]
        return d

    def _queued_birds(self) -> list[Drawable]:
        w = self._w
        out = []
        for i, type_ in enumerate(w.queue):
            tid = f"bird{w.fired + i}"
            r = catalog.BIRD_TYPES[type_].radius
            hop = 0.0
            if i == 0 and w.phase == "aiming":
                x, y, state = w.anchor[0], w.anchor[1], "ready"
            else:
                slot = i if w.phase == "aiming" else i + 1
                hop = 0.15 * max(0.0, math.sin(2 * math.pi * (w.time * 0.7 + w.hop_phase[w.fired + i]))) ** 8
                x, y = queue_position(w.sling, slot, r)
                y, state = y + hop, "waiting"
            out.append(Drawable("bird", tid, type_, "", x, y, 0.0, 1.0, circle=(x, y, r), state=state, hop=hop))
        return out
