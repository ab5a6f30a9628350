"""The eight participants' specs of the paper's Fig. 6 (`bench/specs/participant-N.xml`): each lists the
features its participant listed, passes `teachpad spec check` on real packets, and extracts every feature
with the value the game shows."""
from __future__ import annotations

import pytest

from app.cli import main
from bench.protocol import fire
from bench.specs import SPECS_DIR
from learner.extraction import Encoder, ExtractionError
from learner.outcome import OutcomeReader
from learner.spec import load_spec
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.structures import structures
from web_tablet.tablet import Tablet

# Fig. 6 of the paper, column by column (the launch angle and intensity, every participant's, are the
# solution): which participant listed which problem feature, and who listed the demonstration's success.
FIG6 = {
    "score": {1, 3, 4, 5, 6, 7, 8},
    "level": {1, 3, 6, 7, 8},
    "birdsLeft": {1, 3, 4, 6, 8},
    "pigsLeft": {2, 3, 4, 5, 6, 7, 8},
    "pigs": {2, 3, 4, 5, 6, 7, 8},
    "woodBeams": {2, 5, 6, 7, 8},
    "stoneBeams": {2, 5, 6, 8},
    "structures": {2},
}
COMPLETION = {1, 2}
PARTICIPANTS = range(1, 9)


def spec_path(n):
    return SPECS_DIR / f"participant-{n}.xml"


@pytest.fixture(scope="module")
def packets(tmp_path_factory):
    """Real packets of the mixed level (wood, stone, ice, TNT, a platform): a state, a touch, its result."""
    folder = tmp_path_factory.mktemp("packets")
    level = load_level(bundled_level_paths()[3])
    tablet = Tablet(level, level_index=3)  # stays in the state its packet shows
    state = tablet.state_packet()
    touch, result = fire(Tablet(level, level_index=3), 20.0, 1.0, "teacher")
    files = {}
    for name, text in (("state", state), ("touch", touch.packet), ("result", result)):
        files[name] = folder / f"{name}.xml"
        files[name].write_text(text)
    return tablet, {"state": state, "touch": touch.packet, "result": result}, files


def test_the_table_of_fig6_votes_as_the_paper_counts():
    votes = {f: len(who) for f, who in FIG6.items()}
    assert votes == {"score": 7, "level": 5, "birdsLeft": 5, "pigsLeft": 7, "pigs": 7, "woodBeams": 5,
                     "stoneBeams": 4, "structures": 1} and len(COMPLETION) == 2  # the paper's "Total Votes"


@pytest.mark.parametrize("n", PARTICIPANTS)
def test_each_spec_lists_its_participants_features(n):
    spec = load_spec(spec_path(n))
    assert spec.name == f"participant-{n}"
    assert set(spec.problem_names) == {f for f, who in FIG6.items() if n in who}
    # the launch; and, for those who listed the pigs' locations, where it first meets the world, following them
    assert spec.solution_names == (["angle", "power", "aim"] if n in FIG6["pigs"] else ["angle", "power"])
    assert spec.outcome.success is not None  # every spec reads the demonstration's success
    # those who listed the success reuse the case with the best outcome, which ranks by it
    assert spec.reuse == ("best-outcome" if n in COMPLETION else "weighted-mean")


@pytest.mark.parametrize("n", PARTICIPANTS)
def test_each_spec_passes_spec_check_on_real_packets(n, packets, capsys):
    _, _, files = packets
    args = ["spec", "check", str(spec_path(n))] + [a for f in files.values() for a in ("--packet", str(f))]
    assert main(args) == 0
    assert "3 sample packet(s) extract cleanly" in capsys.readouterr().out


@pytest.mark.parametrize("n", PARTICIPANTS)
def test_each_spec_extracts_every_feature_as_the_game_shows_it(n, packets):
    tablet, texts, _ = packets
    spec = load_spec(spec_path(n))
    problem = Encoder(spec).problem(texts["state"])
    game = tablet.game
    blocks = game.things("block")
    expected = {
        "score": game.score, "level": "04-mixed", "birdsLeft": game.birds_left, "pigsLeft": game.pigs_left,
        "pigs": sorted((p.body.position.x, p.body.position.y) for p in game.things("pig")),
        "woodBeams": sorted((b.body.position.x, b.body.position.y) for b in blocks
                            if b.material == "wood" and b.type.startswith("Rect")),
        "stoneBeams": sorted((b.body.position.x, b.body.position.y) for b in blocks
                             if b.material == "stone" and b.type.startswith("Rect")),
        "structures": len(structures(game)),
    }
    for name, value in problem.items():
        if isinstance(value, list):  # a point set: the same points, none missing
            assert value, f"{name} extracts an empty point set on the mixed level"
            assert [c for p in sorted(value) for c in p] == pytest.approx([c for p in expected[name] for c in p])
        else:
            assert value == expected[name], name
    assert Encoder(spec).solution(texts["touch"])["power"] == pytest.approx(1.0)
    outcome = OutcomeReader(spec.outcome).read(texts["result"])
    assert outcome.score > 0 and outcome.success is False


def test_a_packet_from_before_structures_says_what_is_missing(packets):
    _, texts, _ = packets
    old = texts["state"].split("<structures")[0] + "</state>"
    with pytest.raises(ExtractionError, match="feature 'structures': extracts nothing"):
        Encoder(load_spec(spec_path(2))).problem(old)
    assert Encoder(load_spec(spec_path(3))).problem(old)["pigsLeft"] == 4  # the others read it as before
