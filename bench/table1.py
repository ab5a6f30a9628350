"""`teachpad bench table1`: the paper's experiment rerun with simulated teachers. Every (teacher,
strategy, seed) is one job (bench.protocol.run_job) run in parallel; the results become Table I, the
demonstrations each strategy needed, and a report with plots (bench.report)."""
from __future__ import annotations

import json
import pickle
import shlex
import sys
import time
from pathlib import Path

from bench import results as R
from bench.learners import DEFAULT_STRATEGIES, STRATEGIES
from bench.specs import learner_name, load_specs
from bench.pool import run_jobs
from bench.progress import ProgressBar
from bench.protocol import REACH_BUDGET_S, run_task, task_label
from bench.speed import machine
from bench.tuning import TUNING_LEVELS, TUNING_NOTE, check_readable, check_separate, level_files, tuned_parameters

SCATTER_STRATEGIES = ("adaptive", "knn")  # Fig. 8 compares Robot A and Robot B
RAW_RESULTS = "results.pickle"  # every JobResult and the run's metadata, for further analysis


def make_jobs(levels: list[str], teacher: str, seeds: int, strategies: list[str], queries: int,
              cap: int, params: dict, specs: list[tuple[str, str]] | None = None, job=R.Job, **fields) -> list:
    """One job per (seed, spec, strategy); `params[spec name]` are the tuned parameters for that spec."""
    specs = specs or [("", "")]
    return [job(teacher=teacher, strategy=s, seed=seed, levels=tuple(levels), queries_per_level=queries,
                round_cap=cap, scatter=(seed == 0 and s in SCATTER_STRATEGIES and n == 0),
                params=params.get(name, {}), spec=xml, spec_name=name,
                name=learner_name(s, name, len(specs) > 1), **fields)
            for seed in range(seeds) for n, (name, xml) in enumerate(specs) for s in strategies]


def tune(strategies: list[str], tuning_levels: list[str], teacher: str, specs) -> dict:
    """{spec name: the parameters tuned for it on the tuning levels} (only the `ask` learner has any)."""
    if "ask" not in strategies:
        return {}
    return {name: tuned_parameters(tuning_levels, teacher, spec_xml=xml) for name, xml in specs or [("", "")]}


def run(levels: list[str], teacher: str = "skilled", seeds: int = 5, out: Path | None = None,
        strategies: list[str] | None = None, queries: int = 4, cap: int = 8, workers: int | None = None,
        dask_address: str | None = None, tuning_levels: list[str] | None = None,
        command: str = "", progress: bool = True, oracle: bool = True,
        specs: list[tuple[str, str]] | None = None) -> dict:
    """Run the experiment and write the report into `out` (if given); return the summary. `oracle`:
    also play the oracle from every query state, as the upper limit. `specs`: (name, XML) of each
    feature spec to run (`bench.specs.load_specs`; default: the default spec)."""
    from bench.report import write_report  # here, not at import: the CLI starts without matplotlib

    t0 = time.perf_counter()
    strategies = list(strategies or DEFAULT_STRATEGIES)
    tuning_levels = list(TUNING_LEVELS if tuning_levels is None else tuning_levels)
    check_readable(levels + tuning_levels)
    check_separate(levels, tuning_levels)
    params = tune(strategies, tuning_levels, teacher, specs)
    jobs = make_jobs(levels, teacher, seeds, strategies, queries, cap, params, specs)
    oracle_tasks = [(p, i, queries) for i, p in enumerate(levels)] if oracle else []
    bar = ProgressBar(len(jobs) + len(oracle_tasks), "table1") if progress else None
    finished = run_jobs(run_task, oracle_tasks + jobs, workers=workers, dask_address=dask_address,
                        progress=bar, label=task_label)
    if bar:
        bar.close()
    oracle_scores = [q for per_level in finished[:len(oracle_tasks)] for q in per_level]
    done = finished[len(oracle_tasks):]
    seconds = time.perf_counter() - t0
    meta = {"teacher": teacher, "seeds": seeds, "seed_list": list(range(seeds)), "command": command,
            "seconds": seconds, "machine": machine_text(), "levels": levels,
            "level_names": list(dict.fromkeys(a for r in done for a in r.demonstrations)),
            "tuning_levels": tuning_levels, "tuning_note": tuning_note(params), "specs": spec_names(specs),
            "queries": queries, "reach": reach_text(done), "oracle": R.mean_sd(q["log_score"] for q in oracle_scores)}
    summary = summarise(done, meta)
    if out is not None:
        summary["files"] = save_run(Path(out), done, meta, write_report)
    return summary


def save_run(out: Path, done: list[R.JobResult], meta: dict, write_report) -> dict:
    """`results.pickle` (first, so a run is never lost to a report error), then the report; the paths."""
    out.mkdir(parents=True, exist_ok=True)
    with (out / RAW_RESULTS).open("wb") as f:
        pickle.dump({"results": done, "meta": meta}, f)
    return {k: str(v) for k, v in write_report(out, done, meta).items()}


