"""The default slingshot spec on real packets from the tablet game: every bundled level loaded into
`web_tablet.game.Game`, packets built by `web_tablet.packets`, shots simulated by the real physics."""
from __future__ import annotations

from pathlib import Path

import pytest

from learner.core import Learner
from learner.extraction import ExtractionError
from learner.library import CaseLibrary
from learner.outcome import Outcome
from learner.spec import check_spec, load_spec
from web_tablet import packets
from web_tablet.ballistics import first_contact
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths

DEFAULT_SPEC = Path(__file__).resolve().parent.parent / "web_tablet" / "default_spec.xml"
SHOT = (35.0, 0.9)


@pytest.fixture(scope="module")
def played():
    """For each bundled level: the state before the first shot, the touch, the result, and the state
    after, all as the tablet sends them."""
    out = []
    for index, path in enumerate(bundled_level_paths()):
        game = Game(load_level(path), seed=0)
        before = packets.state_packet(game, 1, index)
        touch = packets.touch_packet(2, game.time, "teacher", game.level.name, game.attempt,
                                     (212.0, 540.0, 0.0), (150.0, 585.0, 0.6), SHOT, aim=first_contact(game, *SHOT))
        outcome = game.launch(*SHOT)
        result = packets.shot_result_packet(3, game.time, game.level.name, 2, outcome)
        after = packets.state_packet(game, 4, index)
        out.append((game.level.name, before, touch, result, after, outcome))
    return out


def test_the_default_spec_checks_clean_on_real_packets(played):
    text = DEFAULT_SPEC.read_bytes()
    for _, before, touch, result, after, _ in played:
        assert check_spec(text, str(DEFAULT_SPEC), [before, touch, result, after]) == []


def test_features_extracted_match_the_game(tmp_path, played):
    learner = Learner(load_spec(DEFAULT_SPEC), CaseLibrary(tmp_path / "slingshot.sqlite", "slingshot"))
    for name, before, touch, result, after, outcome in played:
        truth = packets.parse_state_packet(before)
        problem = learner.library.encode_problem(before)
        assert problem["score"] == truth.score and problem["level"] == truth.level == name
        assert problem["birdsLeft"] == truth.birds_left and problem["pigsLeft"] == truth.pigs_left
        assert problem["pigs"] == [(p["x"], p["y"]) for p in truth.pigs] and truth.pigs
        cid = learner.acquire(before, touch, {"source": "teacher", "level": name})
        (angle, power) = SHOT
        aim = packets.parse_touch_packet(touch).aim
        assert learner.library.case(cid).solution == {"angle": angle, "power": power, "aim": [list(aim)]}
        got = learner.outcome(result)
        assert got == Outcome(outcome.score_gained, outcome.pigs_killed, outcome.won)
        learner.revise(cid, result)
        after_truth = packets.parse_state_packet(after)
        assert learner.library.encode_problem(after)["pigsLeft"] == after_truth.pigs_left
    assert len(learner.library) == len(played)
    # the state of each level is nearest its own demonstration
    for name, before, *_ in played:
        r = learner.retrieve(before)
        assert learner.library.case(r.case_ids[0]).provenance.level == name
        assert r.feature_distances[0].tolist() == [0.0] * 5


def test_a_refused_touch_is_not_a_case(tmp_path, played):
    learner = Learner(load_spec(DEFAULT_SPEC), CaseLibrary(tmp_path / "slingshot.sqlite", "slingshot"))
    name, before = played[0][0], played[0][1]
    refused = packets.touch_packet(5, 0.0, "teacher", name, 0, (900.0, 100.0, 0.0), (905.0, 100.0, 0.2),
                                   None, "not-near-bird")
    with pytest.raises(ExtractionError, match="'angle'"):
        learner.acquire(before, refused)
    assert len(learner.library) == 0
