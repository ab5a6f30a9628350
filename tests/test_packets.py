"""The three packets: well-formed XML that round-trips, the contract's fields, and refusals that name
the element and attribute."""
from __future__ import annotations

import pytest
from lxml import etree

from web_tablet import packets
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.packets import PacketError
from web_tablet.tablet import Tablet
from mutation import mutate


@pytest.fixture
def tablet():
    return Tablet(load_level(bundled_level_paths()[3]), level_index=3)


def test_state_packet_round_trips_every_object(tablet):
    text = tablet.state_packet()
    etree.fromstring(text.encode())                     # well-formed
    p = packets.parse_state_packet(text)
    g = tablet.game
    assert (p.seq, p.level, p.level_index, p.phase, p.attempt, p.score) == (0, "04-mixed", 3, "aiming", 0, 0)
    assert p.birds_left == g.birds_left == len(p.birds) and p.pigs_left == g.pigs_left == len(p.pigs)
    assert [b["state"] for b in p.birds] == ["ready"] + ["waiting"] * (len(p.birds) - 1)
    by_id = {t.id: t for t in g.things()}
    for group in (p.pigs, p.blocks, p.tnts):
        for item in group:
            t = by_id.pop(item["id"])
            assert (item["x"], item["y"]) == (t.body.position.x, t.body.position.y)   # repr-exact numbers
            assert item["health"] == 1.0
    assert not by_id
    assert {b["material"] for b in p.blocks} == {"wood", "ice", "stone"}
    assert p.slingshot["anchorX"] == g.anchor[0]


def test_state_after_a_shot_shows_damage_and_the_flying_phase(tablet):
    start, end = tablet.screen.drag_for_launch(18.0, 1.0)
    tablet.touch(start, end)
    tablet.step(0.4)
    p = packets.parse_state_packet(tablet.state_packet())
    assert p.phase == "flying" and p.attempt == 1
    assert [b["state"] for b in p.birds].count("flying") == 1
    tablet.step(30.0)
    p = packets.parse_state_packet(tablet.state_packet())
    assert p.phase == "aiming" and p.score == tablet.game.score > 0 and p.birds_left == 4


def test_touch_packet_accepted_and_refused_round_trip(tablet):
    start, end = tablet.screen.drag_for_launch(30.0, 0.75)
    res, result = tablet.touch(start, end, 0.0, 0.62, source="robot", run=True)
    t = packets.parse_touch_packet(res.packet)
    assert (t.accepted, t.source, t.level, t.attempt) == (True, "robot", "04-mixed", 0)
    assert t.angle == pytest.approx(30.0) and t.power == pytest.approx(0.75)
    assert t.start == (start[0], start[1], 0.0) and t.end == (end[0], end[1], 0.62)
    assert t.aim is not None and t.aim[0] > tablet.game.anchor[0]  # where the flight first met the world
    r = packets.parse_shot_result_packet(result)
    assert r.touch_seq == t.seq and r.seq == t.seq + 1 and r.attempt == 1
    assert r.score == tablet.game.score and r.birds_left == tablet.game.birds_left
    far, _ = tablet.touch((900.0, 100.0), (800.0, 120.0))
    f = packets.parse_touch_packet(far.packet)
    assert (f.accepted, f.reason, f.angle, f.power) == (False, "not-near-bird", None, None)
    assert tablet.game.attempt == 1                   # a refused touch fires nothing


def test_touch_while_flying_and_after_the_end_is_refused():
    from web_tablet.ballistics import solutions_through
    tab = Tablet(load_level(bundled_level_paths()[0]))
    pig = tab.game.things("pig")[0].body.position
    start, end = tab.screen.drag_for_launch(*solutions_through(tab.game, (pig.x, pig.y))[0])
    tab.touch(start, end)
    res, _ = tab.touch(start, end)
    assert (res.accepted, res.reason) == (False, "bird-flying")
    tab.step(30.0)
    assert tab.game.phase == "won"
    res, _ = tab.touch(start, end)
    assert res.reason == "level-over"


def test_touch_with_bad_points_raises_and_changes_nothing(tablet):
    seq = tablet.seq
    with pytest.raises(ValueError, match="end x"):
        tablet.touch((100.0, 100.0), (float("nan"), 3.0))
    with pytest.raises(ValueError, match="source"):
        tablet.touch((100.0, 100.0), (10.0, 3.0), source="cat")
    assert tablet.seq == seq and tablet.game.attempt == 0


def test_sampling_rate_and_shot_result_in_real_time():
    tab = Tablet(load_level(bundled_level_paths()[0]), sample_hz=5.0)
    out = tab.step(1.0)
    states = [packets.parse_packet(t) for t in out]
    assert [s.time for s in states] == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    assert [packets.parse_packet(t).time for t in tab.step(0.5)] == pytest.approx([1.2, 1.4])
    pig = tab.game.things("pig")[0].body.position
    from web_tablet.ballistics import solutions_through
    start, end = tab.screen.drag_for_launch(*solutions_through(tab.game, (pig.x, pig.y))[0])
    res, _ = tab.touch(start, end)
    out = []
    for _ in range(30 * 20):
        out += tab.step(1 / 30)
        if tab.game.phase != "flying":
            break
    results = [packets.parse_packet(t) for t in out if t.startswith("<shotResult")]
    assert len(results) == 1 and results[0].won and results[0].touch_seq == res.seq
    seqs = [packets.parse_packet(t).seq for t in out]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)


def test_parse_packet_dispatches_on_the_root():
    g = Game(load_level(bundled_level_paths()[0]))
    assert isinstance(packets.parse_packet(packets.state_packet(g, 7)), packets.StatePacket)
    with pytest.raises(PacketError, match="unknown packet <hello>"):
        packets.parse_packet("<hello/>")


