"""`teachpad bench generalise` end to end on tiny runs: the documented `--json` shape, the report, CSV and
plots, the learner never shown a test variant, bad specs refused up front, tuning levels and real
Science Birds files, and the cache that keeps variants and searches between runs."""
import contextlib
import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

import bench.protocol as protocol
from app.cli import main
from bench import unseen
from bench.generalise import cpu_seconds
from bench.protocol import run_job
from bench.tuning import TUNING_LEVELS
from learner.core import Learner
from web_tablet.levels import bundled_level_paths

LEVELS = [str(p) for p in bundled_level_paths()[:2]]  # 01-direct, 02-tower
STRATEGIES = ("knn", "adaptive", "random")
TINY = ["--variants", "1", "--test-variants", "1", "--seeds", "1", "--cap", "1", "--queries", "2",
        "--workers", "1"]


def cli_json(args) -> tuple[int, dict | None, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["bench", "generalise", *args, "--json"])
    return code, (json.loads(out.getvalue()) if code == 0 else None), err.getvalue()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("generalise")
    code, summary, err = cli_json(["--levels", *LEVELS, *TINY, "--strategies", *STRATEGIES,
                                   "--out", str(root / "out"), "--cache", str(root / "cache")])
    assert code == 0, err
    return root, summary


def test_json_has_the_documented_shape(tiny):
    _, summary = tiny
    cell_keys = {"mean", "sd", "n"}
    states = 2 * 1 * 2  # levels x test variants x states per variant
    for protocol_name in ("unseen_variants", "unseen_levels"):
        table = summary[protocol_name]
        assert set(table) == {"weighted-mean", "best-outcome"}
        for by_k in table.values():
            assert list(by_k) == ["1", "2", "3", "4", "5", "6"]
            for by_strategy in by_k.values():
                assert set(by_strategy) == set(STRATEGIES)
                for cell in by_strategy.values():
                    assert set(cell) == cell_keys and cell["n"] == states  # 1 seed x every test state
                    assert 0 <= cell["mean"] <= 6
    assert set(summary["oracle"]) == cell_keys and summary["oracle"]["n"] == states
    assert set(summary["teacher"]) == cell_keys and summary["teacher"]["n"] >= 2
    assert set(summary["demonstrations"]) == set(STRATEGIES)
    for d in summary["demonstrations"].values():
        assert set(d["total"]) == cell_keys and d["total"]["mean"] >= 2  # at least one per taught variant
    paired = summary["paired_vs_knn"]["unseen_variants"]["weighted-mean"]["4"]
    assert set(paired) == {"adaptive", "random"} and set(paired["random"]) == {"mean", "sd", "n", "wins"}


def test_report_csv_and_plots(tiny):
    root, summary = tiny
    out = root / "out"
    text = (out / "report.md").read_text()
    assert summary["run"]["cpu_seconds"] > 0 and "(this process and its workers)" in text
    for heading in ("## Levels and their variants", "## Unseen variants", "## Unseen levels",
                    "### Paired by seed", "## The teacher and the upper limit", "## Demonstrations needed (H2)",
                    "## Findings"):
        assert heading in text
    with (out / "shots.csv").open() as f:
        rows = list(csv.DictReader(f))
    queries = [r for r in rows if r["phase"] == "query"]
    assert {r["protocol"] for r in queries} == {"unseen_variants", "unseen_levels"}
    assert len(queries) == len(STRATEGIES) * 2 * 4 * 6 * 2  # learners x protocols x states x k x reuse
    taught = {r["level"] for r in rows if r["phase"] in ("teach", "darwin")}
    tested = {r["level"] for r in queries}
    assert taught == {"01-direct~1", "02-tower~1"} and tested == {"01-direct~t1", "02-tower~t1"}
    for name in ("generalisation.png", "learning_curves.png", "weights.png", "retrieval_scatter.png"):
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.size[0] > 300
    files = summary["run"]["variant_files"]
    assert all(len(files[n]["train"]) == 1 and len(files[n]["test"]) == 1 for n in ("01-direct", "02-tower"))


def test_cpu_time_counts_the_workers_that_finished():
    """The run's CPU time includes its pool's workers: a child that spins counts once it has ended."""
    before = cpu_seconds()
    subprocess.run([sys.executable, "-c", "import time\nt = time.process_time()\n"
                    "while time.process_time() - t < 0.3: pass"], check=True)
    assert cpu_seconds() - before >= 0.25


