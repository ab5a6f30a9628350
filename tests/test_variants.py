"""Level variants (`teachpad level variants`): deterministic, stable at rest, solvable, the same birds,
pigs, materials and pull area as their level, and honest about the variants they cannot make. Every
property is re-checked on the written file with the game itself, not taken from the generator's word."""
import json
import math
import re
from collections import Counter

import pytest

from app.cli import main
from web_tablet.game import Game
from web_tablet.level import load_level
from web_tablet.levels import bundled_level_paths
from web_tablet.screen import Screen
from web_tablet.search import reachable_pigs
from web_tablet.variants import (DRIFT, MIN_MOVE, REST_SECONDS, Layout, Options, VariantError, make_variant,
                                 variant_path, write_variants)

BUNDLED = {p.stem: p for p in bundled_level_paths()}
# real files that give variants: a hand-made level, a Phy-Q template, a deceptive level on platforms
REAL_MADE = ("lucasnfe__science-birds/level-1.xml", "phy-q__benchmark/1_1_1_1.xml",
             "ChathuraT__deceptive_level_generator_for_angry_birds/138431_610512.xml")


def contents(level):
    """What a variant must keep: the birds, the pigs by type, the blocks by type and material, TNT."""
    return (tuple(level.birds), Counter(p.type for p in level.pigs),
            Counter((b.type, b.material) for b in level.blocks), len(level.tnts), len(level.platforms))


def positions(game):
    return {t.id: (t.body.position.x, t.body.position.y) for t in game.things()}


def assert_playable_variant(original_path, variant_file):
    """The written variant, read back: settled and still at rest, same contents and view as its level,
    something moved, and every pig reachable by a shot from the start."""
    original, variant = load_level(original_path), load_level(variant_file)
    assert variant.name == original.name and not variant.repairs
    assert contents(variant) == contents(original)
    a, b = Screen.from_level(original), Screen.from_level(variant)
    assert (a.left, a.top, a.scale, *a.anchor) == pytest.approx((b.left, b.top, b.scale, *b.anchor), rel=1e-6)
    game = Game(variant)
    assert game.settled()
    written = {f"{k}{i}": (o.x, o.y) for k, objs in (("block", variant.blocks), ("pig", variant.pigs),
                                                     ("tnt", variant.tnts)) for i, o in enumerate(objs)}
    settled = positions(game)
    assert settled.keys() == written.keys()
    assert max(math.dist(settled[k], written[k]) for k in written) <= DRIFT
    game.step(REST_SECONDS)
    assert max(math.dist(positions(game)[k], written[k]) for k in written) <= DRIFT
    moved = max(math.dist((o.x, o.y), (p.x, p.y)) for o, p in zip(original.objects(), variant.objects()))
    assert moved >= MIN_MOVE
    reach = reachable_pigs(Game(variant))
    assert reach.unreached == [] and (not variant.pigs or reach.best.score > 0)


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_bundled_levels_give_playable_variants(name, tmp_path):
    made = write_variants(BUNDLED[name], 1, tmp_path)
    assert made[0].level is not None, made[0].reason
    assert_playable_variant(BUNDLED[name], variant_path(tmp_path, 1, made[0].level))


@pytest.mark.parametrize("rel", REAL_MADE)
def test_real_science_birds_levels_give_playable_variants(rel, shared_dir, tmp_path):
    path = shared_dir / "levels" / "sciencebirds" / rel
    made = write_variants(path, 1, tmp_path)
    assert made[0].level is not None, made[0].reason
    assert_playable_variant(path, variant_path(tmp_path, 1, made[0].level))


def test_variants_are_deterministic_and_each_depends_only_on_its_index(tmp_path):
    path = BUNDLED["03-stone"]
    twice = [[v.level.to_xml() for v in write_variants(path, 2, tmp_path / run)] for run in ("a", "b")]
    assert twice[0] == twice[1] and twice[0][0] != twice[0][1]
    second_alone = write_variants(path, 1, tmp_path / "c", first=2)[0].level.to_xml()
    assert second_alone == twice[0][1]
    other_seed = write_variants(path, 1, tmp_path / "d", seed=1)[0].level.to_xml()
    assert other_seed != twice[0][0]
    # the same draw on another level moves it differently: variant 1 of two levels is not moved alike
    moves = [write_variants(BUNDLED[n], 1, tmp_path / n)[0].moves[0].split(": ")[1] for n in ("01-direct", "02-tower")]
    assert moves[0] != moves[1]


