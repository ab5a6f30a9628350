"""Launch: what a launch may be (angle and power, refused with the value named), where and how fast
the bird leaves the slingshot (`launch_state`, which web_tablet.ballistics reproduces), firing the ready
bird, and the birds' special powers on a tap (blue splits, yellow speeds up, black explodes, white
drops an egg). Every function takes the world (web_tablet.world.World) and only adds birds and eggs,
starts the shot and applies the powers' impulses; it must not step the world, score, or decide how a
shot ends (web_tablet.damage), nor know about checkpoints or drawing."""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

from web_tablet import catalog, damage


class LaunchError(ValueError):
    """A launch the game cannot take (bad angle or power, or not the moment for it)."""


@dataclass
class Shot:
    """The shot in flight: what the world was at its launch and which birds (and eggs) are its."""
    start_time: float
    start_score: int
    start_pigs: int
    start_blocks: int
    bird: str
    birds: list[str] = field(default_factory=list)   # ids of this shot's flying birds and eggs
    tap_at: float | None = None


def fire(w, angle_deg: float, power: float, tap_at: float | None = None) -> None:
    """The ready bird leaves the slingshot; `tap_at`: seconds after launch to use its power."""
    check_launch(angle_deg, power)
    if w.phase != "aiming":
        raise LaunchError(f"cannot launch while the game is {w.phase}")
    bird_type = w.queue.pop(0)
    tid = f"bird{w.fired}"
    w.fired += 1
    w.attempt += 1
    pos, vel = launch_state(w.anchor, angle_deg, power)
    w.add_bird(tid, bird_type, pos, vel)
    w.phase = "flying"
    w.trajectory = [pos]
    w.shot = Shot(w.time, w.score, w.pigs_killed, w.blocks_destroyed, bird_type, [tid], tap_at)


def tap(w) -> bool:
    """Use the flying bird's power; False if there is none to use now."""
    if w.shot is None or not w.shot.birds:
        return False
    t = w.things.get(w.shot.birds[0])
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
            clone = w.add_bird(f"{t.id}{'bc'[k]}", t.type, tuple(t.body.position),
                               (v.length * math.cos(a), v.length * math.sin(a)))
            clone.power_used = True
            w.shot.birds.append(clone.id)
    elif t.type == "BirdYellow":
        if v.length > 1e-9:
            t.body.apply_impulse_at_local_point(v / v.length * catalog.YELLOW_IMPULSE)
    elif t.type == "BirdBlack":
        damage.kill(w, t, scores=False)
        w.pending_blasts.append((tuple(t.body.position), catalog.BLACK_BLAST))
        w.flush()
    elif t.type == "BirdWhite":
        p = t.body.position
        egg = w.add_bird(f"{t.id}egg", t.type, (p.x, p.y - 0.4), (v.x, v.y), kind="egg")
        egg.body.apply_impulse_at_local_point((0.0, -catalog.WHITE_EGG_IMPULSE * egg.body.mass))
        t.body.apply_impulse_at_local_point((0.0, catalog.WHITE_SELF_IMPULSE * t.body.mass))
        w.shot.birds.append(egg.id)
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
