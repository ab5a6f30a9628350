"""The game: determinism, snapshots, shots that must hit, scoring, win and loss, stability, specials."""
from __future__ import annotations

import math
from dataclasses import replace

import pytest

from web_tablet import ballistics
from web_tablet.catalog import DT
from web_tablet.game import Game, LaunchError, ShotOutcome
from web_tablet.level import load_level, parse_level
from web_tablet.levels import bundled_level_paths


def bundled(stem: str):
    return load_level(next(p for p in bundled_level_paths() if p.stem == stem))


def level_xml(objects: str, birds=("BirdRed", "BirdRed"), width=2) -> bytes:
    birds_xml = "".join(f'<Bird type="{b}"/>' for b in birds)
    return (f'<Level width="{width}"><Camera x="0" y="0" minWidth="20" maxWidth="25"/><Birds>{birds_xml}</Birds>'
            f'<Slingshot x="-8" y="-2.5"/><GameObjects>{objects}</GameObjects></Level>').encode()


def poses(game: Game):
    return {t.id: (t.body.position.x, t.body.position.y, t.body.angle, t.hp) for t in game.things()}


def test_same_inputs_same_outcome():
    a, b = Game(bundled("02-tower")), Game(bundled("02-tower"))
    assert a.launch(31.0, 0.93) == b.launch(31.0, 0.93)
    assert poses(a) == poses(b)


def test_snapshot_restore_is_exact_and_the_future_depends_on_the_shot():
    g = Game(bundled("04-mixed"))
    g.launch(20.0, 1.0)
    snap = g.snapshot()
    before = (g.score, g.birds_left, g.attempt, g.time, poses(g))
    first = g.launch(35.0, 0.9)
    after_first = poses(g)
    g.restore(snap)
    assert (g.score, g.birds_left, g.attempt, g.time, poses(g)) == before
    assert g.launch(35.0, 0.9) == first and poses(g) == after_first
    g.restore(snap)
    other = g.launch(10.0, 0.6)
    assert (other, poses(g)) != (first, after_first)


def test_snapshot_of_another_level_is_refused():
    a, b = Game(bundled("01-direct")), Game(bundled("02-tower"))
    with pytest.raises(ValueError, match="snapshot is of level"):
        b.restore(a.snapshot())
    assert b.phase == "aiming" and b.things("pig")


# The scoring rules of the AIBIRDS builds (SB-ANU / SB-PhyQ), as the Science Birds notes give them and
# written out here, not read from the code: 5000 per pig killed, 500 per block destroyed, 10 x
# round(damage) for a bird's hit that damages without destroying (when above 10), and 10000 per unused
# bird when the level is won.


def hit_points(things):
    return {t.id: t.hp for t in things}


@pytest.mark.parametrize("birds", [1, 2, 3])
def test_exact_score_of_the_high_arc_onto_the_pig(birds):
    """01-direct with `birds` red birds: the high arc at full pull drops onto the small pig and stops
    short of the two wooden blocks, which keep every hit point (no block destroyed, no damage
    points). So: 5000 for the pig, and 10000 for each of the birds - 1 never fired."""
    g = Game(replace(bundled("01-direct"), birds=["BirdRed"] * birds))
    pig = g.things("pig")[0].body.position
    blocks = hit_points(g.things("block"))
    (_, _), (angle, power) = ballistics.solutions_through(g, (pig.x, pig.y))   # the high arc
    out = g.launch(angle, power)
    assert out.won and not g.things("pig") and hit_points(g.things("block")) == blocks
    assert out.score_gained == g.score == 5000 + 10000 * (birds - 1)


def test_ballistic_shot_at_the_pig_kills_it_and_wins():
    """The low arc kills the pig, then hits the blocks: 5000 + 10000 for the unused bird, and the rest
    are damage points (the blocks are hit without breaking: 10 x a whole number each, above 10)."""
    g = Game(bundled("01-direct"))
    pig = g.things("pig")[0].body.position
    (angle, power), *_ = ballistics.solutions_through(g, (pig.x, pig.y))
    out = g.launch(angle, power)
    assert out.pigs_killed == 1 and out.won and not out.lost and g.phase == "won"
    assert out.blocks_destroyed == 0 and len(g.things("block")) == 2
    damage_points = out.score_gained - 5000 - 10000
    assert damage_points > 10 and damage_points % 10 == 0
    assert out.score_gained == g.score and out.birds_left == 1


