"""Feature specs given to the bench (`--spec FILE...` of `table1` and `generalise`): read and checked up
front, against the schema, the metric registry and real packets of the first level (a state packet at
its start, a touch and the shot result), so a bad spec is refused with its `FILE:LINE:COL` before any job
starts, not deep inside a worker. The participants' specs of the paper's Fig. 6 ship in `bench/specs/`.
"""
from __future__ import annotations

from pathlib import Path

from bench.protocol import fire
from learner.spec import check_spec, parse_spec
from web_tablet.level import load_level
from web_tablet.tablet import Tablet

SPECS_DIR = Path(__file__).resolve().parent  # the participants' specs, participant-N.xml


def sample_packets(level_path) -> list[tuple[str, str]]:
    """(name, packet) of a state packet at the level's start, the touch packet of a shot from there and
    its shot-result packet: what a spec must extract its features and outcome from."""
    tablet = Tablet(load_level(level_path))
    state = tablet.state_packet()
    touch, result = fire(tablet, 30.0, 0.9, "teacher")
    return [("state packet", state), ("touch packet", touch.packet), ("shot-result packet", result)]


def load_specs(paths, level_path) -> list[tuple[str, str]]:
    """(name, XML) of each spec file, named by its stem; `ValueError` listing every problem of every
    bad spec as `FILE:LINE:COL: message` (or why a file cannot be read, or two specs share a name)."""
    samples = sample_packets(level_path)
    specs, problems = [], []
    for p in map(Path, paths):
        try:
            data = p.read_bytes()
        except OSError as e:
            problems.append(f"{p}: cannot read the spec: {e.strerror or e}")
            continue
        found = check_spec(data, str(p), samples)
        if found:
            problems += found
            continue
        parse_spec(data, str(p))
        specs.append((p.stem, data.decode("utf-8")))
    names = [n for n, _ in specs]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        problems.append(f"two specs are named {', '.join(clash)} (their file names): rename one")
    if problems:
        raise ValueError("bad --spec:\n" + "\n".join(problems))
    return specs


def learner_name(strategy: str, spec_name: str, several: bool) -> str:
    """A learner's name in tables: the strategy, or strategy@spec when several specs run side by side."""
    return f"{strategy}@{spec_name}" if several else strategy
