"""Which levels the bench may tune on, keeping them apart from the levels it evaluates on (a parameter
chosen on a level set is never reported on that same set), and the one parameter tuned there: the `ask`
learner's help threshold (`tuned_parameters`). The tuning levels ship in
`bench/levels/` (Science Birds files written for this purpose, not among the bundled game levels)."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from bench.protocol import run_job
from bench.results import Job
from web_tablet.level import LevelError, load_level
from web_tablet.levels import bundled_level_paths

LEVELS_DIR = Path(__file__).resolve().parent / "levels"
TUNING_LEVELS: tuple[str, ...] = tuple(str(p) for p in sorted(LEVELS_DIR.glob("tuning-*.xml")))
ASK_QUANTILE = 0.7
TUNING_NOTE = ("Tuned on them: the `ask` learner's help threshold, predicted error > {ask_threshold:.3f} "
               "(the {ask_quantile:.0%} quantile of the adaptive learner's predicted error over "
               "{ask_samples} proposals there).")


def level_files(paths: list[str] | None) -> list[str]:
    """Level files from files and folders (a folder gives its *.xml, sorted, without Science Birds
    `*_solution.xml` companions); the bundled levels in their default order when `paths` is None."""
    if paths is None:
        return [str(p) for p in bundled_level_paths()]
    out: list[str] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += [str(f) for f in sorted(p.glob("*.xml")) if not f.name.endswith("_solution.xml")]
        elif p.is_file():
            out.append(str(p))
        else:
            raise ValueError(f"{p}: no such level file or folder")
    if not out:
        raise ValueError(f"no level files in {', '.join(paths)}")
    return out


def check_readable(paths: list[str]) -> None:
    """Load every level once up front, so a bad file is refused with its place (FILE:LINE: message)
    before any job starts, not deep inside a worker."""
    for p in paths:
        try:
            load_level(p)
        except LevelError as e:
            raise ValueError(str(e)) from None


def _digest(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def check_separate(evaluation: list[str], tuning: list[str]) -> None:
    """Refuse to evaluate on a level that was also used for tuning (same file or same content)."""
    tuned = {_digest(p): p for p in tuning}
    clash = [f"{p} (same as tuning level {tuned[_digest(p)]})" for p in evaluation if _digest(p) in tuned]
    if clash:
        raise ValueError("evaluation levels overlap the tuning levels: " + "; ".join(clash))


def tuned_parameters(tuning_levels: list[str], teacher: str, seed: int = 10_000, spec_xml: str = "") -> dict:
    """The `ask` threshold from an adaptive learner taught on the tuning levels (never the evaluated ones),
    with the given spec (default: the default spec)."""
    if not tuning_levels:
        raise ValueError("the ask learner needs tuning levels to set its threshold (none given)")
    done = run_job(Job(teacher=teacher, strategy="adaptive", seed=seed, levels=tuple(tuning_levels),
                       queries_per_level=1, ks=(4,), reuses=("weighted-mean",), spec=spec_xml))
    conf = [s["confidence"] for s in done.shots if s["phase"] == "darwin"]
    return {"ask_threshold": float(np.quantile(conf, ASK_QUANTILE)), "ask_quantile": ASK_QUANTILE,
            "ask_samples": len(conf)}