def test_mirrored_spacing_reverses_the_order_of_the_structures():
    layout = Layout(load_level(BUNDLED["03-stone"]))
    variant = make_variant(layout, 1, opts=Options(mirror=True))
    assert variant.level is not None and variant.moves[0] == "spacing mirrored"
    first_block = {g: layout.objects[grp.members[0]][1] for g, grp in enumerate(layout.groups)}
    order = sorted(first_block, key=lambda g: first_block[g].x)
    moved = {t.id: t.body.position.x for t in Game(variant.level).things()}
    new_x = [moved[layout.objects[layout.groups[g].members[0]][0]] for g in order]
    assert new_x == sorted(new_x, reverse=True)  # left to right before, right to left now


def test_platforms_are_raised_with_what_stands_on_them():
    original = load_level(BUNDLED["04-mixed"])
    variant = make_variant(Layout(original), 1, opts=Options(raise_platforms=0.8))
    assert variant.level is not None, variant.reason
    rise = variant.level.platforms[0].y - original.platforms[0].y
    assert 0 < rise <= 0.8
    # the tower on the platform (its pig is pig2) rose with it
    assert variant.level.pigs[2].y - original.pigs[2].y == pytest.approx(rise, abs=DRIFT)


def test_a_description_tells_stacked_structures_apart_and_only_moves_that_show(shared_dir):
    # two towers on platforms, one above the other at the same x
    path = shared_dir / "levels" / "sciencebirds" / "ChathuraT__deceptive_level_generator_for_angry_birds" / "145751_145752.xml"
    variant = make_variant(Layout(load_level(path)), 1, 3, Options(mirror=True, raise_platforms=0.5))
    assert variant.level is not None, variant.reason
    labels = [m.rsplit(": ", 1)[0] for m in variant.moves if m != "spacing mirrored"]
    assert len(labels) == 2 and labels[0] != labels[1]
    assert not [m for m in variant.moves if re.search(r"[+-]0\.00 (units|up)", m)]


def test_a_variant_that_cannot_be_made_says_why(shared_dir, tmp_path):
    real = shared_dir / "levels" / "sciencebirds"
    with pytest.raises(VariantError, match="no shot from the start hurts pig2 even in the level itself"):
        write_variants(real / "phy-q__benchmark" / "3_5_5_1.xml", 1, tmp_path)
    with pytest.raises(VariantError, match="does not come to rest in this game"):
        write_variants(real / "TeamSerpentine__angry-birds-level-gen-2020" / "level-08.xml", 1, tmp_path)
    # no room at all to move: every candidate fails, and the variant lists what went wrong
    v = make_variant(Layout(load_level(BUNDLED["02-tower"])), 1, opts=Options(shift=0.0, attempts=3))
    assert v.level is None and v.reason == ("none of 3 candidates passed the checks: 3 unchanged "
                                            "(e.g. nothing moved 0.3 units or more)")


def test_cli_writes_variants_and_manifest_and_exit_codes(tmp_path, capsys, shared_dir):
    out = tmp_path / "variants"
    assert main(["level", "variants", str(BUNDLED["01-direct"]), "--n", "2", "--out", str(out), "--json"]) == 0
    manifest = json.loads(capsys.readouterr().out)
    assert [v["file"] for v in manifest["variants"]] == ["v01/01-direct.xml", "v02/01-direct.xml"]
    assert json.loads((out / "01-direct.variants.json").read_text()) == manifest
    assert set(manifest["variants"][0]["checks"]["pigs_hit_by"]) == {"pig0"}
    assert (out / "v01" / "01-direct.xml").read_text() != (out / "v02" / "01-direct.xml").read_text()
    # a level that gives none: exit 1 and why
    bad = shared_dir / "levels" / "sciencebirds" / "phy-q__benchmark" / "3_5_5_1.xml"
    assert main(["level", "variants", str(bad), "--n", "1", "--out", str(out)]) == 1
    assert "no variants: no shot from the start hurts pig2" in capsys.readouterr().err
    # bad input: exit 2, nothing written
    assert main(["level", "variants", str(tmp_path / "nope.xml"), "--n", "1", "--out", str(tmp_path / "x")]) == 2
    assert main(["level", "variants", str(BUNDLED["01-direct"]), "--n", "0", "--out", str(tmp_path / "x")]) == 2
    assert main(["level", "variants", str(BUNDLED["01-direct"]), "--n", "1", "--shift", "nan",
                 "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
