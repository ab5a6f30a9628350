"""`teachpad bench speed`'s own machinery: JSON alone on stdout, and the comparison with an earlier run.
The figures themselves are measured by the benchmark, never asserted here."""
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from app.cli import main
from bench import speed
from bench.speed import Measurement

README_SPEED_TABLE = ("<!-- speed: teachpad bench speed --markdown docs/results/speed.json -->", "<!-- end speed -->")

# A section that does what the app's sections do to stdout: a real viser server (which prints its banner
# and "Server stopped" through rich) and a child process that inherits the descriptor.
NOISY_SECTION = textwrap.dedent("""
    import subprocess, sys, viser
    from bench import speed
    from bench.speed import Measurement

    def noisy():
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        server.stop()
        print("a print from the section")
        subprocess.run([sys.executable, "-c", "print('a child process')"], check=True)
        return [Measurement("noisy", "one figure", 2.5, "ms")]

    speed.run(["noisy"], {"noisy": noisy}, as_json=sys.argv[1] == "json")
""")


def _run_noisy(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", NOISY_SECTION, mode], capture_output=True, text=True, timeout=120)


def test_json_output_is_only_json_and_the_banners_go_to_stderr():
    done = _run_noisy("json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)                       # the whole of stdout, nothing before or after
    assert [(m["section"], m["name"], m["value"]) for m in doc["measurements"]] == [("noisy", "one figure", 2.5)]
    assert doc["machine"]["cpus"] >= 1 and "load_1min" in doc["machine"]
    for noise in ("viser", "a print from the section", "a child process"):
        assert noise in done.stderr


def test_text_output_keeps_the_banners_on_stdout():
    done = _run_noisy("text")       # the redirection is for --json only: a person running it sees everything
    assert done.returncode == 0, done.stderr
    assert "a child process" in done.stdout and "one figure" in done.stdout


def _earlier(tmp_path, measurements):
    path = tmp_path / "before.json"
    path.write_text(json.dumps({"machine": {"load_1min": 0.5}, "measurements": measurements}))
    return path


def _sections():
    return {"part": lambda: [Measurement("part", "a time", 3.0, "ms"), Measurement("part", "a rate", 300.0, "x"),
                             Measurement("part", "a new figure", 1.0, "ms")]}


def test_compare_prints_each_figure_beside_the_earlier_one_with_the_ratio(tmp_path):
    before = _earlier(tmp_path, [{"section": "part", "name": "a time", "value": 6.0, "unit": "ms"},
                                 {"section": "part", "name": "a rate", "value": 100.0, "unit": "x"},
                                 {"section": "part", "name": "gone since", "value": 1.0, "unit": "ms"}])
    lines = []
    speed.run(["part"], _sections(), compare=str(before), out=lines.append)
    by_name = {name: next(line for line in lines if name in line) for name in ("a time", "a rate", "a new figure")}
    assert "was 6, ratio 0.5 (better)" in by_name["a time"]          # half the time: better
    assert "was 100, ratio 3 (better)" in by_name["a rate"]          # three times the rate: better
    assert "not in the earlier run" in by_name["a new figure"]
    assert any("compared with" in line and "load_1min=0.5" in line for line in lines)


def test_compare_as_json_carries_before_and_ratio(tmp_path):
    before = _earlier(tmp_path, [{"section": "part", "name": "a time", "value": 2.0, "unit": "ms"}])
    lines = []
    speed.run(["part"], _sections(), as_json=True, compare=str(before), out=lines.append)
    doc = json.loads(lines[-1])
    rows = {m["name"]: m for m in doc["measurements"]}
    assert (rows["a time"]["before"], rows["a time"]["ratio"]) == (2.0, 1.5)
    assert rows["a new figure"]["before"] is None and rows["a new figure"]["ratio"] is None
    assert doc["compared_with"]["file"] == str(before)


@pytest.mark.parametrize("content", ["not json", '{"measurements": [{"value": 1}]}', "[1, 2]"])
def test_compare_refuses_a_file_that_is_not_a_speed_output(tmp_path, capsys, content):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert main(["bench", "speed", "--only", "physics", "--compare", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "not a `teachpad bench speed --json` output" in err


def test_dumps_writes_one_line_per_figure_and_reads_back():
    doc = {"machine": {"cpus": 2, "load_1min": 0.5},
           "measurements": [{"section": "s", "name": f"figure {i}", "value": i / 3, "unit": "ms", "target": "",
                             "note": "", "series": [[0.0, 1.0], [1.0, 2.0]] if i else None} for i in range(3)]}
    text = speed.dumps(doc)
    assert json.loads(text) == doc
    assert [line for line in text.splitlines() if '"section"' in line] == \
        ["  " + json.dumps(m) + ("," if i < 2 else "") for i, m in enumerate(doc["measurements"])]


def test_markdown_lists_the_figures_with_a_goal():
    doc = {"machine": {"cpus": 2, "processor": "P", "python": "3.11", "load_1min": 1.5, "load_1min_end": 2.0,
                       "seconds": 600},
           "measurements": [{"section": "app", "name": "idle CPU", "value": 4.25, "unit": "%", "target": "<= 5 %",
                             "note": "one client"},
                            {"section": "app", "name": "no goal", "value": 1.0, "unit": "ms", "target": "", "note": ""},
                            {"section": "physics", "name": "skipped", "value": None, "unit": "x",
                             "target": ">= 200x", "note": "no levels | here"}]}
    text = speed.markdown(doc)
    assert "load average 1.5 at the start and 2.0 at the end of the 10-minute run" in text
    rows = [line for line in text.splitlines() if line.startswith("| app") or line.startswith("| physics")]
    assert rows == ["| app | idle CPU | 4.25 % | <= 5 % | one client |",
                    "| physics | skipped | not measured | >= 200x | no levels / here |"]


def test_readme_speed_table_is_the_committed_run():
    """The README's speed figures are those of docs/results/speed.json, as `--markdown` renders them."""
    root = Path(__file__).resolve().parent.parent
    readme = (root / "README.md").read_text(encoding="utf-8")
    start, end = README_SPEED_TABLE
    table = readme.split(start, 1)[1].split(end, 1)[0]
    assert table.strip() == speed.markdown(speed.load_results(root / "docs" / "results" / "speed.json", raw=True)).strip()