def test_the_learner_is_never_shown_a_test_variant(tiny, monkeypatch):
    """Every tablet Darwin or the teacher plays while teaching holds a taught variant; nothing is acquired,
    recorded or fitted once the evaluation starts; each fold's library holds no case of its left-out
    level; and the test variants are played (so the check sees the evaluation at all)."""
    root, summary = tiny
    files = summary["run"]["variant_files"]
    train = {f for n in files.values() for f in n["train"]}
    test = {f for n in files.values() for f in n["test"]}
    phase = {"now": "teaching"}
    played, changed, folds = [], [], []

    class Watched(protocol.Tablet):
        def __init__(self, level, *args, **kwargs):
            played.append((phase["now"], level.path))
            super().__init__(level, *args, **kwargs)

    def watch(name):
        original = getattr(Learner, name)

        def wrapper(self, *args, **kwargs):
            changed.append((phase["now"], name, self))
            return original(self, *args, **kwargs)
        monkeypatch.setattr(Learner, name, wrapper)

    for name in ("acquire", "record_trial", "revise"):
        watch(name)
    evaluate, fold_learner = unseen.GeneraliseRun.evaluate, unseen.GeneraliseRun.fold_learner

    def evaluating(self):
        phase["now"] = "evaluation"
        evaluate(self)

    def fold(self, left_out):
        learner = fold_learner(self, left_out)
        if learner is not None:
            folds.append((self.base_names[left_out], {c.provenance.level for c in learner.library.cases(None)},
                          learner.library.count()))
        return learner

    monkeypatch.setattr(protocol, "Tablet", Watched)
    monkeypatch.setattr(unseen.GeneraliseRun, "evaluate", evaluating)
    monkeypatch.setattr(unseen.GeneraliseRun, "fold_learner", fold)
    protocol.TEACHER_ROUNDS.clear()
    job = unseen.GeneraliseJob(teacher="skilled", strategy="f2", seed=0, levels=tuple(LEVELS), round_cap=1,
                               queries_per_level=2, train=tuple((f,) for n in files.values() for f in n["train"]),
                               test=tuple((f,) for n in files.values() for f in n["test"]))
    result = run_job(job, unseen.GeneraliseRun)
    assert {path for when, path in played if when == "teaching"} == train
    assert {path for when, path in played if when == "evaluation"} == test
    assert changed and all(when == "teaching" for when, _, _ in changed)
    assert [(left, sorted(levels)) for left, levels, _ in folds] == [("01-direct", ["02-tower~1"]),
                                                                      ("02-tower", ["01-direct~1"])]
    taught = sum(1 for s in result.shots if s["phase"] in ("teach", "darwin"))
    assert sum(n for _, _, n in folds) == taught  # each case (demonstration or trial) is in one fold


def test_a_bad_spec_is_refused_up_front_with_its_place(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    good = (Path(protocol.__file__).parent / "specs" / "participant-3.xml").read_text()
    bad.write_text(good.replace("<extract>/state/@score</extract>", "<extract>/state/@scor</extract>"))
    line = next(i for i, ln in enumerate(bad.read_text().splitlines(), 1) if "@scor<" in ln)
    for command in ("generalise", "table1"):
        out = tmp_path / command
        assert main(["bench", command, "--levels", LEVELS[0], "--seeds", "1", "--spec", str(bad),
                     "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"{bad}:{line}:" in err and "feature 'score': extracts nothing" in err
        assert not out.exists()  # refused before anything ran
    broken = tmp_path / "broken.xml"
    broken.write_text(good.replace("</taskSpec>", ""))
    assert main(["bench", "generalise", "--levels", LEVELS[0], "--spec", str(broken), "--out", str(tmp_path)]) == 2
    assert f"{broken}:" in capsys.readouterr().err


def test_tuning_levels_and_several_specs_and_the_cache(tmp_path):
    """A run on the tuning levels is a tuning run; several specs run side by side; a second run finds
    its variants, searches and teacher rounds in the cache, makes nothing new and gives the same numbers."""
    specs = [str(Path(protocol.__file__).parent / "specs" / f"participant-{n}.xml") for n in (2, 3)]
    args = ["--levels", *TUNING_LEVELS, *TINY, "--queries", "1", "--strategies", "knn", "--spec", *specs,
            "--cache", str(tmp_path / "cache")]
    code, first, err = cli_json([*args, "--out", str(tmp_path / "a")])
    assert code == 0, err
    assert first["run"]["tuning_run"] is True
    assert set(first["unseen_variants"]["best-outcome"]["1"]) == {"knn@participant-2", "knn@participant-3"}
    assert "**A tuning run**" in (tmp_path / "a" / "report.md").read_text()
    cached = sorted(p for p in (tmp_path / "cache").rglob("*") if p.is_file())
    stamps = [p.stat().st_mtime_ns for p in cached]
    code, second, err = cli_json([*args, "--out", str(tmp_path / "b")])
    assert code == 0, err
    assert sorted(p for p in (tmp_path / "cache").rglob("*") if p.is_file()) == cached
    assert [p.stat().st_mtime_ns for p in cached] == stamps
    for key in ("unseen_variants", "unseen_levels", "oracle", "teacher", "demonstrations"):
        assert second[key] == first[key]
    # a tuning level among evaluation levels is refused
    code, _, err = cli_json(["--levels", TUNING_LEVELS[0], LEVELS[0], *TINY, "--out", str(tmp_path / "c")])
    assert code == 2 and "overlap the tuning levels" in err


def test_real_science_birds_levels_and_a_level_without_variants(shared_dir, tmp_path):
    real = shared_dir / "levels" / "sciencebirds"
    levels = [real / "lucasnfe__science-birds" / "level-1.xml", real / "phy-q__benchmark" / "1_1_1_1.xml",
              real / "phy-q__benchmark" / "3_5_5_1.xml"]
    code, summary, err = cli_json(["--levels", *map(str, levels), *TINY, "--queries", "1", "--strategies", "knn",
                                   "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache")])
    assert code == 0, err
    files = summary["run"]["variant_files"]
    assert files["3_5_5_1"]["train"] == [] and "no shot from the start hurts pig2" in files["3_5_5_1"]["notes"][0]
    assert summary["run"]["levels"] == [str(p) for p in levels[:2]]
    assert summary["unseen_levels"]["weighted-mean"]["1"]["knn"]["n"] == 2
    assert "3_5_5_1 gives no variants" in (tmp_path / "out" / "report.md").read_text()
