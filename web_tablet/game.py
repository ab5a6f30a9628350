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

Same level, same calls: same outcome, on the same machine, snapshots or not. A pickled pymunk world is
not the world it was pickled from: sleeping bodies lose their contact memory and sleep each on its own,
shapes get new hash ids (which order the spatial index and so the solver), constraints lose their
warm-start impulses, polygons come back with the convex hull's vertex order. So the game continues from
a world rebuilt from its own pickle at fixed points, whether or not anyone takes a snapshot: once the
level has settled and after each shot resolves (before the world is next advanced or snapshotted). A
snapshot is the last such checkpoint plus the actions and steps since; `restore()` rebuilds the
checkpoint and replays them, and `snapshot()` leaves the live world's future as it was.
"""
from __future__ import annotations

import math
import numbers
import pickle
import random
from dataclasses import dataclass, field

import pymunk

from web_tablet import catalog
from web_tablet.level import Level, LevelObject

ITERATIONS = 20
COLLISION_SLOP = 0.005
SLEEP_TIME = 0.5
IDLE_SPEED = 0.03
SETTLE_SECONDS = 15.0        # every shared real level sleeps within 11.2 s
SETTLE_MIN_SECONDS = 1.0     # overlaps are pushed apart by position correction, invisible in velocities
SETTLE_SPEED = 0.05          # units/s
SETTLE_SPIN = 0.1            # rad/s
BIRD_REST_STEPS = 25         # a bird slower than BIRD_REST_SPEED for this many steps is at rest
BIRD_REST_SPEED = 0.1
SHOT_TIME_CAP = 20.0         # SB-PhyQ kills a bird 20 s after launch
CHECK_EVERY = 5              # steps between settle / out-of-world checks
ROLLING_RESISTANCE = 0.15    # round bodies: a braking torque up to this x m g r (holds on slopes < 8.6 deg)
MIN_IMPACT_SPEED = 0.2       # hits slower than this cannot damage anything
TRAJECTORY_MAX_POINTS = 2000
EDGE = 7                     # collision type of the sensors beyond the world's left and right edges
PHASES = ("aiming", "flying", "won", "lost")
QUEUE_SPACING = 0.5          # units between waiting birds
BIRD_FILTER = pymunk.ShapeFilter(group=1)


class LaunchError(ValueError):
    """A launch the game cannot take (bad angle or power, or not the moment for it)."""


@dataclass
class ShotOutcome:
    score_gained: int
    pigs_killed: int
    blocks_destroyed: int
    won: bool
    lost: bool
    sim_seconds: float
    attempt: int = 0
    bird: str = ""
    score: int = 0
    birds_left: int = 0


@dataclass
class Thing:
    """One simulated object. Ids are stable for the life of the level (`pig0`, `block3`, `bird1`)."""
    id: str
    kind: str            # block, pig, tnt, bird, egg
    type: str
    material: str
    hp: float
    max_hp: float
    defence: float
    round: bool
    body: pymunk.Body | None = None
    shape: pymunk.Shape | None = None
    alive: bool = True
    hit: bool = False        # birds and eggs: has collided at least once
    power_used: bool = False
    rest_steps: int = 0
    brake: pymunk.SimpleMotor | None = None   # round bodies: rolling resistance

    @property
    def health(self) -> float:
        return max(0.0, min(1.0, self.hp / self.max_hp)) if self.max_hp > 0 else 1.0


@dataclass
class Drawable:
    """Something to draw, in world units. `polygon` (world vertices) or `circle` (cx, cy, r)."""
    kind: str            # block, pig, tnt, platform, bird, egg, slingshot
    id: str
    type: str
    material: str
    x: float
    y: float
    angle: float         # degrees
    health: float
    polygon: list[tuple[float, float]] | None = None
    circle: tuple[float, float, float] | None = None
    state: str = ""      # birds: waiting, ready, flying
    hop: float = 0.0     # a waiting bird's idle hop, included in y (a view may draw it still)


@dataclass
class _Shot:
    start_time: float
    start_score: int
    start_pigs: int
    start_blocks: int
    bird: str
    birds: list[str] = field(default_factory=list)   # ids of this shot's flying birds and eggs
    tap_at: float | None = None


class _Space(pymunk.Space):
    """A pymunk space that pickles its contact cache in shape order. pymunk lists the cached arbiters in
    hash-set order, which follows memory addresses; sorted, a checkpoint does not depend on them."""

    def __getstate__(self):
        d = super().__getstate__()
        order = {id(s): i for i, s in enumerate(self.shapes)}
        d["special"] = [(k, sorted(v, key=lambda a: (order[id(a["a"])], order[id(a["b"])])) if k == "arbiters" else v)
                        for k, v in d["special"]]
        return d


class _World:
    """All mutable game state; pickled whole for snapshots (the collision handler is a bound method)."""

    def __init__(self, level: Level, seed: int):
        self.half_width = level.half_width
        self.anchor = level.slingshot.anchor
        self.sling = (level.slingshot.x, level.slingshot.y)
        self.space = self._make_space(level)
        self.things: dict[str, Thing] = {}
        self.platforms: list[Drawable] = []
        self.queue: list[str] = list(level.birds)     # birds not yet fired, in firing order
        self.fired = 0
        self.time = 0.0
        self.score = 0
        self.phase = "aiming"
        self.attempt = 0
        self.pigs_killed = 0
        self.blocks_destroyed = 0
        self.immortal = False
        self.shot: _Shot | None = None
        self.trajectory: list[tuple[float, float]] = []
        self.pending_blasts: list[tuple[tuple[float, float], catalog.Blast]] = []
        self.dead: list[Thing] = []          # killed during a step, removed after it
        self.acc = 0.0
        self.steps = 0
        self.hop_phase = [random.Random(seed * 1000 + i).random() for i in range(len(level.birds))]
        for i, o in enumerate(level.platforms):
            self._add_platform(i, o)
        counters = {"block": 0, "pig": 0, "tnt": 0}
        for o in [*level.blocks, *level.pigs, *level.tnts]:
            self._add_object(f"{o.kind}{counters[o.kind]}", o)
            counters[o.kind] += 1
        self.near_edge: dict[str, Thing] = {}      # things touching an edge sensor (candidates to leave)
        self.space.on_collision(None, None, begin=self._on_begin)
        self.space.on_collision(EDGE, None, begin=self._on_edge, separate=self._off_edge)

    # --- building ------------------------------------------------------------------------------

    def _make_space(self, level: Level) -> pymunk.Space:
        space = _Space()
        space.gravity = (0.0, -catalog.G)
        space.iterations = ITERATIONS
        space.collision_slop = COLLISION_SLOP
        space.sleep_time_threshold = SLEEP_TIME
        space.idle_speed_threshold = IDLE_SPEED
        reach = level.half_width + 50.0
        ground = pymunk.Poly(space.static_body, [(-reach, catalog.GROUND_Y - 4.4), (reach, catalog.GROUND_Y - 4.4),
                                                  (reach, catalog.GROUND_Y), (-reach, catalog.GROUND_Y)])
        ground.friction = math.sqrt(catalog.GROUND_FRICTION)
        ground.elasticity = 1.0
        space.add(ground)
        for side in (-1.0, 1.0):   # the out-of-world test runs only on what touches these
            x0, x1 = side * level.half_width, side * (level.half_width + 1000.0)
            edge = pymunk.Poly(space.static_body, [(x0, catalog.GROUND_Y - 100.0), (x1, catalog.GROUND_Y - 100.0),
                                                    (x1, 1000.0), (x0, 1000.0)])
            edge.sensor = True
            edge.collision_type = EDGE
            space.add(edge)
        return space

    def _add_platform(self, i: int, o: LevelObject) -> None:
        w, h = catalog.object_extent("platform", o.type, o.scale_x, o.scale_y)
        verts = _box_world(o.x, o.y, math.radians(o.rotation), w, h)
        shape = pymunk.Poly(self.space.static_body, verts)
        shape.friction = math.sqrt(catalog.GROUND_FRICTION)
        shape.elasticity = 1.0
        self.space.add(shape)
        self.platforms.append(Drawable("platform", f"platform{i}", "Platform", "", o.x, o.y, o.rotation, 1.0,
                                       polygon=verts))

    def _add_object(self, tid: str, o: LevelObject) -> None:
        body = pymunk.Body()
        body.position = (o.x, o.y)
        body.angle = math.radians(o.rotation)
        if o.kind == "block":
            bt = catalog.BLOCK_TYPES[o.type]
            mat = catalog.MATERIALS[o.material]
            if bt.shape == "circle":
                shape = pymunk.Circle(body, bt.w / 2)
            elif bt.shape == "triangle":
                shape = pymunk.Poly(body, catalog.triangle_vertices(bt.w, bt.h))
            else:
                # through the convex hull, as pymunk rebuilds a pickled Poly: same vertex order after a restore
                shape = pymunk.Poly(body, _box_world(0.0, 0.0, 0.0, bt.w, bt.h))
            shape.density = mat.density
            shape.friction = math.sqrt(mat.friction)
            shape.elasticity = mat.bounciness
            hp, defence, is_round = bt.hp_for(o.material), mat.defence, bt.shape == "circle"
        elif o.kind == "pig":
            pt = catalog.PIG_TYPES[o.type]
            shape = pymunk.Circle(body, pt.radius)
            shape.density = pt.density
            shape.friction = math.sqrt(pt.friction)
            shape.elasticity = pt.bounciness
            hp, defence, is_round = pt.hp, pt.defence, True
        else:
            shape = pymunk.Poly(body, _box_world(0.0, 0.0, 0.0, catalog.TNT_SIZE, catalog.TNT_SIZE))
            shape.density = catalog.TNT_MASS / catalog.TNT_SIZE ** 2
            shape.friction = math.sqrt(catalog.MATERIALS["wood"].friction)
            shape.elasticity = 0.0
            hp, defence, is_round = catalog.TNT_HP, catalog.TNT_DEFENCE, False
        thing = Thing(tid, o.kind, o.type, o.material, hp, hp, defence, is_round, body, shape)
        self._register(thing)

    def _add_bird(self, tid: str, type_: str, pos, vel, kind: str = "bird") -> Thing:
        if kind == "egg":
            radius, density, bounce = catalog.EGG_RADIUS, 4.0, 0.0
        else:
            bt = catalog.BIRD_TYPES[type_]
            radius, density, bounce = bt.radius, bt.density, bt.bounciness
        body = pymunk.Body()
        body.position = pos
        body.velocity = vel
        shape = pymunk.Circle(body, radius)
        shape.density = density
        shape.friction = math.sqrt(catalog.BIRD_FRICTION)
        shape.elasticity = bounce
        shape.filter = BIRD_FILTER      # a split bird's parts and an egg do not collide with each other
        thing = Thing(tid, kind, type_, "", 1.0, 1.0, 0.0, True, body, shape)
        self._register(thing)
        return thing

    def _register(self, thing: Thing) -> None:
        thing.shape.thing = thing
        self.space.add(thing.body, thing.shape)
        self.things[thing.id] = thing
        if thing.round:
            brake = pymunk.SimpleMotor(thing.body, self.space.static_body, 0.0)
            brake.max_force = ROLLING_RESISTANCE * thing.body.mass * catalog.G * thing.shape.radius
            thing.brake = brake
            self.space.add(brake)

    # --- contacts and damage -------------------------------------------------------------------

    def _on_edge(self, arbiter, space, data) -> None:
        for shape in arbiter.shapes:
            t = getattr(shape, "thing", None)
            if t is not None:
                self.near_edge[t.id] = t

    def _off_edge(self, arbiter, space, data) -> None:
        for shape in arbiter.shapes:
            t = getattr(shape, "thing", None)
            if t is not None:
                self.near_edge.pop(t.id, None)

    def _on_begin(self, arbiter, space, data) -> None:
        sa, sb = arbiter.shapes
        if sa.sensor or sb.sensor:
            return
        ta, tb = getattr(sa, "thing", None), getattr(sb, "thing", None)
        va, vb = sa.body.velocity, sb.body.velocity
        rel = va - vb
        speed = rel.length
        for t in (ta, tb):
            if t is not None and t.kind in ("bird", "egg") and not t.hit:
                t.hit = True
                if t.kind == "egg" or (t.type == "BirdBlack" and not t.power_used):
                    t.power_used = True
                    self._kill(t, scores=False)
                    self.pending_blasts.append((tuple(t.body.position),
                                                catalog.EGG_BLAST if t.kind == "egg" else catalog.BLACK_BLAST))
        if self.immortal or speed < MIN_IMPACT_SPEED:
            return
        u = rel / speed
        a_push, b_push = va.dot(u), -vb.dot(u)
        attacker, attacker_body = (ta, sa.body) if a_push >= b_push else (tb, sb.body)
        if attacker_body.body_type != pymunk.Body.DYNAMIC:
            return
        momentum = speed * attacker_body.mass
        for victim in (ta, tb):
            if victim is None or victim is attacker or victim.kind in ("bird", "egg") or not victim.alive:
                continue
            if attacker is not None and attacker.kind == "bird":
                mult = catalog.BIRD_TYPES[attacker.type].multiplier(victim.material) if victim.kind == "block" else 1.0
                damage = momentum * catalog.DAMAGE_SCALE * mult - victim.defence
                self._damage(victim, damage, by_bird=True)
            else:
                damage = momentum * catalog.DAMAGE_SCALE * catalog.OBJECT_HIT_FACTOR - victim.defence
                self._damage(victim, damage, by_bird=False)
        if attacker is not None and attacker.kind not in ("bird", "egg") and attacker.alive:
            # the attacker feels the same hit (a falling block breaks on the ground)
            damage = momentum * catalog.DAMAGE_SCALE * catalog.OBJECT_HIT_FACTOR - attacker.defence
            self._damage(attacker, damage, by_bird=False)

    def _damage(self, t: Thing, damage: float, by_bird: bool) -> None:
        if damage <= 0 or not t.alive:
            return
        t.hp -= damage
        if t.hp <= 0:
            self._kill(t)
        elif by_bird and self.phase == "flying":
            points = 10 * round(damage)
            if points > catalog.MIN_DAMAGE_POINTS:
                self.score += points

    def _kill(self, t: Thing, scores: bool = True) -> None:
        """Mark dead now; the body leaves the space after the step (Chipmunk forbids removal inside it)."""
        if not t.alive:
            return
        t.alive = False
        t.hp = 0.0
        self.dead.append(t)
        if t.kind == "tnt":
            self.pending_blasts.append((tuple(t.body.position), catalog.TNT_BLAST))
        if not scores or self.phase in ("won", "lost"):
            return
        if t.kind == "pig":
            self.score += catalog.PIG_POINTS
            self.pigs_killed += 1
        elif t.kind == "block":
            self.score += catalog.BLOCK_POINTS
            self.blocks_destroyed += 1

    def _blast(self, centre, blast: catalog.Blast) -> None:
        cx, cy = centre
        for t in list(self.things.values()):
            if not t.alive or t.kind in ("bird", "egg"):
                continue
            dx, dy = t.body.position.x - cx, t.body.position.y - cy
            d = math.hypot(dx, dy)
            falloff = max(1.0 - d / blast.radius, 0.0)
            if falloff <= 0:
                continue
            if d > 1e-9:
                t.body.apply_impulse_at_world_point((blast.power * falloff * dx / d, blast.power * falloff * dy / d),
                                                    t.body.position)
            if not self.immortal:
                self._damage(t, blast.damage * falloff, by_bird=False)

    # --- stepping ------------------------------------------------------------------------------

    def step_once(self) -> ShotOutcome | None:
        self.space.step(catalog.DT)
        self.steps += 1
        self.time = round(self.time + catalog.DT, 10)
        self._flush()
        if self.shot is None:
            return None
        self._follow_birds()
        if self.steps % CHECK_EVERY == 0:
            self._remove_out_of_world()
            return self._maybe_resolve()
        return None

    def _flush(self) -> None:
        """Apply what the contact callbacks queued: blasts (which may queue more) and removals."""
        while self.pending_blasts:
            centre, blast = self.pending_blasts.pop(0)
            self._blast(centre, blast)
        if not self.dead:
            return
        for t in self.dead:
            self.space.remove(t.body, t.shape, *([t.brake] if t.brake is not None else []))
            del self.things[t.id]
        self.dead = []

    def _follow_birds(self) -> None:
        shot = self.shot
        if shot.tap_at is not None and self.time - shot.start_time >= shot.tap_at - 1e-9:
            shot.tap_at = None
            self.tap()
        lead = self.things.get(shot.birds[0]) if shot.birds else None
        if lead is not None and lead.alive and len(self.trajectory) < TRAJECTORY_MAX_POINTS:
            self.trajectory.append((lead.body.position.x, lead.body.position.y))
        for tid in shot.birds:
            t = self.things.get(tid)
            if t is None or not t.alive:
                continue
            if t.body.velocity.length < BIRD_REST_SPEED or t.body.is_sleeping:
                t.rest_steps += 1
                if t.rest_steps >= BIRD_REST_STEPS:
                    self._kill(t, scores=False)
            else:
                t.rest_steps = 0

    def _remove_out_of_world(self) -> None:
        """Destroy what has its centre beyond the world's edge (of the things touching an edge sensor)."""
        for t in list(self.near_edge.values()):
            if t.alive and abs(t.body.position.x) > self.half_width:
                self._kill(t, scores=t.kind not in ("bird", "egg"))
        self._flush()

    def asleep(self) -> bool:
        return all(t.body.is_sleeping for t in self.things.values())

    def settled(self) -> bool:
        for t in self.things.values():
            if t.alive and not t.body.is_sleeping:
                b = t.body
                if b.velocity.length > SETTLE_SPEED or abs(b.angular_velocity) > SETTLE_SPIN:
                    return False
        return True

    def _maybe_resolve(self) -> ShotOutcome | None:
        shot = self.shot
        flying = [tid for tid in shot.birds if tid in self.things]
        elapsed = self.time - shot.start_time
        if elapsed < SHOT_TIME_CAP - 1e-9 and (flying or self.pending_blasts or not self.settled()):
            return None
        for tid in flying:
            self._kill(self.things[tid], scores=False)
        self._flush()
        return self._resolve()

    def _resolve(self) -> ShotOutcome:
        shot = self.shot
        self.shot = None
        pigs_left = sum(1 for t in self.things.values() if t.kind == "pig")
        won = pigs_left == 0
        lost = not won and not self.queue
        if won:
            self.score += catalog.UNUSED_BIRD_POINTS * len(self.queue)
        self.phase = "won" if won else "lost" if lost else "aiming"
        return ShotOutcome(score_gained=self.score - shot.start_score,
                           pigs_killed=self.pigs_killed - shot.start_pigs,
                           blocks_destroyed=self.blocks_destroyed - shot.start_blocks,
                           won=won, lost=lost, sim_seconds=round(self.time - shot.start_time, 10),
                           attempt=self.attempt, bird=shot.bird, score=self.score, birds_left=len(self.queue))

    # --- actions -------------------------------------------------------------------------------

    def fire(self, angle_deg: float, power: float, tap_at: float | None = None) -> None:
        check_launch(angle_deg, power)
        if self.phase != "aiming":
            raise LaunchError(f"cannot launch while the game is {self.phase}")
        bird_type = self.queue.pop(0)
        tid = f"bird{self.fired}"
        self.fired += 1
        self.attempt += 1
        pos, vel = launch_state(self.anchor, angle_deg, power)
        self._add_bird(tid, bird_type, pos, vel)
        self.phase = "flying"
        self.trajectory = [pos]
        self.shot = _Shot(self.time, self.score, self.pigs_killed, self.blocks_destroyed, bird_type, [tid], tap_at)

    def tap(self) -> bool:
        """Use the flying bird's power; False if there is none to use now."""
        if self.shot is None or not self.shot.birds:
            return False
        t = self.things.get(self.shot.birds[0])
        if t is None or not t.alive or t.power_used or t.kind != "bird":
            return False
        if t.type != "BirdBlack" and t.hit:
            return False
        if t.type == "BirdRed":
            return False
        t.power_used = True
        v = t.body.velocity
        if t.type == "BirdBlue":
            base = math.atan2(v.y, v.x)
            for k, deg in enumerate(d for d in catalog.BLUE_SPLIT_DEGREES if d != 0.0):
                a = base + math.radians(deg)
                clone = self._add_bird(f"{t.id}{'bc'[k]}", t.type, tuple(t.body.position),
                                       (v.length * math.cos(a), v.length * math.sin(a)))
                clone.power_used = True
                self.shot.birds.append(clone.id)
        elif t.type == "BirdYellow":
            if v.length > 1e-9:
                t.body.apply_impulse_at_local_point(v / v.length * catalog.YELLOW_IMPULSE)
        elif t.type == "BirdBlack":
            self._kill(t, scores=False)
            self.pending_blasts.append((tuple(t.body.position), catalog.BLACK_BLAST))
            self._flush()
        elif t.type == "BirdWhite":
            p = t.body.position
            egg = self._add_bird(f"{t.id}egg", t.type, (p.x, p.y - 0.4), (v.x, v.y), kind="egg")
            egg.body.apply_impulse_at_local_point((0.0, -catalog.WHITE_EGG_IMPULSE * egg.body.mass))
            t.body.apply_impulse_at_local_point((0.0, catalog.WHITE_SELF_IMPULSE * t.body.mass))
            self.shot.birds.append(egg.id)
        return True


