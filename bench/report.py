"""Writing a Table I run to disk: a Markdown report with the tables, a CSV of every shot, and PNG plots
(learning curves, the learned weights as the paper's Fig. 7, a retrieval scatter as its Fig. 8)."""
from __future__ import annotations

import csv
import os
import shlex
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bench import results as R  # noqa: E402
from bench.speed_physics import shared_levels_dir  # noqa: E402

SHOT_COLUMNS = ("teacher", "strategy", "spec", "seed", "phase", "protocol", "level", "round", "shot", "query", "k",
                "reuse", "source", "kind", "angle", "power", "score_gained", "level_score", "won", "log_score",
                "demonstrations_so_far", "confidence", "asked", "reach_gap_mm")
PAPER_LABEL = {"adaptive": "A (adaptive)", "knn": "B (kNN)", "random": "C (random)"}  # the paper's robots
PAPER_DEMONSTRATIONS = {"adaptive": 21.17, "knn": 29.17, "random": 24.15}  # its means, k = 4 (33 participants)


def shown(path: str) -> str:
    """A level path as the report shows it: relative to the working directory when inside it, else relative
    to the shared levels folder (the real Science Birds levels) when inside that, else as given."""
    rel = os.path.relpath(path)
    if not rel.startswith(".."):
        return rel
    return in_shared(path) or path


def in_shared(path: str) -> str | None:
    """`path` relative to the shared levels folder (e.g. `sciencebirds/<repo>/level-3.xml`), or None."""
    root = shared_levels_dir()
    if root is None:
        return None
    rel = os.path.relpath(os.path.abspath(path), root.parent)
    return None if rel.startswith("..") else rel


def shown_command(command: str) -> str:
    """The command line with every file argument shown as `shown` shows level paths."""
    return shlex.join(shown(t) if os.path.isfile(t) else t for t in shlex.split(command))


def spec_text(meta: dict) -> str:
    names = meta.get("specs") or []
    return ", ".join(f"`{n}`" for n in names) if names else "the default spec (`web_tablet/default_spec.xml`)"


def fmt(ms: tuple) -> str:
    mean, sd, n = ms
    return "–" if n == 0 else f"{mean:.2f} ± {sd:.2f}"


def write_csv(path: Path, results: list[R.JobResult]) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SHOT_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in results:
            for s in r.shots:
                w.writerow({"teacher": r.job.teacher, "strategy": r.job.strategy, "spec": r.job.spec_name,
                            "seed": r.job.seed, **s})


def strategies_in(results) -> list[str]:
    """The learners of a run (strategies, or strategy@spec with several specs), in job order."""
    return list(dict.fromkeys(r.job.learner for r in results))


