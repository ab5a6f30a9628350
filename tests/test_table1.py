"""`teachpad bench table1` end to end on a tiny run: one level, one seed, a two-round cap."""
import csv
import json
from pathlib import Path

import pytest
from PIL import Image

from app.cli import main
from bench import table1
from bench.tuning import TUNING_LEVELS
from bench.report import SHOT_COLUMNS, shown
from web_tablet.levels import bundled_level_paths

DIRECT = str(bundled_level_paths()[0])
STRATEGIES = ("adaptive", "knn", "random", "rrelieff", "softnn", "ask")  # lwr and f2 are adaptive's kin


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("table1")
    summary = table1.run([DIRECT], teacher="skilled", seeds=1, out=out, strategies=list(STRATEGIES), queries=2,
                         cap=2, workers=1, tuning_levels=list(TUNING_LEVELS[:1]), progress=False, command="test")
    return out, summary


def test_report_has_every_table(tiny):
    out, summary = tiny
    text = (out / "report.md").read_text()
    for heading in ("## Levels", "## Table I", "### Reuse: weighted-mean", "### Reuse: best-outcome",
                    "## The teacher's own performance", "## Demonstrations needed (H2)", "## Findings"):
        assert heading in text
    assert shown(DIRECT) in text and "tuning-1-pair.xml" in text  # names both level sets
    table = text.split("### Reuse: weighted-mean")[1].split("\n\n")[1].splitlines()
    assert len(table) == 2 + 6  # header, rule, k = 1..6
    assert all(line.count("±") == len(STRATEGIES) for line in table[2:])
    assert summary["demonstrations"]["adaptive"]["total"][0] >= 1


def test_csv_has_every_shot(tiny):
    out, summary = tiny
    with (out / "shots.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0].keys()) == SHOT_COLUMNS
    phases = {r["phase"] for r in rows}
    assert {"teach", "darwin", "query"} <= phases
    queries = [r for r in rows if r["phase"] == "query"]
    assert len(queries) == len(STRATEGIES) * 2 * 6 * 2  # strategies x query states x k x reuse
    assert {r["strategy"] for r in rows} == set(STRATEGIES)
    n_teach = sum(r["phase"] in ("teach", "help") and r["strategy"] == "adaptive" for r in rows)
    assert n_teach == summary["demonstrations"]["adaptive"]["total"][0]
    for r in rows:
        assert 0 <= float(r["log_score"]) <= 6 and 0 < float(r["power"]) <= 1


def test_plots_are_images(tiny):
    out, _ = tiny
    for name in ("learning_curves.png", "weights.png", "retrieval_scatter.png"):
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.size[0] > 300 and im.size[1] > 200


def test_cli_json_summary(tmp_path, capsys):
    code = main(["bench", "table1", "--levels", DIRECT, "--seeds", "1", "--queries", "1", "--cap", "1",
                 "--workers", "1", "--strategies", "knn", "--out", str(tmp_path), "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    cell = summary["table1"]["all"]["best-outcome"]["4"]["knn"]
    assert set(cell) == {"mean", "sd", "n"} and cell["n"] == 1
    assert (tmp_path / "report.md").is_file()


def test_cli_refuses_bad_levels_and_overlap(tmp_path, capsys):
    assert main(["bench", "table1", "--levels", str(tmp_path / "nope.xml"), "--out", str(tmp_path)]) == 2
    assert "nope.xml: no such level file or folder" in capsys.readouterr().err
    assert main(["bench", "table1", "--levels", DIRECT, "--tuning-levels", DIRECT, "--out", str(tmp_path)]) == 2
    assert "overlap the tuning levels" in capsys.readouterr().err
    bad = tmp_path / "bad.xml"
    bad.write_text('<Level>\n<Birds><Bird type="BirdRed"/></Birds>\n<GameObjects><Pig type="Nope" x="1" y="1"/>'
                   '</GameObjects></Level>')
    assert main(["bench", "table1", "--levels", str(bad), "--out", str(tmp_path)]) == 2
    assert f"{bad}:3: <Pig> type 'Nope' is unknown" in capsys.readouterr().err
    assert not (tmp_path / "report.md").exists()
