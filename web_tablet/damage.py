"""Damage and scoring: what a contact or a blast does to the objects it reaches (damage from the
attacker's momentum and the victim's material and defence, SB-PhyQ), who dies and what it scores (per
pig, per block, a bird's damaging hit, the unused birds on a win, frozen once the level is decided), and
the outcome of a resolved shot. Every function takes the world (web_tablet.world.World) and changes only
its objects' health, the score and its counters, and the queues of blasts and dead bodies it flushes
after the step; it must not step the space, add or remove bodies itself (Chipmunk forbids removal inside
a step), or know about launches, checkpoints or drawing."""
from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from web_tablet import catalog

MIN_IMPACT_SPEED = 0.2       # hits slower than this cannot damage anything
STILL = pymunk.Vec2d(0.0, 0.0)   # the velocity of a static body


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


def on_begin(w, arbiter, space, data) -> None:
    """A contact begins (the world's collision handler): a bird's first hit, then the damage of the hit."""
    sa, sb = arbiter.shapes
    ta, tb = getattr(sa, "thing", None), getattr(sb, "thing", None)
    # A shape without a thing is the ground, a platform or an edge sensor: static, at rest, and the
    # only kind that can be a sensor. Every pymunk property read is a call into C, so they are read
    # only where they can differ (this runs for every contact that begins).
    if (ta is None and sa.sensor) or (tb is None and sb.sensor):
        return
    va = STILL if ta is None else ta.body.velocity
    vb = STILL if tb is None else tb.body.velocity
    rel = va - vb
    speed = rel.length
    for t in (ta, tb):
        if t is not None and t.kind in ("bird", "egg") and not t.hit:
            t.hit = True
            if t.kind == "egg" or (t.type == "BirdBlack" and not t.power_used):
                t.power_used = True
                kill(w, t, scores=False)
                w.pending_blasts.append((tuple(t.body.position),
                                         catalog.EGG_BLAST if t.kind == "egg" else catalog.BLACK_BLAST))
    if w.immortal or speed < MIN_IMPACT_SPEED:
        return
    u = rel / speed
    a_push, b_push = va.dot(u), -vb.dot(u)
    attacker = ta if a_push >= b_push else tb
    if attacker is None:   # the static side pushes: no hit
        return
    momentum = speed * attacker.body.mass
    for victim in (ta, tb):
        if victim is None or victim is attacker or victim.kind in ("bird", "egg") or not victim.alive:
            continue
        if attacker is not None and attacker.kind == "bird":
            mult = catalog.BIRD_TYPES[attacker.type].multiplier(victim.material) if victim.kind == "block" else 1.0
            damage = momentum * catalog.DAMAGE_SCALE * mult - victim.defence
            hurt(w, victim, damage, by_bird=True)
        else:
            damage = momentum * catalog.DAMAGE_SCALE * catalog.OBJECT_HIT_FACTOR - victim.defence
            hurt(w, victim, damage, by_bird=False)
    if attacker is not None and attacker.kind not in ("bird", "egg") and attacker.alive:
        # the attacker feels the same hit (a falling block breaks on the ground)
        damage = momentum * catalog.DAMAGE_SCALE * catalog.OBJECT_HIT_FACTOR - attacker.defence
        hurt(w, attacker, damage, by_bird=False)


def hurt(w, t, damage: float, by_bird: bool) -> None:
    """`t` takes `damage`: it dies at no hit points left; a bird's hit that does not kill scores."""
    if damage <= 0 or not t.alive:
        return
    t.hp -= damage
    if t.hp <= 0:
        kill(w, t)
    elif by_bird and w.phase == "flying":
        points = 10 * round(damage)
        if points > catalog.MIN_DAMAGE_POINTS:
            w.score += points


def kill(w, t, scores: bool = True) -> None:
    """Mark dead now; the body leaves the space after the step (Chipmunk forbids removal inside it)."""
    if not t.alive:
        return
    t.alive = False
    t.hp = 0.0
    w.dead.append(t)
    if t.kind == "tnt":
        w.pending_blasts.append((tuple(t.body.position), catalog.TNT_BLAST))
    if not scores or w.phase in ("won", "lost"):
        return
    if t.kind == "pig":
        w.score += catalog.PIG_POINTS
        w.pigs_killed += 1
    elif t.kind == "block":
        w.score += catalog.BLOCK_POINTS
        w.blocks_destroyed += 1


def explode(w, centre, blast: catalog.Blast) -> None:
    """A blast pushes and damages what lies within its radius, falling off linearly (SB-PhyQ)."""
    cx, cy = centre
    for t in list(w.things.values()):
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
        if not w.immortal:
            hurt(w, t, blast.damage * falloff, by_bird=False)


def resolve(w) -> ShotOutcome:
    """The shot is over: the level is won, lost or goes on; its outcome."""
    shot = w.shot
    w.shot = None
    pigs_left = sum(1 for t in w.things.values() if t.kind == "pig")
    won = pigs_left == 0
    lost = not won and not w.queue
    if won:
        w.score += catalog.UNUSED_BIRD_POINTS * len(w.queue)
    w.phase = "won" if won else "lost" if lost else "aiming"
    return ShotOutcome(score_gained=w.score - shot.start_score,
                       pigs_killed=w.pigs_killed - shot.start_pigs,
                       blocks_destroyed=w.blocks_destroyed - shot.start_blocks,
                       won=won, lost=lost, sim_seconds=round(w.time - shot.start_time, 10),
                       attempt=w.attempt, bird=shot.bird, score=w.score, birds_left=len(w.queue))
