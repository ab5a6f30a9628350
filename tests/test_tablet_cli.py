"""`teachpad level info` and `teachpad shoot`: output, JSON, and exit code 2 naming the place."""
from __future__ import annotations

import json

import pytest

from app.cli import main
from web_tablet.levels import bundled_level_paths


def test_level_info_text_and_json(capsys):
    path = bundled_level_paths()[3]
    assert main(["level", "info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "birds      5: BirdRed, BirdYellow, BirdBlue, BirdBlack, BirdWhite" in text
    assert main(["level", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["tnt"] == 1 and info["platforms"] == 1 and info["pigs"] == 4
    assert info["blocks_by_material"]["stone"] == 5 and info["repairs"] == []


def test_level_info_lists_repairs_of_a_real_file(shared_dir, capsys):
    path = shared_dir / "levels/sciencebirds/lucasnfe__science-birds/level-1.xml"
    assert main(["level", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert any("<Camera> start tag never closed" in r for r in info["repairs"])
    assert info["birds"] == ["BirdRed", "BirdRed", "BirdBlue"]


def test_shoot_prints_the_outcome_and_writes_the_png(tmp_path, capsys):
    out = tmp_path / "final.png"
    assert main(["shoot", str(bundled_level_paths()[1]), "--angle", "28", "--power", "1", "--png", str(out),
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["pigs_killed"] >= 1 and r["sim_seconds"] > 0 and r["wall_seconds"] > 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert main(["shoot", str(bundled_level_paths()[1]), "--angle", "28", "--power", "1"]) == 0
    assert "simulated" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["--angle", "95", "--power", "0.5"], "angle 95.0 is outside (-90, 90]"),
    (["--angle", "-90", "--power", "0.5"], "angle -90.0 is outside"),
    (["--angle", "30", "--power", "1.5"], "power 1.5 is outside [0, 1]"),
    (["--angle", "30", "--power", "nan"], "power nan"),
    (["--angle", "30", "--power", "0.5", "--tap", "-1"], "tap -1.0"),
])
def test_shoot_bad_launch_exits_2(args, words, capsys):
    assert main(["shoot", str(bundled_level_paths()[0]), *args]) == 2
    assert words in capsys.readouterr().err


def test_bad_level_files_exit_2_naming_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_bytes(b'<Level><Birds><Bird type="BirdRed"/></Birds><GameObjects>\n'
                    b'<Block type="Rect" material="wood" x="0" y="0"/></GameObjects></Level>')
    for argv in (["level", "info", str(bad)], ["shoot", str(bad), "--angle", "10", "--power", "1"]):
        assert main(argv) == 2
        assert f"{bad}:2: <Block> type 'Rect' is unknown" in capsys.readouterr().err
    assert main(["level", "info", str(tmp_path / "none.xml")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["shoot", str(bundled_level_paths()[0]), "--angle", "1", "--power", "1", "--png",
                 str(tmp_path / "no" / "dir.png")]) == 2
    assert "--png" in capsys.readouterr().err