def test_a_destroyed_block_scores_500_and_no_bonus():
    """A direct hit destroys a tiny ice block (13 HP) and leaves the pig on its ledge unhurt: 500 for
    the block, no bonus (the level goes on)."""
    g = Game(parse_level(level_xml('<Block type="SquareTiny" material="ice" x="-2" y="-3.395"/>'
                                   '<Platform x="7" y="3" scaleX="2"/><Pig type="BasicSmall" x="7" y="3.555"/>'), "s.xml"))
    block = g.things("block")[0].body.position
    pig = hit_points(g.things("pig"))
    (angle, power), *_ = ballistics.solutions_through(g, (block.x, block.y))
    out = g.launch(angle, power)
    assert not g.things("block") and hit_points(g.things("pig")) == pig
    assert out.score_gained == 500 and not out.won and not out.lost
    assert g.phase == "aiming" and g.birds_left == 1


def test_loss_when_the_birds_are_used_up():
    g = Game(bundled("03-stone"))
    n = g.birds_left
    outs = [g.launch(-45.0, 0.1) for _ in range(n)]        # each bird dropped into the ground
    assert [o.lost for o in outs] == [False] * (n - 1) + [True]
    assert g.phase == "lost" and g.birds_left == 0
    assert outs[-1].score_gained == 0
    with pytest.raises(LaunchError, match="lost"):
        g.launch(30.0, 1.0)


@pytest.mark.parametrize("angle, power", [(-90.0, 0.5), (90.1, 0.5), (float("nan"), 0.5), (30.0, -0.01),
                                          (30.0, 1.0001), (30.0, float("inf")), ("30", 0.5)])
def test_bad_launch_is_refused_and_changes_nothing(angle, power):
    g = Game(bundled("01-direct"))
    before = (g.phase, g.birds_left, g.attempt, g.time, poses(g))
    with pytest.raises(LaunchError):
        g.launch(angle, power)
    assert (g.phase, g.birds_left, g.attempt, g.time, poses(g)) == before


def test_no_second_launch_while_flying():
    g = Game(bundled("01-direct"))
    g.fire(30.0, 1.0)
    assert g.phase == "flying"
    with pytest.raises(LaunchError, match="flying"):
        g.fire(30.0, 1.0)


def test_real_time_stepping_matches_the_headless_shot():
    head = Game(bundled("02-tower"))
    expected = head.launch(28.0, 1.0)
    rt = Game(bundled("02-tower"))
    rt.fire(28.0, 1.0)
    events: list[ShotOutcome] = []
    frames = 0
    while not events:
        events += rt.step(1 / 30)              # the app's frame rate; the remainder carries over
        frames += 1
        assert frames < 30 * 60
    assert events == [expected]
    assert poses(rt) == poses(head)


@pytest.mark.parametrize("stem", [p.stem for p in bundled_level_paths()])
def test_bundled_structures_stay_put_without_a_shot(stem):
    g = Game(bundled(stem))
    start = poses(g)
    g.step(5.0)
    end = poses(g)
    assert end.keys() == start.keys()
    for tid, (x, y, a, hp) in start.items():
        x2, y2, a2, hp2 = end[tid]
        assert math.hypot(x2 - x, y2 - y) < 0.02 and abs(a2 - a) < 0.02 and hp2 == hp, tid
    assert g.settled()


def test_bird_leaving_the_world_ends_the_shot_quickly():
    g = Game(parse_level(level_xml('<Pig type="BasicSmall" x="0" y="-3.265"/>', width=1), "w1.xml"))
    out = g.launch(45.0, 1.0)          # range 21 units > the 17.5-unit world
    assert out.pigs_killed == 0 and out.sim_seconds < 4.0
    assert not [t for t in g.things() if t.kind == "bird"]


def test_flight_trajectory_is_recorded():
    g = Game(bundled("01-direct"))
    g.launch(40.0, 0.8)
    traj = g.trajectory
    assert len(traj) > 20
    assert traj[0] == pytest.approx(ballistics.position_at(g.anchor, 40.0, 0.8, 0.0))
    assert max(y for _, y in traj) > traj[0][1] + 1.0


def test_tnt_explodes_and_damages_its_neighbours():
    g = Game(parse_level(level_xml('<TNT x="2" y="-3.17"/>'
                                   '<Pig type="BasicMedium" x="3.1" y="-3.11"/>'
                                   '<Block type="RectSmall" material="wood" x="4.3" y="-3.39"/>'), "t.xml"))
    tnt = g.things("tnt")[0].body.position
    (angle, power), *_ = ballistics.solutions_through(g, (tnt.x, tnt.y))
    out = g.launch(angle, power)
    assert not g.things("tnt")
    assert out.pigs_killed == 1           # the blast (100 at the centre) kills the medium pig 1.1 away
    block = g.things("block")
    assert not block or block[0].health < 1.0


def test_blue_bird_splits_into_three_on_tap():
    g = Game(bundled("03-stone"))
    g.launch(-45.0, 0.1)
    g.launch(-45.0, 0.1)                  # the third bird is blue
    g.fire(30.0, 1.0)
    g.step(0.3)
    assert g.tap()
    flying = [d for d in g.drawables() if d.kind == "bird" and d.state == "flying"]
    assert len(flying) == 3
    speeds = {round(t.body.velocity.length, 6) for t in g.things("bird")}
    assert len(speeds) == 1               # same speed, different directions
    assert not g.tap()                    # one power per bird