def plot_learning_curves(path: Path, results: list[R.JobResult]) -> None:
    """Darwin's level score (log) against the demonstrations given on that level, one panel per level,
    mean over seeds; a run that stopped carries its last score forward."""
    levels = list(dict.fromkeys(a["level"] for r in results for a in r.attempts))
    fig, axes = plt.subplots(1, max(1, len(levels)), figsize=(4.2 * max(1, len(levels)), 3.6), squeeze=False,
                             sharey=True)
    axes[0][0].set_ylim(0, 5.2)  # one scale for every level: log10(1 + score) of a level stays below 5
    for ax, level in zip(axes[0], levels):
        for strategy in strategies_in(results):
            curves = []
            for r in results:
                if r.job.learner != strategy:
                    continue
                pts = [(a["demonstrations"], a["log_score"]) for a in r.attempts if a["level"] == level]
                if pts:
                    curves.append(pts)
            if not curves:
                continue
            top = max(p[-1][0] for p in curves)
            xs = np.arange(0, top + 1)
            ys = np.full((len(curves), xs.size), np.nan)
            for i, pts in enumerate(curves):
                for j, x in enumerate(xs):
                    before = [y for d, y in pts if d <= x]
                    ys[i, j] = before[-1] if before else np.nan
            counts = (~np.isnan(ys)).sum(axis=0)
            mean = np.where(counts > 0, np.nansum(ys, axis=0) / np.maximum(counts, 1), np.nan)
            ax.plot(xs, mean, marker=".", label=PAPER_LABEL.get(strategy, strategy))
        ax.set_title(level, fontsize=9)
        ax.set_xlabel("demonstrations on this level")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("Darwin's level score, log10(1+s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=max(1, len(labels)), fontsize=8)
    fig.suptitle("Learning curves: Darwin's attempts against demonstrations given (mean over seeds)", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_weights(path: Path, results: list[R.JobResult]) -> None:
    """The learned retrieval weights per feature (normalised to sum 1), mean and sd over seeds: Fig. 7."""
    summary = R.weights_summary(results)
    strategies = [s for s in strategies_in(results) if s in summary and s.split("@")[0] not in ("knn", "random")]
    features = list(dict.fromkeys(f for s in strategies for f in summary[s]))
    fig, ax = plt.subplots(figsize=(max(5, 1.3 * len(features) + 2), 3.6))
    width = 0.8 / max(1, len(strategies))
    for i, s in enumerate(strategies):
        means = [summary[s].get(f, (0, 0, 0))[0] for f in features]
        sds = [summary[s].get(f, (0, 0, 0))[1] for f in features]
        below = np.minimum(sds, means)  # weights are never negative: the bar does not go below 0
        ax.bar(np.arange(len(features)) + i * width, means, width, yerr=[below, sds], capsize=2,
               label=PAPER_LABEL.get(s, s))
    if features:
        ax.axhline(1 / len(features), color="grey", lw=0.8, ls="--", label="equal (kNN)")
    ax.set_xticks(np.arange(len(features)) + 0.4 - width / 2)
    ax.set_xticklabels(features, rotation=20, fontsize=8)
    ax.set_ylabel("weight (sum 1)")
    ax.set_title("Learned retrieval weights after teaching (Fig. 7), mean ± sd over seeds", fontsize=10)
    if strategies:
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "no strategy with learned weights in this run", ha="center", transform=ax.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_scatter(path: Path, results: list[R.JobResult]) -> None:
    """For one query state: each case's distance to the query under the strategy's metric against the
    log score its solution earns when played there; the k retrieved cases as red crosses (Fig. 8)."""
    runs = [r for r in results if r.scatter]
    fig, axes = plt.subplots(1, max(1, len(runs)), figsize=(4.2 * max(1, len(runs)), 3.6), squeeze=False)
    for ax, r in zip(axes[0], runs):
        d = np.array([p["distance"] for p in r.scatter])
        y = np.array([p["log_score"] for p in r.scatter])
        picked = np.array([p["retrieved"] for p in r.scatter], dtype=bool)
        ax.scatter(d[~picked], y[~picked], s=14, c="tab:blue", label="cases")
        ax.scatter(d[picked], y[picked], s=60, c="red", marker="x", label=f"retrieved (k={r.job.k_teach})")
        ax.set_title(f"{PAPER_LABEL.get(r.job.learner, r.job.learner)}, seed {r.job.seed}\n"
                     f"query: {r.scatter[0]['query']}", fontsize=9)
        ax.set_xlabel("distance to query")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("its solution's log10(1+score) at the query", fontsize=9)
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def markdown(results: list[R.JobResult], meta: dict) -> str:
    t1 = R.table1(results)
    teacher = R.teacher_summary(results)
    demos = R.demonstrations_summary(results)
    strategies = strategies_in(results)
    lines = [f"# Table I reproduction: {meta['teacher']} teacher, {meta['seeds']} seed(s)", ""]
    lines += [f"Command: `{shown_command(meta['command'])}`  ",
              f"Wall time: {meta['seconds']:.0f} s on {meta['machine']}  ",
              f"Seeds: {', '.join(map(str, meta['seed_list']))}; jobs: {len(results)}  ",
              f"Feature specs: {spec_text(meta)}", "",
              "For reference, the paper (33 participants, k = 4): Robot A 4.89 ± 0.86, Robot B 3.96 ± 1.46, "
              "Robot C 2.85 ± 0.84; demonstrations "
              + ", ".join(f"{PAPER_LABEL[s][0]} {n:.2f}" for s, n in PAPER_DEMONSTRATIONS.items()) + ".", ""]
    lines += ["## Levels", "", "Evaluation levels (taught in this order; Table I query states come from these):", ""]
    lines += [f"- `{shown(p)}`" for p in meta["levels"]]
    if any(shown(p) == in_shared(p) for p in meta["levels"]):
        lines += ["", "Levels not in this repository are shown (here and in the command) relative to the shared "
                  "levels folder, `$TEACHPAD_SHARED/levels` or `../shared/levels` beside the repository."]
    lines += ["", "Tuning levels (used only to choose the parameters listed; never evaluated here):", ""]
    lines += [f"- `{shown(p)}`" for p in meta["tuning_levels"]] or ["- none"]
    lines += ["", meta.get("tuning_note", ""), ""]
    lines += ["## Table I: mean log10(1 + score) of the retrieved and adapted solution", "",
              f"Each cell: mean ± sd over every (seed, query state) evaluation; {meta['queries']} query states "
              "per level (the level start and states a few shots in, fixed and seeded). "
              "The strategy's own teaching used k = 4.", ""]
    for reuse, by_k in t1["all"].items():
        lines += [f"### Reuse: {reuse}", "", "| k | " + " | ".join(PAPER_LABEL.get(s, s) for s in strategies) + " |",
                  "|---|" + "---|" * len(strategies)]
        for k in sorted(by_k):
            lines.append(f"| {k} | " + " | ".join(fmt(by_k[k].get(s, (0, 0, 0))) for s in strategies) + " |")
        sm = t1["seed_means"][reuse]
        k4 = 4 if 4 in sm else sorted(sm)[0]
        lines += ["", f"Spread between teaching runs at k = {k4} (mean ± sd of per-seed means): "
                  + "; ".join(f"{s} {fmt(sm[k4].get(s, (0, 0, 0)))}" for s in strategies), ""]
    paired = R.paired_differences(results)
    others = [s for s in strategies if s != "knn"]
    if paired:
        lines += ["### Paired by seed: each strategy minus kNN", "",
                  "Per seed, the strategy's mean log score minus kNN's (same teacher, same seed, so the same "
                  "first demonstrations); mean ± sd over seeds, and in how many seeds the strategy did better.", ""]
        for reuse, by_k in paired.items():
            lines += [f"Reuse {reuse}:", ""] + paired_rows(by_k, others) + [""]
    reuse0 = next(iter(t1["all"]), None)
    if reuse0 is not None:
        lines += [f"### Level starts and later states ({reuse0})", "",
                  "Table I split by query state: the level starts (every teacher round begins there, so the "
                  "library holds that very state) and the states a few shots in (reached by seeded novice "
                  "play, which the library may not hold).", "",
                  "| k | states | " + " | ".join(PAPER_LABEL.get(s, s) for s in strategies) + " |",
                  "|---|---|" + "---|" * len(strategies)]
        for k in sorted({1, 4} & set(t1["all"][reuse0])):
            split = R.by_query_kind(results, reuse0, k)
            for kind in ("start", "later"):
                lines.append(f"| {k} | {kind} | " + " | ".join(fmt(split.get(s, {}).get(kind, (0, 0, 0)))
                                                            for s in strategies) + " |")
        lines.append("")
    lines += ["## The teacher's own performance, and the upper limit", "",
              f"The teacher's mean log10(1 + score) over all its demonstrations: {fmt(teacher['teacher'])}. "
              "Robot minus teacher, per run (k = 4, first reuse method): "
              + "; ".join(f"{s} {fmt(v)}" for s, v in teacher["robot_minus_teacher"].items()) + ".", "",
              f"The oracle (a grid search by simulation, never a participant) from the same query states: "
              f"{fmt(meta['oracle'])}.", ""]
    lines += ["## Demonstrations needed (H2)", "",
              "| strategy | demonstrations, all levels | " + " | ".join(f"`{lv}`" for lv in meta["level_names"])
              + " | why teaching stopped (levels) |",
              "|---|---|" + "---|" * len(meta["level_names"]) + "---|"]
    lines += demonstration_rows(demos, strategies, meta["level_names"])
    lines += ["", "Demonstrations Darwin asked for (the `ask` learner) count as demonstrations.", ""]
    lines += ["## What the weighting changed", "",
              "Measured on each run's own final library, over its Table I retrievals: how often the k cases "
              "retrieved are as near under equal weights as kNN's own k (the weighting changed nothing but "
              "ties); how often a query state has an exact match (distance 0) in the library; and the "
              "shrinkage the final weight fit chose (cross-validated; equal weights = plain kNN).", ""]
    lines += weighting_rows(results, strategies)
    cv = R.cv_summary(results)
    if cv:
        lines += ["", "F1's cross-validated held-out retrieval error (solution distance to the retrieved "
                  "case, on the teacher's own cases) per shrinkage λ, refitted on each run's final library "
                  "(mean ± sd over runs); λ = inf is plain equal weights. The adaptive learner picks the most "
                  "shrunk λ within one standard error of the best.", "",
                  "| " + " | ".join("inf" if lam == float("inf") else f"λ = {lam:g}" for lam in cv) + " |",
                  "|" + "---|" * len(cv), "| " + " | ".join(f"{m:.4f} ± {sd:.4f}" for m, sd, _ in cv.values()) + " |"]
    found = findings(t1, demos, R.diagnostics_summary(results), paired)
    lines += ["", "## Findings", ""] + [f"- {x}" for x in found] + [""]
    if meta.get("reach"):
        lines += ["## Darwin's reach", "", meta["reach"], ""]
    lines += ["## Files", "", "- `shots.csv`: every shot fired (teaching, Darwin's attempts, help, Table I queries)",
              "- `learning_curves.png`, `weights.png` (Fig. 7), `retrieval_scatter.png` (Fig. 8)", ""]
    return "\n".join(lines)


def paired_rows(by_k: dict, learners: list[str], label=None) -> list[str]:
    """A table of paired differences against kNN: rows k, columns learners, cells mean ± sd (wins/seeds)."""
    label = label or (lambda s: PAPER_LABEL.get(s, s))
    lines = ["| k | " + " | ".join(label(s) for s in learners) + " |", "|---|" + "---|" * len(learners)]
    for k in sorted(by_k):
        cells = []
        for s in learners:
            m, sd, n, wins = by_k[k].get(s, (0, 0, 0, 0))
            cells.append("–" if n == 0 else f"{m:+.2f} ± {sd:.2f} ({wins}/{n})")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return lines


def demonstration_rows(demos: dict, learners: list[str], levels: list[str], label=None) -> list[str]:
    """Rows of the demonstrations table: each learner's total, per level, and why teaching stopped."""
    label = label or (lambda s: PAPER_LABEL.get(s, s))
    return [f"| {label(s)} | {fmt(demos[s]['total'])} | "
            + " | ".join(fmt(demos[s]["per_level"].get(lv, (0, 0, 0))) for lv in levels)
            + " | " + ", ".join(f"{k} {v}" for k, v in demos[s]["stops"].items()) + " |" for s in learners]


def weighting_rows(results: list[R.JobResult], learners: list[str], label=None) -> list[str]:
    """The table of what each weighting changed against kNN on the same library (`diagnostics_summary`)."""
    label = label or (lambda s: PAPER_LABEL.get(s, s))
    diag = R.diagnostics_summary(results)
    return ["| strategy | same as kNN | exact match | final fit |", "|---|---|---|---|"] + [
        f"| {label(s)} | {diag[s]['same_as_knn']:.0%} | {diag[s]['exact_match']:.0%} | "
        + ", ".join(f"{k} ×{v}" for k, v in sorted(diag[s]["shrinkage"].items())) + " |"
        for s in learners if s in diag]


def findings(t1: dict, demos: dict, diag: dict, paired: dict) -> list[str]:
    """Plain statements computed from the numbers, so the report says what came out."""
    out = []
    for reuse, by_k in t1["all"].items():
        ks = sorted(by_k)
        for other in ("knn", "random"):
            if not all("adaptive" in by_k[k] and other in by_k[k] for k in ks):
                continue
            wins = [k for k in ks if by_k[k]["adaptive"][0] > by_k[k][other][0]]
            gap = np.mean([by_k[k]["adaptive"][0] - by_k[k][other][0] for k in ks])
            out.append(f"{reuse}: adaptive beats {other} at k = {wins or 'none'} of {ks} "
                       f"(mean difference over k {gap:+.2f} log points).")
    for s, d in paired.get("weighted-mean", {}).get(4, {}).items():
        if s != "random":
            out.append(f"weighted-mean, k = 4, paired by seed: {s} minus kNN {d[0]:+.2f} ± {d[1]:.2f}, "
                       f"better in {d[3]} of {d[2]} seeds.")
    if "adaptive" in diag:
        lam = diag["adaptive"]["shrinkage"]
        runs = sum(lam.values())
        out.append(f"The adaptive learner's cross-validated shrinkage chose plain equal weights in "
                   f"{lam.get('equal weights', 0)} of {runs} runs; its Table I retrievals were as near as "
                   f"kNN's under equal weights in {diag['adaptive']['same_as_knn']:.0%} of cases.")
    return out + demonstrations_finding(demos)


def demonstrations_finding(demos: dict) -> list[str]:
    """Adaptive's demonstrations against kNN's, and the paper's, measured the same way."""
    if "adaptive" not in demos or "knn" not in demos:
        return []
    a, b = demos["adaptive"]["total"][0], demos["knn"]["total"][0]
    pa, pb = PAPER_DEMONSTRATIONS["adaptive"], PAPER_DEMONSTRATIONS["knn"]
    return [f"Demonstrations: adaptive {a:.1f} vs kNN {b:.1f}, {fewer_or_more(a, b)} with adaptive "
            f"((kNN - adaptive) / kNN). The paper: {pa:.2f} vs {pb:.2f}, {fewer_or_more(pa, pb)} by the "
            f"same measure; its \"38% less\" is the difference over adaptive's count (kNN was given "
            f"{(pb - pa) / pa:.0%} more)."]


def fewer_or_more(a: float, b: float) -> str:
    """How many fewer (or more) a is than b, as a share of b: "27% fewer"."""
    share = (b - a) / b if b else 0.0
    return f"{abs(share):.0%} {'fewer' if share >= 0 else 'more'}"


def write_report(out_dir: Path, results: list[R.JobResult], meta: dict) -> dict:
    """Write report.md, shots.csv and the PNGs into `out_dir`; return the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"report": out_dir / "report.md", "csv": out_dir / "shots.csv",
             "learning_curves": out_dir / "learning_curves.png", "weights": out_dir / "weights.png",
             "scatter": out_dir / "retrieval_scatter.png"}
    write_csv(paths["csv"], results)
    plot_learning_curves(paths["learning_curves"], results)
    plot_weights(paths["weights"], results)
    plot_scatter(paths["scatter"], results)
    paths["report"].write_text(markdown(results, meta))
    return paths