def check_launch(angle_deg: float, power: float) -> None:
    """Refuse angles outside (-90, 90] and powers outside [0, 1], naming the value."""
    if not isinstance(angle_deg, numbers.Real) or not math.isfinite(angle_deg) or not -90.0 < angle_deg <= 90.0:
        raise LaunchError(f"angle {angle_deg!r} is outside (-90, 90] degrees")
    if not isinstance(power, numbers.Real) or not math.isfinite(power) or not 0.0 <= power <= 1.0:
        raise LaunchError(f"power {power!r} is outside [0, 1]")


def launch_state(anchor, angle_deg: float, power: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Release point and velocity of a launch: pulled back `power` x the drag radius from the anchor,
    flying at 10 units/s x power along the angle."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    pull = power * catalog.DRAG_RADIUS
    speed = catalog.MAX_LAUNCH_SPEED * power
    return (anchor[0] - pull * c, anchor[1] - pull * s), (speed * c, speed * s)


def queue_position(sling, slot: int, radius: float) -> tuple[float, float]:
    """Where the `slot`-th waiting bird sits on the ground behind the slingshot (slot 1 is next)."""
    return sling[0] - 0.1 - QUEUE_SPACING * slot, catalog.GROUND_Y + radius


def _box_world(x, y, angle, w, h) -> list[tuple[float, float]]:
    c, s = math.cos(angle), math.sin(angle)
    return [(x + px * c - py * s, y + px * s + py * c)
            for px, py in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))]


