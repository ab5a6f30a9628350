"""The world and what it is made of: the pymunk space (gravity, solver, sleeping, the ground and the
edge sensors beyond the level), the level's platforms, blocks, pigs and TNT built from the catalog's
shapes and materials (friction as sqrt for Box2D's mix, rolling resistance for round bodies), the birds
added to it, and the fixed-step stepping that follows a shot to its end (birds at rest, objects out of
the world, the world settled or the time cap). `World` holds all of the game's mutable state, so a
checkpoint is one pickle of it. It must not decide damage or score (web_tablet.damage), what a launch
or a bird's power does (web_tablet.launch), or when the world is rebuilt (web_tablet.checkpoint)."""
from __future__ import annotations

import math
import random
from dataclasses import dataclass

import pymunk

from web_tablet import catalog, damage, launch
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
TRAJECTORY_MAX_POINTS = 2000
EDGE = 7                     # collision type of the sensors beyond the world's left and right edges
BIRD_FILTER = pymunk.ShapeFilter(group=1)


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


class Space(pymunk.Space):
    """A pymunk space that pickles its contact cache in shape order. pymunk lists the cached arbiters in
    hash-set order, which follows memory addresses; sorted, a checkpoint does not depend on them."""

    def __getstate__(self):
        d = super().__getstate__()
        order = {id(s): i for i, s in enumerate(self.shapes)}
        d["special"] = [(k, sorted(v, key=lambda a: (order[id(a["a"])], order[id(a["b"])])) if k == "arbiters" else v)
                        for k, v in d["special"]]
        return d


class World:
    """All mutable game state; pickled whole for checkpoints (the collision handlers are bound methods,
    so a rebuilt world's space calls its own world)."""

    on_begin = damage.on_begin      # the contact handler: damage and scoring (web_tablet.damage)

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
        self.shot: launch.Shot | None = None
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
        self.space.on_collision(None, None, begin=self.on_begin)
        self.space.on_collision(EDGE, None, begin=self._on_edge, separate=self._off_edge)

    # --- building ------------------------------------------------------------------------------

    def _make_space(self, level: Level) -> pymunk.Space:
        space = Space()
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
        verts = box_vertices(o.x, o.y, math.radians(o.rotation), w, h)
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
                shape = pymunk.Poly(body, box_vertices(0.0, 0.0, 0.0, bt.w, bt.h))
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
            shape = pymunk.Poly(body, box_vertices(0.0, 0.0, 0.0, catalog.TNT_SIZE, catalog.TNT_SIZE))
            shape.density = catalog.TNT_MASS / catalog.TNT_SIZE ** 2
            shape.friction = math.sqrt(catalog.MATERIALS["wood"].friction)
            shape.elasticity = 0.0
            hp, defence, is_round = catalog.TNT_HP, catalog.TNT_DEFENCE, False
        thing = Thing(tid, o.kind, o.type, o.material, hp, hp, defence, is_round, body, shape)
        self._register(thing)

    def add_bird(self, tid: str, type_: str, pos, vel, kind: str = "bird") -> Thing:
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

    # --- stepping ------------------------------------------------------------------------------

    def step_once(self) -> damage.ShotOutcome | None:
        self.space.step(catalog.DT)
        self.steps += 1
        self.time = round(self.time + catalog.DT, 10)
        self.flush()
        if self.shot is None:
            return None
        self._follow_birds()
        if self.steps % CHECK_EVERY == 0:
            self.remove_out_of_world()
            return self._maybe_resolve()
        return None

    def flush(self) -> None:
        """Apply what the contact callbacks queued: blasts (which may queue more) and removals."""
        while self.pending_blasts:
            centre, blast = self.pending_blasts.pop(0)
            damage.explode(self, centre, blast)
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
            p = lead.body.position
            self.trajectory.append((p.x, p.y))
        for tid in shot.birds:
            t = self.things.get(tid)
            if t is None or not t.alive:
                continue
            if t.body.velocity.length < BIRD_REST_SPEED or t.body.is_sleeping:
                t.rest_steps += 1
                if t.rest_steps >= BIRD_REST_STEPS:
                    damage.kill(self, t, scores=False)
            else:
                t.rest_steps = 0

    def remove_out_of_world(self) -> None:
        """Destroy what has its centre beyond the world's edge (of the things touching an edge sensor)."""
        for t in list(self.near_edge.values()):
            if t.alive and abs(t.body.position.x) > self.half_width:
                damage.kill(self, t, scores=t.kind not in ("bird", "egg"))
        self.flush()

    def asleep(self) -> bool:
        return all(t.body.is_sleeping for t in self.things.values())

    def settled(self) -> bool:
        for t in self.things.values():
            if t.alive and not t.body.is_sleeping:
                b = t.body
                if b.velocity.length > SETTLE_SPEED or abs(b.angular_velocity) > SETTLE_SPIN:
                    return False
        return True

    def _maybe_resolve(self) -> damage.ShotOutcome | None:
        shot = self.shot
        flying = [tid for tid in shot.birds if tid in self.things]
        elapsed = self.time - shot.start_time
        if elapsed < SHOT_TIME_CAP - 1e-9 and (flying or self.pending_blasts or not self.settled()):
            return None
        for tid in flying:
            damage.kill(self, self.things[tid], scores=False)
        self.flush()
        return damage.resolve(self)

    # --- actions (web_tablet.launch); the checkpoints replay them by these names -----------------

    def fire(self, angle_deg: float, power: float, tap_at: float | None = None) -> None:
        launch.fire(self, angle_deg, power, tap_at)

    def tap(self) -> bool:
        return launch.tap(self)


def box_vertices(x, y, angle, w, h) -> list[tuple[float, float]]:
    c, s = math.cos(angle), math.sin(angle)
    return [(x + px * c - py * s, y + px * s + py * c)
            for px, py in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))]
