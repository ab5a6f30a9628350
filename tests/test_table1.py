"""`teachpad bench table1` end to end on a tiny run: one level, one seed, a two-round cap."""
import csv
import json
import statistics
from itertools import dropwhile, takewhile

import pytest
from PIL import Image

from app.cli import main
from bench import table1
from bench.tuning import TUNING_LEVELS
from bench.report import PAPER_LABEL, SHOT_COLUMNS, findings, shown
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


def markdown_table(text: str, after: str) -> list[dict]:
    """The rows of the first Markdown table after the line `after`, as dicts keyed by its header."""
    lines = text.split(after + "\n", 1)[1].splitlines()
    table = list(takewhile(lambda line: line.startswith("|"), dropwhile(lambda line: not line.startswith("|"), lines)))
    cells = [[c.strip() for c in line.strip().strip("|").split("|")] for line in table]
    return [dict(zip(cells[0], row)) for row in cells[2:]]


def mean_sd(values) -> str:
    values = list(values)
    return f"{statistics.mean(values):.2f} ± {statistics.stdev(values) if len(values) > 1 else 0.0:.2f}"


def test_report_values_are_those_of_the_shots(tiny):
    """Table I, the teacher's mean, demonstrations (H2) and the demonstrations finding, recomputed
    from shots.csv (every shot the run fired)."""
    out, _ = tiny
    text = (out / "report.md").read_text()
    with (out / "shots.csv").open() as f:
        shots = list(csv.DictReader(f))
    for reuse in ("weighted-mean", "best-outcome"):
        rows = markdown_table(text, f"### Reuse: {reuse}")
        assert [row["k"] for row in rows] == [str(k) for k in range(1, 7)]
        for row in rows:
            for s in STRATEGIES:
                scores = [float(r["log_score"]) for r in shots if r["phase"] == "query" and r["strategy"] == s
                          and r["reuse"] == reuse and r["k"] == row["k"]]
                assert row[PAPER_LABEL.get(s, s)] == mean_sd(scores), (reuse, row["k"], s)
    taught = [r for r in shots if r["phase"] in ("teach", "help")]
    assert f"over all its demonstrations: {mean_sd(float(r['log_score']) for r in taught)}." in text
    demos = {s: sum(r["strategy"] == s for r in taught) for s in STRATEGIES}   # one seed: one run each
    rows = {row["strategy"]: row for row in markdown_table(text, "## Demonstrations needed (H2)")}
    for s in STRATEGIES:
        assert rows[PAPER_LABEL.get(s, s)]["demonstrations, all levels"] == f"{demos[s]:.2f} ± 0.00"
    a, b = demos["adaptive"], demos["knn"]
    share = (b - a) / b
    assert (f"Demonstrations: adaptive {a:.1f} vs kNN {b:.1f}, {abs(share):.0%} "
            f"{'fewer' if share >= 0 else 'more'} with adaptive") in text


def test_demonstrations_finding_compares_both_as_knn_minus_adaptive_over_knn():
    """The paper's 21.17 vs 29.17 is 27% fewer as (B - A) / B; its "38%" is (B - A) / A. The project's
    own figure is computed the same way as the paper's: 55.6 vs 50.0 is 11% more."""
    (line,) = findings({"all": {}}, {"adaptive": {"total": (55.6, 9.0, 5)}, "knn": {"total": (50.0, 8.6, 5)}}, {}, {})
    assert line.startswith("Demonstrations: adaptive 55.6 vs kNN 50.0, 11% more with adaptive ((kNN - adaptive) / kNN).")
    assert "The paper: 21.17 vs 29.17, 27% fewer by the same measure" in line
    assert "kNN was given 38% more" in line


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
