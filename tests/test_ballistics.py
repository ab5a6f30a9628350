"""Ballistics: the predicted flight is the simulated one, and the solutions pass through the target."""
from __future__ import annotations

import pytest

from web_tablet import ballistics
from web_tablet.catalog import DT
from web_tablet.game import Game, LaunchError
from web_tablet.level import parse_level

EMPTY = (b'<Level width="2"><Camera x="0" y="0" minWidth="20" maxWidth="25"/><Birds><Bird type="BirdRed"/>'
         b'</Birds><Slingshot x="-8" y="-2.5"/><GameObjects/></Level>')


def test_predicted_flight_is_the_simulated_flight():
    level = parse_level(EMPTY, "empty.xml")
    for angle, power in ((50.0, 1.0), (20.0, 0.6), (75.0, 0.85)):
        g = Game(level)
        g.fire(angle, power)
        for k in range(1, 60):
            g.step(DT)
            bird = g.things("bird")[0].body.position
            assert (bird.x, bird.y) == pytest.approx(ballistics.position_at(g.anchor, angle, power, k * DT),
                                                     abs=1e-9)


def test_solutions_pass_through_the_target_low_arc_first():
    level = parse_level(EMPTY, "empty.xml")
    for target in ((2.0, -3.0), (5.0, 2.0), (-3.0, 0.0)):
        sols = ballistics.solutions_through(level, target)
        assert len(sols) == 2 and sols[0][0] < sols[1][0]
        for angle, power in sols:
            assert power == 1.0
            pts = ballistics.trajectory(level, angle, power, seconds=8.0)
            # the step points straddle the target; the flight between them passes within a hair
            closest = min(((x - target[0]) ** 2 + (y - target[1]) ** 2) ** 0.5 for x, y in pts)
            assert closest < 0.11
            assert ballistics._miss(level.slingshot.anchor, angle, power, target) == pytest.approx(0, abs=1e-9)


def test_reduced_power_and_out_of_reach():
    level = parse_level(EMPTY, "empty.xml")
    assert ballistics.solutions_through(level, (40.0, -3.0)) == []        # range is about 21 units
    sols = ballistics.solutions_through(level, (-4.0, -2.0), power=0.5)
    assert sols and all(p == 0.5 for _, p in sols)
    with pytest.raises(LaunchError):
        ballistics.solutions_through(level, (0.0, 0.0), power=1.5)
    with pytest.raises(ValueError):
        ballistics.solutions_through(level, (float("nan"), 0.0))
    with pytest.raises(TypeError):
        ballistics.solutions_through("level.xml", (0.0, 0.0))


def test_full_power_45_degree_range_is_the_published_21_2_units():
    # sciencebirds notes: at 10 units/s and g = 9.81 x 0.48 the flat-ground range is 21.2 units
    level = parse_level(EMPTY, "empty.xml")
    x0, y0 = ballistics.position_at(level.slingshot.anchor, 45.0, 1.0, 0.0)
    sols = ballistics.solutions_through(level, (x0 + 21.2, y0))
    assert len(sols) == 2 and all(abs(a - 45.0) < 5.0 for a, _ in sols)   # both arcs near 45
    assert ballistics.solutions_through(level, (x0 + 21.4, y0)) == []


WALL = (b'<Level width="2"><Camera x="0" y="0" minWidth="20" maxWidth="25"/><Birds><Bird type="BirdRed"/>'
        b'</Birds><Slingshot x="-8" y="-2.5"/><GameObjects>'
        b'<Block type="RectFat" material="stone" x="0" y="-3.075" rotation="90"/>'
        b'<Pig type="BasicSmall" material="" x="4" y="-3.265" rotation="0"/></GameObjects></Level>')


def test_first_contact_is_where_the_flight_first_touches_the_world():
    """The aim of a launch: on its free flight, the first step whose bird touches something (the step
    before touches nothing); a flat shot meets the wall, a lob clears it and comes down beyond."""
    from web_tablet.catalog import BIRD_TYPES

    g = Game(parse_level(WALL, "wall.xml"))
    r = BIRD_TYPES["BirdRed"].radius
    for angle, power, expect in ((5.0, 1.0, "wall"), (55.0, 1.0, "beyond")):
        aim = ballistics.first_contact(g, angle, power)
        flight = ballistics.trajectory(g, angle, power)
        i = flight.index(aim)
        assert g.touches(aim, r) and not any(g.touches(p, r) for p in flight[1:i])
        assert (abs(aim[0]) < 0.6) if expect == "wall" else (aim[0] > 0.6)


def test_a_solution_is_launched_through_its_aim():
    """The launch of a solution with an aim passes through it at the solution's power, on the arc
    nearest the solution's angle; its own aim gives back the launch; without a game or an aim the
    solution's angle and power are used as they are."""
    g = Game(parse_level(WALL, "wall.xml"))
    for angle, power in ((8.0, 1.0), (60.0, 0.9)):
        aim = ballistics.first_contact(g, angle, power)
        got = ballistics.solution_launch({"angle": angle, "power": power, "aim": [aim]}, g)
        assert got == pytest.approx((angle, power), abs=1e-6)
        moved = (aim[0] + 0.5, aim[1])
        a, p = ballistics.solution_launch({"angle": angle, "power": power, "aim": [moved]}, g)
        assert p == power and abs(ballistics._miss(g.anchor, a, p, moved)) < 1e-6 and abs(a - angle) < 15
    assert ballistics.solution_launch({"angle": 8.0, "power": 1.0, "aim": [(1.0, 0.0)]}) == (8.0, 1.0)
    assert ballistics.solution_launch({"angle": 8.0, "power": 1.0, "aim": []}, g) == (8.0, 1.0)
    assert ballistics.solution_launch({"angle": 8.0, "power": 0.3, "aim": [(30.0, 5.0)]}, g) == (8.0, 0.3)
