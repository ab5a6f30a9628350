"""Structures (touching blocks, TNT and pigs) as the game counts them and the state packet sends them; a
packet from before `<structures>` was sent still parses."""
from __future__ import annotations

import pytest
from lxml import etree

from web_tablet import packets
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.packets import PacketError
from web_tablet.structures import TOUCH_GAP, Box, structures, touching_groups
from web_tablet.tablet import Tablet

LEVELS = {p.stem: p for p in bundled_level_paths()}


def box(i, left, bottom, right, top):
    return Box(f"b{i}", "block", left, bottom, right, top)


def test_touching_is_within_the_gap_and_transitive():
    chain = [box(0, 0, 0, 1, 1), box(1, 1 + TOUCH_GAP / 2, 0, 2, 1), box(2, 2, 1, 3, 2)]  # side, then corner
    apart = box(3, 3 + 2 * TOUCH_GAP, 0, 4, 1)
    assert touching_groups(chain + [apart]) == [[0, 1, 2], [3]]
    assert touching_groups([]) == []


def test_the_bundled_levels_structures():
    tower = structures(Game(load_level(LEVELS["02-tower"])))
    # the three-storey tower with the pig on top is one; the pig on the ground beside it is none
    assert [(s.blocks, s.pigs, s.tnts) for s in tower] == [(9, 1, 0)]
    stone = structures(Game(load_level(LEVELS["03-stone"])))
    # the stone wall, the ice shelter over two pigs (apart from its posts, so not in it), the pillar and its pig
    assert [(s.blocks, s.pigs) for s in stone] == [(4, 0), (3, 0), (2, 1)]
    assert [s.id for s in stone] == ["structure0", "structure1", "structure2"]
    assert stone[0].right < stone[1].left < stone[2].left  # numbered from left to right


def test_structures_follow_the_game():
    game = Game(load_level(LEVELS["02-tower"]))
    assert [s.pigs for s in structures(game)] == [1]
    outcome = game.launch(27.7, 1.0)  # knocks the pig off the top of the tower
    assert outcome.pigs_killed >= 1 and "pig0" not in {t.id for t in game.things("pig")}
    assert [s.pigs for s in structures(game)] == [0]


def test_state_packet_sends_the_structures_and_they_round_trip():
    tablet = Tablet(load_level(LEVELS["04-mixed"]))
    text = tablet.state_packet()
    found = structures(tablet.game)
    root = etree.fromstring(text.encode())
    assert root.find("structures").get("count") == str(len(found)) != "0"
    p = packets.parse_state_packet(text)
    assert [(s["id"], s["blocks"], s["pigs"], s["tnts"]) for s in p.structures] == \
        [(s.id, s.blocks, s.pigs, s.tnts) for s in found]
    assert p.structures[0]["x"] == pytest.approx(found[0].centre[0], abs=1e-4)


def test_old_packets_without_structures_still_parse_and_a_bad_count_is_refused():
    text = Tablet(load_level(LEVELS["03-stone"])).state_packet()
    root = etree.fromstring(text.encode())
    listed = root.find("structures")
    root.remove(listed)
    old = packets.parse_state_packet(etree.tostring(root))
    assert old.structures is None and old.pigs_left == 3
    listed.set("count", "7")
    root.append(listed)
    with pytest.raises(PacketError, match=r"state/structures@count=7 but the packet lists 3 structure elements"):
        packets.parse_state_packet(etree.tostring(root))
