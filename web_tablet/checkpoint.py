"""Checkpoints and determinism. Same level, same calls: same outcome, on the same machine, snapshots or not. A pickled pymunk world is
not the world it was pickled from: sleeping bodies lose their contact memory and sleep each on its own,
shapes get new hash ids (which order the spatial index and so the solver), constraints lose their
warm-start impulses, polygons come back with the convex hull's vertex order. So the game continues from
a world rebuilt from its own pickle at fixed points, whether or not anyone takes a snapshot: once the
level has settled and after each shot resolves (before the world is next advanced or snapshotted). A
snapshot is the last such checkpoint plus the actions and steps since; `restore()` rebuilds the
checkpoint and replays them, and `snapshot()` leaves the live world's future as it was. This module owns
how a world is pickled and rebuilt and what a snapshot holds; it must not step the world except to
replay a snapshot's steps, and decides nothing about physics, damage or launches.
"""
from __future__ import annotations

import pickle


def pickle_world(w) -> bytes:
    """The world (web_tablet.world.World) as bytes, with which bodies sleep."""
    sleeping = [tid for tid, t in w.things.items() if t.body.is_sleeping]
    return pickle.dumps((w, sleeping), protocol=pickle.HIGHEST_PROTOCOL)


def unpickle_world(data: bytes):
    w, sleeping = pickle.loads(data)
    for tid in sleeping:    # pymunk pickles is_sleeping but does not act on it
        w.things[tid].body.sleep()
    return w


def rebuilt(w) -> tuple[bytes, object]:
    """A checkpoint of `w` and the world rebuilt from it, which the game continues with."""
    checkpoint = pickle_world(w)
    return checkpoint, unpickle_world(checkpoint)


def snapshot(level_path, checkpoint: bytes, log, w) -> bytes:
    """The last checkpoint, the actions since (step, name, args) and the steps taken."""
    return pickle.dumps((level_path, checkpoint, tuple(log), w.steps, w.acc), protocol=pickle.HIGHEST_PROTOCOL)


def restore(snap: bytes, level_path):
    """Rebuild a snapshot's checkpoint and replay its actions and steps: (world, checkpoint, log)."""
    path, checkpoint, log, steps, acc = pickle.loads(snap)
    if path != level_path:
        raise ValueError(f"snapshot is of level {path!r}, this game plays {level_path!r}")
    w = unpickle_world(checkpoint)
    for at, name, args in log:
        advance(w, at)
        getattr(w, name)(*args)
    advance(w, steps)
    w.acc = acc
    return w, checkpoint, list(log)


def advance(w: _World, steps: int) -> None:
    """Step a replayed world up to step count `steps`; a checkpoint is taken at every resolution, so a
    replay that resolves a shot is not of this game's history."""
    while w.steps < steps:
        if w.step_once() is not None:
            raise ValueError(f"snapshot does not replay: a shot resolved at step {w.steps} of {steps}")