def tuning_note(params: dict) -> str:
    return " ".join((f"With spec {name}: " if name else "") + TUNING_NOTE.format(**p) for name, p in params.items())


def spec_names(specs) -> list[str]:
    return [name for name, _ in specs] if specs else []


def summarise(done: list[R.JobResult], meta: dict) -> dict:
    return {"teacher": meta["teacher"], "seeds": meta["seeds"], "seconds": round(meta["seconds"], 1),
            "levels": meta["levels"], "tuning_levels": meta["tuning_levels"],
            "table1": R.table1(done), "teacher_performance": R.teacher_summary(done),
            "oracle_at_queries": meta["oracle"], "diagnostics": R.diagnostics_summary(done),
            "paired_vs_knn": R.paired_differences(done),
            "demonstrations": R.demonstrations_summary(done), "weights": R.weights_summary(done)}


def jsonable(obj):
    """The summary for JSON: every (mean, sd, n) triple as {"mean", "sd", "n"}, keys as strings."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, tuple) and len(obj) == 3 and isinstance(obj[2], int):
        return {"mean": obj[0], "sd": obj[1], "n": obj[2]}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    return obj


def machine_text() -> str:
    m = machine()
    return (f"{m['cpus']} CPUs ({m['processor']}), {m['memory_gb']} GB, {m['platform']}, Python {m['python']}; "
            f"load average {m['load_1min']} at the end")


def reach_text(done: list[R.JobResult]) -> str:
    gaps = [r.reach_gap_mm for r in done if r.reach_gap_mm == r.reach_gap_mm]
    planned, skipped = sum(r.reach_planned for r in done), sum(r.reach_skipped for r in done)
    if not planned:
        return "No touch was planned with Darwin's arm."
    text = (f"{planned} of Darwin's touches were planned with his arm (`robot.gesture.plan_touch`); the worst "
            f"fingertip gap to the screen point was {max(gaps):.2f} mm.")
    if skipped:
        text += (f" {skipped} touches were not planned: a job stops planning once it has spent "
                 f"{REACH_BUDGET_S:.0f} s on it.")
    return text


def add_parser(bsub) -> None:
    p = bsub.add_parser("table1", help="the paper's Table I and demonstrations needed, with simulated teachers")
    p.add_argument("--levels", nargs="+", metavar="PATH", help="level files or folders (default: bundled levels)")
    p.add_argument("--teacher", choices=("novice", "skilled"), default="skilled")
    p.add_argument("--seeds", type=int, default=5, help="teaching runs per strategy (seeds 0..N-1)")
    p.add_argument("--out", type=Path, default=Path("logs/bench-table1"), help="report folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--strategies", nargs="+", choices=STRATEGIES,
                   help=f"default: {' '.join(DEFAULT_STRATEGIES)} (the ablations adaptive-copy, knn-adapt on request)")
    p.add_argument("--queries", type=int, default=4, help="Table I query states per level")
    p.add_argument("--cap", type=int, default=8, help="most teaching rounds per level")
    p.add_argument("--workers", type=int, help="local processes (default: one per CPU)")
    p.add_argument("--dask", metavar="ADDRESS", help="run the jobs on this Dask scheduler instead")
    p.add_argument("--tuning-levels", nargs="*", metavar="PATH",
                   help="levels used only to tune parameters (default: bench/levels/tuning-*)")
    add_spec_argument(p)
    p.set_defaults(func=_cli)


def add_spec_argument(p) -> None:
    p.add_argument("--spec", nargs="+", metavar="FILE",
                   help="feature specs to run side by side (default: the default spec); "
                        "e.g. bench/specs/participant-*.xml")


def _cli(args) -> int:
    try:
        levels = level_files(args.levels) if args.levels else level_files(None)
        tuning = level_files(args.tuning_levels) if args.tuning_levels else None
        if args.seeds < 1 or args.queries < 1 or args.cap < 1:
            raise ValueError("--seeds, --queries and --cap must be at least 1")
        check_readable(levels)
        specs = load_specs(args.spec, levels[0]) if args.spec else None
        summary = run(levels, args.teacher, args.seeds, args.out, args.strategies, args.queries, args.cap,
                      args.workers, args.dask, tuning, command="teachpad " + shlex.join(sys.argv[1:]),
                      progress=not args.json, specs=specs)
    except ValueError as e:
        print(f"teachpad bench table1: {e}", file=sys.stderr)
        return 2
    return print_done("table1", summary, args.json, summary["seconds"])


def print_done(command: str, summary: dict, as_json: bool, seconds: float) -> int:
    """The summary as JSON, or where the report went; exit code 0."""
    if as_json:
        print(json.dumps(jsonable(summary), indent=1))
    else:
        print(f"{command}: {seconds:.0f} s; report in {summary['files']['report']}")
    return 0
