"""`teachpad bench generalise`: Darwin taught on some variants of each level, scored on states he was never
shown: other variants of the same levels, and levels left out of teaching (`bench.unseen`). Every
(teacher, spec, strategy, seed) is one job, run in parallel with the oracle's searches; the results
become the unseen-variant and unseen-level tables, the demonstrations each learner needed, and a report
with plots (`bench.generalise_report`)."""
from __future__ import annotations

import resource
import shlex
import sys
import time
from pathlib import Path

from bench import results as R
from bench.cache import DEFAULT_DIR, code_digest, file_digest
from bench.learners import STRATEGIES
from bench.pool import run_jobs
from bench.progress import ProgressBar
from bench.specs import load_specs
from bench.table1 import (add_spec_argument, machine_text, make_jobs, print_done, reach_text, save_run,
                          spec_names, tune, tuning_note)
from bench.tuning import TUNING_LEVELS, check_readable, check_separate, level_files
from bench.unseen import PROTOCOLS, GeneraliseJob, OracleTask, VariantTask, run_task, task_label

VARIANTS, TEST_VARIANTS, QUERIES = 3, 2, 2  # defaults: taught and tested variants per level, states per variant
DEFAULT_STRATEGIES = ("adaptive", "knn", "random")  # the paper's robots A, B, C; --strategies adds the rest


def cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the pool's workers), user and system; a
    Dask cluster's workers are not counted."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def is_tuning_run(levels: list[str], tuning: list[str]) -> bool:
    """Whether every level is a tuning level (a run to tune on); refuses a mix of both kinds."""
    tuned = {file_digest(p) for p in tuning}
    inside = [file_digest(p) in tuned for p in levels]
    if all(inside):
        return True
    if any(inside):
        check_separate(levels, tuning)  # raises, naming the overlap
    return False


def _phase(fn, tasks, title, workers, dask_address, progress):
    bar = ProgressBar(len(tasks), title) if progress and tasks else None
    try:
        return run_jobs(fn, tasks, workers=workers, dask_address=dask_address, progress=bar, label=task_label)
    finally:
        if bar:
            bar.close()


def run(levels: list[str], teacher: str = "skilled", seeds: int = 5, out: Path | None = None,
        strategies: list[str] | None = None, variants: int = VARIANTS, test_variants: int = TEST_VARIANTS,
        queries: int = QUERIES, cap: int = 8, workers: int | None = None, dask_address: str | None = None,
        tuning_levels: list[str] | None = None, cache_dir=DEFAULT_DIR, command: str = "",
        progress: bool = True, specs: list[tuple[str, str]] | None = None) -> dict:
    """Make (or find in the cache) the variants, run every job and the oracle, and write the report into
    `out` (if given); return the summary."""
    from bench.generalise_report import write_report  # here, not at import: the CLI starts without matplotlib

    t0, cpu0 = time.perf_counter(), cpu_seconds()
    code_digest()  # read once here: the pool's workers inherit it, so every entry of this run has one key
    strategies = list(strategies or DEFAULT_STRATEGIES)
    tuning_levels = list(TUNING_LEVELS if tuning_levels is None else tuning_levels)
    check_readable(levels + tuning_levels)
    tuning_run = is_tuning_run(levels, tuning_levels)
    cache = str(cache_dir)
    sets = _phase(run_task, [VariantTask(p, variants, test_variants, cache) for p in levels], "variants",
                  workers, dask_address, progress)
    usable = [s for s in sets if s.usable]
    if not usable:
        raise ValueError("no level gives the variants needed: " + "; ".join(n for s in sets for n in s.notes))
    params = tune(strategies, tuning_levels, teacher, specs)
    jobs = make_jobs([s.level for s in usable], teacher, seeds, strategies, queries, cap, params, specs,
                     job=GeneraliseJob, train=tuple(s.train for s in usable), test=tuple(s.test for s in usable),
                     cache=cache)
    # every job replays the teacher's rounds of its seed from the cache: one job per seed goes first
    firsts = {j.seed: id(j) for j in reversed(jobs)}
    jobs.sort(key=lambda j: (firsts[j.seed] != id(j), j.seed))
    oracle_tasks = [OracleTask(f, i, queries, cache) for i, s in enumerate(usable) for f in s.test]
    finished = _phase(run_task, oracle_tasks + jobs, "generalise", workers, dask_address, progress)
    oracle = [q["log_score"] for per_variant in finished[:len(oracle_tasks)] for q in per_variant]
    done = finished[len(oracle_tasks):]
    meta = {"teacher": teacher, "seeds": seeds, "seed_list": list(range(seeds)), "command": command,
            "seconds": time.perf_counter() - t0, "cpu_seconds": cpu_seconds() - cpu0,
            "cpu_counts": "this process only, not the Dask cluster's workers" if dask_address
            else "this process and its workers", "machine": machine_text(), "levels": [s.level for s in usable],
            "variant_sets": sets, "tuning_levels": tuning_levels, "tuning_run": tuning_run,
            "tuning_note": tuning_note(params), "specs": spec_names(specs), "variants": variants,
            "test_variants": test_variants, "queries": queries, "cap": cap, "reach": reach_text(done),
            "oracle": R.mean_sd(oracle), "cache": cache}
    summary = summarise(done, meta)
    if out is not None:
        summary["files"] = save_run(Path(out), done, meta, write_report)
    return summary