def _pickle_world(w: _World) -> bytes:
    sleeping = [tid for tid, t in w.things.items() if t.body.is_sleeping]
    return pickle.dumps((w, sleeping), protocol=pickle.HIGHEST_PROTOCOL)


def _unpickle_world(data: bytes) -> _World:
    w, sleeping = pickle.loads(data)
    for tid in sleeping:    # pymunk pickles is_sleeping but does not act on it
        w.things[tid].body.sleep()
    return w


def _advance(w: _World, steps: int) -> None:
    """Step a replayed world up to step count `steps`; a checkpoint is taken at every resolution, so a
    replay that resolves a shot is not of this game's history."""
    while w.steps < steps:
        if w.step_once() is not None:
            raise ValueError(f"snapshot does not replay: a shot resolved at step {w.steps} of {steps}")


class Game:
    """One level being played. Headless: `launch()` runs a shot to rest; real time: `fire()`, `step()`."""

    def __init__(self, level: Level, seed: int = 0):
        self.level = level
        self.seed = seed
        self._w = _World(level, seed)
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
        w._remove_out_of_world()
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

    def _live(self) -> _World:
        """The world to advance or snapshot. When a checkpoint is due (the level has settled or a shot
        has resolved) the world is first rebuilt from its own pickle, snapshot or not, so that every game
        continues from a rebuilt world. Due, not taken at once: a shot imagined and then undone by
        `restore()` never pays for it."""
        if self._checkpoint is None:
            self._checkpoint = _pickle_world(self._w)
            self._w = _unpickle_world(self._checkpoint)
            self._log = []
        return self._w

    def snapshot(self) -> bytes:
        """The exact game state: the last checkpoint, the actions since and the steps taken. The live world
        goes on as it would have, so taking a snapshot changes nothing."""
        w = self._live()
        return pickle.dumps((self.level.path, self._checkpoint, tuple(self._log), w.steps, w.acc),
                            protocol=pickle.HIGHEST_PROTOCOL)

    def restore(self, snap: bytes) -> None:
        """Return to a snapshot: rebuild its checkpoint and replay the actions and steps since."""
        path, checkpoint, log, steps, acc = pickle.loads(snap)
        if path != self.level.path:
            raise ValueError(f"snapshot is of level {path!r}, this game plays {self.level.path!r}")
        w = _unpickle_world(checkpoint)
        for at, name, args in log:
            _advance(w, at)
            getattr(w, name)(*args)
        _advance(w, steps)
        w.acc = acc
        self._w, self._checkpoint, self._log = w, checkpoint, list(log)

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