def test_yellow_speeds_up_and_red_has_no_power():
    g = Game(bundled("02-tower"))
    g.fire(30.0, 0.5)
    g.step(0.2)
    assert not g.tap()                    # red
    g.step(30.0)
    g.launch(-45.0, 0.1)
    g.fire(30.0, 0.5)                     # yellow
    g.step(0.2)
    bird = g.things("bird")[0]
    v0 = bird.body.velocity.length
    assert g.tap()
    assert bird.body.velocity.length > v0 + 5.0


def test_black_bird_explodes_on_tap_and_white_drops_an_egg():
    g = Game(bundled("04-mixed"))
    for _ in range(3):
        g.launch(-45.0, 0.1)              # red, yellow, blue
    pig = g.things("pig")[0]
    g.fire(*ballistics.solutions_through(g, (pig.body.position.x, pig.body.position.y + 1.0))[0])
    while g.things("bird")[0].body.position.x < pig.body.position.x - 1.5:
        g.step(DT)
    assert g.tap()
    assert not g.things("bird")           # the black bird is gone in its own blast
    events = g.step(30.0)
    assert events and events[0].pigs_killed >= 1
    g.fire(60.0, 0.8)                     # white
    g.step(0.5)
    assert g.tap()
    assert [d.kind for d in g.drawables() if d.state == "flying"].count("egg") == 1


def test_game_time_starts_at_zero_after_settling_and_advances_in_steps():
    g = Game(bundled("01-direct"))
    assert g.time == 0.0 and g.attempt == 0 and g.phase == "aiming"
    g.step(0.05)
    assert g.time == pytest.approx(2 * DT)
    g.step(0.01)
    assert g.time == pytest.approx(3 * DT)
    with pytest.raises(ValueError):
        g.step(float("nan"))


def test_pig_pushed_out_of_the_world_counts_as_killed():
    xml = (b'<Level width="1"><Camera x="0" y="0" minWidth="15" maxWidth="20"/><Birds><Bird type="BirdRed"/>'
           b'<Bird type="BirdRed"/></Birds><Slingshot x="-6" y="-2.5"/><GameObjects>'
           b'<Pig type="BasicBig" x="8.3" y="-3.005"/></GameObjects></Level>')
    g = Game(parse_level(xml, "edge.xml"))
    pig = g.things("pig")[0].body.position
    out = g.launch(*ballistics.solutions_through(g, (pig.x, pig.y))[0])
    # the big pig survives the hit (80 HP), which scores damage points, then leaves past x = 8.75
    damage_points = out.score_gained - 5000 - 10000      # the pig, the unused second bird (the rules above)
    assert out.pigs_killed == 1 and out.won and damage_points > 10 and damage_points % 10 == 0


def test_same_outcome_in_separate_processes_whatever_the_hash_seed():
    import os
    import subprocess
    import sys
    code = ("from web_tablet.game import Game; from web_tablet.level import load_level;"
            "from web_tablet.levels import bundled_level_paths as b;"
            "g = Game(load_level(b()[3])); o = [g.launch(a, 0.95) for a in (25.0, 40.0)];"
            "print(o, sorted((t.id, t.body.position.x, t.body.position.y) for t in g.things()))")
    outs = []
    for seed in ("1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        outs.append(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                                   check=True).stdout)
    assert outs[0] == outs[1] and "ShotOutcome" in outs[0]


def test_real_levels_at_rest_after_loading_stay_put(sciencebirds_levels):
    at_rest = 0
    for path in sciencebirds_levels:
        g = Game(load_level(path))
        if not g.settled():
            continue                       # a level that keeps moving (a collapsing generated tower)
        at_rest += 1
        start = poses(g)
        g.step(5.0)
        end = poses(g)
        assert end.keys() == start.keys(), path
        moved = [tid for tid, (x, y, a, hp) in start.items()
                 if math.hypot(end[tid][0] - x, end[tid][1] - y) > 0.05 or abs(end[tid][2] - a) > 0.05]
        assert len(moved) <= max(1, len(start) // 20), (path, moved)
        assert g.score == 0, path
    assert at_rest >= 18                   # all but the unstable ones


def test_real_levels_start_asleep_and_keep_their_pigs_without_a_shot(sciencebirds_levels):
    """Loading settles a level until every body sleeps: a structure left creeping (slow, not asleep)
    crushed its own pigs once immortality ended, and kept the solver busy through every shot."""
    for path in sciencebirds_levels:
        g = Game(load_level(path))
        assert all(t.body.is_sleeping for t in g.things()), path
        pigs = g.pigs_left
        g.step(10.0)
        assert (g.pigs_left, g.score) == (pigs, 0), path
