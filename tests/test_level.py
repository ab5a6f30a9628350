"""The level reader: every real Science Birds file, the repairs, the writer, and bad input."""
from __future__ import annotations

import math
import re

import pytest

from web_tablet import catalog
from web_tablet.level import MAX_BYTES, LevelError, load_level, parse_level
from web_tablet.levels import bundled_level_paths
from mutation import mutate

GOOD = b"""<?xml version="1.0" encoding="utf-16"?>
<Level width="2">
  <Camera x="0" y="2" minWidth="20" maxWidth="30" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdBlue" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Block type="RectFat" material="wood" x="1" y="-3.285" rotation="0" />
    <Pig type="BasicSmall" material="" x="2" y="-3.265" rotation="0" />
  </GameObjects>
</Level>
"""


def _sources_table(shared_dir):
    """The object counts SOURCES.md records for every level file (an independent count)."""
    rows = {}
    for line in (shared_dir / "levels" / "sciencebirds" / "SOURCES.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 14 and cells[0].startswith("`") and "solution" not in cells[0]:
            birds = cells[9].replace("BirdsAmount=", "")
            schema = "legacy" if "legacy" in cells[6] else "fork" if "ANU-fork" in cells[6] else "classic"
            rows[cells[0].strip("`")] = (*(int(v) for v in (birds, *cells[10:14])), schema)
    return rows


def test_every_shared_level_loads_with_the_counts_sources_md_records(shared_dir, sciencebirds_levels):
    table = _sources_table(shared_dir)
    assert len(sciencebirds_levels) == 21 and len(table) == 21
    root = shared_dir / "levels" / "sciencebirds"
    for path in sciencebirds_levels:
        level = load_level(path)
        got = (len(level.birds), len(level.pigs), len(level.blocks), len(level.tnts), len(level.platforms))
        row = table[path.relative_to(root).as_posix()]
        assert got == row[:5], path
        assert level.schema == row[5], path


def test_unclosed_camera_and_slingshot_give_the_intended_level(shared_dir):
    path = shared_dir / "levels/sciencebirds/NuoyanYang__Angry-Birds-Level-Generation/level-vec-0-2.xml"
    level = load_level(path)
    assert (level.camera.x, level.camera.y, level.camera.min_width, level.camera.max_width) == (0, 2, 20, 30)
    assert (level.slingshot.x, level.slingshot.y) == (-8, -2.5)
    assert level.width == 2 and len(level.birds) == 7
    assert any("line 3: <Camera> start tag never closed" in r for r in level.repairs)
    assert any("line 13: <Slingshot> start tag never closed" in r for r in level.repairs)


def test_real_utf16_legacy_file_gives_red_birds_and_a_wide_enough_world(shared_dir):
    path = shared_dir / "levels/sciencebirds/LinkOfHyrule__AngryBirdsMCTSLevelGenerator/level-04.xml"
    assert path.read_bytes()[:2] == b"\xfe\xff"
    level = load_level(path)
    assert level.birds == ["BirdRed"] * 5
    assert max(abs(o.x) for o in level.objects()) <= level.half_width
    assert level.width == 2
    assert any("BirdsAmount" in r for r in level.repairs)


def test_encoding_lie_is_a_repair_not_an_error():
    level = parse_level(GOOD, "good.xml")
    assert level.birds == ["BirdRed", "BirdBlue"]
    assert any("declares encoding utf-16" in r for r in level.repairs)
    assert len(level.blocks) == 1 and level.blocks[0].material == "wood"


def test_late_closed_camera_nesting_is_read_by_element():
    data = GOOD.replace(b'maxWidth="30" />', b'maxWidth="30">').replace(b"</Level>", b"</Camera></Level>")
    level = parse_level(data, "nested.xml")
    assert len(level.birds) == 2 and len(level.pigs) == 1
    assert any("inside <Camera>" in r for r in level.repairs)


def test_utf16_le_and_be_without_declared_truth():
    for codec in ("utf-16-le", "utf-16-be"):
        text = GOOD.decode().replace('encoding="utf-16"', 'encoding="utf-8"')
        level = parse_level(text.encode(codec), "u16.xml")
        assert len(level.birds) == 2


@pytest.mark.parametrize("bom, codec", [(b"\xfe\xff", "utf-16-be"), (b"\xff\xfe", "utf-16-le")])
def test_utf16_with_a_byte_order_mark_reads_as_the_mark_says(bom, codec):
    """A bundled level re-encoded as real UTF-16 with its BOM (as the LinkOfHyrule generator writes
    big-endian files) gives the same level as the original."""
    path = next(p for p in bundled_level_paths() if p.stem == "04-mixed")
    text = path.read_text(encoding="utf-8").replace('encoding="utf-8"', 'encoding="utf-16"')
    data = bom + text.encode(codec)
    assert data.decode("utf-16") == text  # the BOM alone says which byte order
    level, original = parse_level(data, "u16.xml"), load_level(path)
    assert level.birds == original.birds and level.objects() == original.objects()
    assert (level.width, level.camera, level.slingshot) == (original.width, original.camera, original.slingshot)
    assert not any("encoding" in r for r in level.repairs)


def test_unknown_elements_warn_and_are_ignored():
    data = GOOD.replace(b"<GameObjects>", b"<Novelty forceMagnitude='3'/><GameObjects><Gadget/>")
    level = parse_level(data, "x.xml")
    assert any("<Gadget>" in w for w in level.warnings) and any("<Novelty>" in w for w in level.warnings)
    assert len(level.blocks) == 1 and level.repairs == [r for r in level.repairs if "encoding" in r]


def test_bird_without_a_type_is_red():
    level = parse_level(GOOD.replace(b'<Bird type="BirdBlue" />', b"<Bird/>"), "x.xml")
    assert level.birds == ["BirdRed", "BirdRed"]
    assert any("line 6: <Bird> without a type" in r for r in level.repairs)


def test_decimal_comma_is_read_as_a_point():
    level = parse_level(GOOD.replace(b'x="2"', b'x="2,25"'), "x.xml")
    assert level.pigs[0].x == 2.25
    assert any("line 11: <Pig> x='2,25' read as 2.25" in r for r in level.repairs)


def test_sunken_object_is_lifted_onto_the_ground():
    data = GOOD.replace(b'y="-3.285"', b'y="-4"')
    level = parse_level(data, "x.xml")
    b = level.blocks[0]
    assert math.isclose(b.y - b.extent()[1], catalog.GROUND_Y, abs_tol=1e-9)
    assert any("below the ground" in r for r in level.repairs)


def _assert_round_trip(path) -> None:
    level = load_level(path)
    again = parse_level(level.to_xml().encode(), "again.xml")
    assert again.repairs == [], path
    assert [w for w in again.warnings if "no pigs" not in w] == [], path
    for field in ("width", "birds", "camera", "slingshot"):
        assert getattr(again, field) == getattr(level, field), (path, field)
    strip = lambda objs: [(o.kind, o.type, o.material, o.x, o.y, o.rotation, o.scale_x, o.scale_y) for o in objs]
    assert strip(again.objects()) == strip(level.objects()), path


def test_to_xml_round_trips_the_bundled_levels():
    for path in bundled_level_paths():
        _assert_round_trip(path)


def test_to_xml_round_trips_the_real_levels(sciencebirds_levels):
    for path in sciencebirds_levels:
        _assert_round_trip(path)


def test_to_xml_is_the_layout_science_birds_loads():
    xml = parse_level(GOOD, "x.xml").to_xml()
    tags = re.findall(r"<(\w+)", xml)
    assert tags[:5] == ["Level", "Camera", "Score", "Birds", "Bird"]
    assert tags.index("Slingshot") > tags.index("Birds") and tags.index("GameObjects") > tags.index("Slingshot")
    # one element a line: the Unity loader reads element + whitespace pairs
    assert all(line.count("<") == 1 for line in xml.splitlines())


def test_bundled_levels_load_cleanly_in_order():
    paths = bundled_level_paths()
    assert len(paths) >= 4
    assert [p.stem for p in paths][:4] == ["01-direct", "02-tower", "03-stone", "04-mixed"]
    for p in paths:
        level = load_level(p)
        assert level.repairs == [] and level.warnings == [] and level.pigs, p


@pytest.mark.parametrize("data, where, words", [
    (b"", "x.xml:1", "empty"),
    (b"   \n  ", "x.xml:1", "empty"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "x.xml:1", "not a text level file"),
    (b"\xff\xfe\x00\xd8", "x.xml", "not a text"),
    (b"<Level><Birds><Bird type='BirdRed'/></Birds>", "x.xml:1", "not well-formed"),
    (b"<Foo/>", "x.xml:1", "expected <Level>"),
    (b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>\n'
     b"<Level>&lol2;</Level>", "x.xml:2:1", "DOCTYPE"),
    (GOOD.replace(b"RectFat", b"RectHuge"), "x.xml:10", "type 'RectHuge' is unknown"),
    (GOOD.replace(b'material="wood"', b'material="glass"'), "x.xml:10", "material 'glass' is unknown"),
    (GOOD.replace(b'x="2"', b'x="nan"'), "x.xml:11", "not a finite number"),
    (GOOD.replace(b'x="2"', b'x="1e300"'), "x.xml:11", "outside"),
    (GOOD.replace(b'x="2"', b'x="two"'), "x.xml:11", "not a number"),
    (GOOD.replace(b'type="BirdBlue"', b'type="BirdOrange"'), "x.xml:6", "BirdOrange"),
    (GOOD.replace(b'<Bird type="BirdRed" />', b"").replace(b'<Bird type="BirdBlue" />', b""), "x.xml:2", "no birds"),
    (GOOD.replace(b'width="2"', b'width="2.5"'), "x.xml:2", "width"),
    (GOOD.replace(b'minWidth="20"', b'minWidth="40"'), "x.xml:3", "maxWidth"),
])
def test_bad_level_is_refused_naming_the_place(data, where, words):
    with pytest.raises(LevelError) as e:
        parse_level(data, "x.xml")
    assert str(e.value).startswith(where + ":"), str(e.value)
    assert words in str(e.value)


def test_huge_and_missing_files_are_refused(tmp_path):
    big = tmp_path / "big.xml"
    with open(big, "wb") as f:
        f.truncate(50 * 1024 * 1024)      # sparse: 50 MB without writing them
    with pytest.raises(LevelError, match=f"over the {MAX_BYTES}-byte limit"):
        load_level(big)
    with pytest.raises(LevelError, match="cannot read"):
        load_level(tmp_path / "absent.xml")
    with pytest.raises(LevelError, match="cannot read"):
        load_level(tmp_path)


def test_mangled_level_files_give_a_level_or_a_level_error():
    import random
    rng = random.Random(11)
    originals = [p.read_bytes() for p in bundled_level_paths()] + [GOOD, GOOD.decode().encode("utf-16")]
    outcomes = {"level": 0, "error": 0}
    for _ in range(400):
        data = mutate(rng, rng.choice(originals), 5, 40,
                      [b"<", b">", b'"', b"nan", b"1e999", b"</Level>", b"&x;", b"<!DOCTYPE"])
        try:
            parse_level(bytes(data), "m.xml")
            outcomes["level"] += 1
        except LevelError as e:
            assert str(e).startswith("m.xml"), e
            outcomes["error"] += 1
    assert outcomes["level"] > 0 and outcomes["error"] > 0
