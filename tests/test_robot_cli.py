"""`teachpad robot fk`."""
import json

import pytest

from app.cli import main


def test_fk_zero_pose_text(capsys):
    assert main(["robot", "fk", "--arm", "right", "--q", "0", "0", "0"]) == 0
    assert "x=+0.1450 y=-0.1414 z=-0.0641" in capsys.readouterr().out


def test_fk_json_left(capsys):
    assert main(["robot", "fk", "--arm", "left", "--q", "0", "0", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["hand_tip"] == pytest.approx([0.1450, 0.1414, -0.0641], abs=1e-4)
    assert out["frame"] == "torso" and out["outside_limits"] == []


def test_fk_warns_outside_the_limits(capsys):
    assert main(["robot", "fk", "--arm", "right", "--q", "0", "-1.5", "0"]) == 0
    assert "r_sho_roll=-1.5000 not in [-0.680, 2.301]" in capsys.readouterr().out


def test_fk_bad_input(capsys):
    assert main(["robot", "fk", "--arm", "right", "--q", "nan", "0", "0"]) == 2
    assert "finite" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["robot", "fk", "--arm", "middle", "--q", "0", "0", "0"])