def summarise(done: list[R.JobResult], meta: dict) -> dict:
    """The documented `--json` shape (every cell {"mean", "sd", "n"}), then the paired differences, the
    spread between seeds and what the run was."""
    demos = R.demonstrations_summary(done)
    return {
        "unseen_variants": R.table1(done, "unseen_variants")["all"],
        "unseen_levels": R.table1(done, "unseen_levels")["all"],
        "oracle": meta["oracle"],
        "teacher": R.teacher_summary(done, "unseen_variants")["teacher"],
        "demonstrations": {s: {"total": d["total"], "per_level": d["per_level"]} for s, d in demos.items()},
        "paired_vs_knn": {p: {reuse: {k: {s: dict(zip(("mean", "sd", "n", "wins"), v)) for s, v in by_s.items()}
                                      for k, by_s in by_k.items()}
                              for reuse, by_k in R.paired_differences(done, protocol=p).items()}
                          for p in PROTOCOLS},
        "seed_means": {p: R.table1(done, p)["seed_means"] for p in PROTOCOLS},
        "run": {"teacher": meta["teacher"], "seeds": meta["seeds"], "seconds": round(meta["seconds"], 1),
                "cpu_seconds": round(meta["cpu_seconds"], 1),
                "variants": meta["variants"], "test_variants": meta["test_variants"], "queries": meta["queries"],
                "levels": meta["levels"], "specs": meta["specs"], "tuning_run": meta["tuning_run"],
                "variant_files": {s.name: {"train": list(s.train), "test": list(s.test), "notes": list(s.notes)}
                                  for s in meta["variant_sets"]}},
    }


def add_parser(bsub) -> None:
    p = bsub.add_parser("generalise", help="Darwin on states he was never shown: unseen variants and levels")
    p.add_argument("--levels", nargs="+", metavar="PATH", help="level files or folders (default: bundled levels)")
    p.add_argument("--variants", type=int, default=VARIANTS, metavar="N",
                   help=f"variants of each level taught (default {VARIANTS})")
    p.add_argument("--test-variants", type=int, default=TEST_VARIANTS, metavar="M",
                   help=f"other variants of each level, only tested (default {TEST_VARIANTS})")
    p.add_argument("--teacher", choices=("novice", "skilled"), default="skilled")
    p.add_argument("--seeds", type=int, default=5, help="teaching runs per learner (seeds 0..S-1)")
    p.add_argument("--strategies", nargs="+", choices=STRATEGIES,
                   help=f"default: {' '.join(DEFAULT_STRATEGIES)} (the paper's robots A, B, C; the ablations "
                        "adaptive-copy, knn-adapt on request)")
    add_spec_argument(p)
    p.add_argument("--out", type=Path, default=Path("logs/bench-generalise"), help="report folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--queries", type=int, default=QUERIES,
                   help=f"states per test variant: its start, then states a few shots in (default {QUERIES})")
    p.add_argument("--cap", type=int, default=8, help="most teaching rounds per variant")
    p.add_argument("--workers", type=int, help="local processes (default: one per CPU)")
    p.add_argument("--dask", metavar="ADDRESS", help="run the jobs on this Dask scheduler instead")
    p.add_argument("--tuning-levels", nargs="*", metavar="PATH",
                   help="levels used only to tune parameters (default: bench/levels/tuning-*); a run whose "
                        "levels are all tuning levels is a tuning run")
    p.add_argument("--cache", type=Path, default=DEFAULT_DIR, metavar="DIR",
                   help=f"where variants and oracle searches are kept between runs (default {DEFAULT_DIR})")
    p.set_defaults(func=_cli)


def _cli(args) -> int:
    try:
        levels = level_files(args.levels) if args.levels else level_files(None)
        tuning = level_files(args.tuning_levels) if args.tuning_levels else None
        if min(args.seeds, args.variants, args.test_variants, args.queries, args.cap) < 1:
            raise ValueError("--seeds, --variants, --test-variants, --queries and --cap must be at least 1")
        check_readable(levels)
        specs = load_specs(args.spec, levels[0]) if args.spec else None
        summary = run(levels, args.teacher, args.seeds, args.out, args.strategies, args.variants,
                      args.test_variants, args.queries, args.cap, args.workers, args.dask, tuning, args.cache,
                      command="teachpad " + shlex.join(sys.argv[1:]), progress=not args.json, specs=specs)
    except ValueError as e:
        print(f"teachpad bench generalise: {e}", file=sys.stderr)
        return 2
    return print_done("generalise", summary, args.json, summary["run"]["seconds"])