STATE = packets.state_packet(Game(load_level(bundled_level_paths()[0])), 3)


@pytest.mark.parametrize("text, words", [
    ("<state", "not well-formed"),
    ("", "not well-formed"),
    ('<!DOCTYPE x [<!ENTITY a "b">]><state/>', "DTD"),
    ('<touch seq="1"/>', "expected a <state> packet"),
    (STATE.replace('seq="3"', 'seq="x"'), "state@seq='x' is not an integer"),
    (STATE.replace('seq="3"', ''), "state@seq is missing"),
    (STATE.replace('phase="aiming"', 'phase="dancing"'), "state@phase='dancing'"),
    (STATE.replace('pigsLeft="1"', 'pigsLeft="2"'), "pigsLeft=2"),
    (STATE.replace('health="1.0"', 'health="1.5"', 1), "health='1.5' is outside"),
    (STATE.replace(' x="', ' x="nan', 2).replace('x="nan-', 'x="nan'), "is not"),
    (STATE.replace("<birds>", "<cages>").replace("</birds>", "</cages>"), "state/birds is missing"),
])
def test_bad_state_packets_name_the_place(text, words):
    with pytest.raises(PacketError, match=None) as e:
        packets.parse_state_packet(text)
    assert words in str(e.value)


def test_bad_touch_and_shot_result_packets_name_the_place():
    touch = packets.touch_packet(1, 0.0, "teacher", "L", 0, (1.0, 2.0, 0.0), (3.0, 4.0, 0.5), (30.0, 0.5))
    assert packets.parse_touch_packet(touch).angle == 30.0
    for bad, words in ((touch.replace('angle="30.0"', 'angle="-90.0"'), "touch/launch@angle"),
                       (touch.replace('power="0.5"', 'power="2"'), "touch/launch@power='2' is outside"),
                       (touch.replace('source="teacher"', 'source="dog"'), "touch@source='dog'"),
                       (touch.replace('<start x="1.0"', '<start x="a"'), "touch/start@x='a'"),
                       (touch.replace('accepted="true"', 'accepted="yes"'), "touch/launch@accepted")):
        with pytest.raises(PacketError) as e:
            packets.parse_touch_packet(bad)
        assert words in str(e.value), (words, str(e.value))
    refused = packets.touch_packet(2, 0.0, "robot", "L", 0, (1.0, 2.0, 0.0), (3.0, 4.0, 0.5), None, "too-short")
    with pytest.raises(PacketError, match="touch/launch@reason='nope'"):
        packets.parse_touch_packet(refused.replace("too-short", "nope"))
    with pytest.raises(PacketError, match="either a launch"):
        packets.touch_packet(2, 0.0, "robot", "L", 0, (1, 2, 0), (3, 4, 0), None)
    g = Game(load_level(bundled_level_paths()[0]))
    result = packets.shot_result_packet(5, 1.0, "L", 4, g.launch(10.0, 0.3))
    assert packets.parse_shot_result_packet(result).touch_seq == 4
    with pytest.raises(PacketError, match="shotResult@won='maybe'"):
        packets.parse_shot_result_packet(result.replace('won="false"', 'won="maybe"'))
    with pytest.raises(PacketError, match="shotResult@simSeconds is missing"):
        packets.parse_shot_result_packet(result.replace(' simSeconds=', ' sims='))


def test_random_drags_always_give_a_parseable_touch_packet():
    import random
    rng = random.Random(7)
    tab = Tablet(load_level(bundled_level_paths()[2]))
    bx, by = tab.screen.bird_px()
    reasons = set()
    for _ in range(60):
        near = rng.random() < 0.7
        start = (bx + rng.uniform(-80, 80), by + rng.uniform(-80, 80)) if near else \
            (rng.uniform(0, 1024), rng.uniform(0, 768))
        end = (rng.uniform(-100, 1100), rng.uniform(-100, 900))
        res, result = tab.touch(start, end, 0.0, rng.uniform(0.05, 2.0), rng.choice(["teacher", "robot"]),
                                run=True)
        t = packets.parse_touch_packet(res.packet)
        assert t.accepted == res.accepted and t.seq == res.seq
        if res.accepted:
            assert packets.parse_shot_result_packet(result).touch_seq == t.seq
        else:
            reasons.add(t.reason)
        if tab.game.phase in ("won", "lost"):
            tab.restart()
    assert {"not-near-bird", "backward"} <= reasons


def test_mangled_packets_parse_or_raise_packet_error():
    import random
    rng = random.Random(5)
    g = Game(load_level(bundled_level_paths()[3]))
    originals = [packets.state_packet(g, 1),
                 packets.touch_packet(1, 0.0, "teacher", "L", 0, (1, 2, 0), (3, 4, 0.5), (30.0, 0.5)),
                 packets.shot_result_packet(2, 1.0, "L", 1, g.launch(20.0, 1.0))]
    errors = 0
    for _ in range(400):
        data = mutate(rng, rng.choice(originals).encode(), 4, 20, [b"<", b'"', b"nan", b"-1", b"&x;", b"\xff"])
        try:
            packets.parse_packet(bytes(data))
        except PacketError:
            errors += 1
    assert errors > 300


def test_a_touch_packet_without_an_aim_still_parses():
    """Older touch packets carry no <aim>: they parse, with no aim."""
    text = packets.touch_packet(3, 1.0, "teacher", "01-direct", 0, (1.0, 2.0, 0.0), (3.0, 4.0, 0.5), (30.0, 0.5))
    t = packets.parse_touch_packet(text)
    assert "<aim" not in text and t.aim is None and t.accepted and t.angle == 30.0
