"""Writing a `bench generalise` run to disk as `table1` does: a Markdown report with the tables, a CSV of
every shot, and PNG plots (the log score against k on unseen variants and unseen levels, learning
curves, the learned weights as the paper's Fig. 7, a retrieval scatter at a test state as its Fig. 8)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from bench import results as R
from bench.report import (PAPER_LABEL, demonstration_rows, demonstrations_finding, fmt, plot_learning_curves,
                          paired_rows, plot_scatter, plot_weights, plt, shown, shown_command, spec_text, strategies_in,
                          weighting_rows, write_csv)

TITLES = {"unseen_variants": "Unseen variants (other variants of the levels taught)",
          "unseen_levels": "Unseen levels (each level left out of teaching in turn)"}


def label(learner: str) -> str:
    strategy, _, spec = learner.partition("@")
    return PAPER_LABEL.get(strategy, strategy) + (f" @{spec}" if spec else "")


def plot_generalisation(path: Path, results: list[R.JobResult], meta: dict) -> None:
    """Mean log score against k, one panel per (protocol, reuse method), one line per learner; the
    oracle on the same states dashed."""
    reuses = list(results[0].job.reuses) if results else []
    fig, axes = plt.subplots(2, max(1, len(reuses)), figsize=(5.2 * max(1, len(reuses)), 7.0), squeeze=False,
                             sharey=True)
    for row, protocol in enumerate(("unseen_variants", "unseen_levels")):
        cells = R.table1(results, protocol)["all"]
        for col, reuse in enumerate(reuses):
            ax = axes[row][col]
            by_k = cells.get(reuse, {})
            for learner in strategies_in(results):
                ks = sorted(k for k in by_k if learner in by_k[k])
                if ks:
                    ax.plot(ks, [by_k[k][learner][0] for k in ks], marker=".", label=label(learner))
            if meta["oracle"][2]:
                ax.axhline(meta["oracle"][0], color="black", ls="--", lw=0.8, label="oracle")
            ax.set_title(f"{TITLES[protocol].split(' (')[0]}, {reuse}", fontsize=9)
            ax.set_xlabel("k")
            ax.set_ylim(0, 5.2)
            ax.grid(alpha=0.3)
        axes[row][0].set_ylabel("mean log10(1 + score)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(6, max(1, len(labels))), fontsize=7)
    fig.suptitle("Darwin on states he was never shown (mean over seeds and test states)", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _table(by_k: dict, learners: list[str]) -> list[str]:
    lines = ["| k | " + " | ".join(label(s) for s in learners) + " |", "|---|" + "---|" * len(learners)]
    for k in sorted(by_k):
        lines.append(f"| {k} | " + " | ".join(fmt(by_k[k].get(s, (0, 0, 0))) for s in learners) + " |")
    return lines


def protocol_section(results: list[R.JobResult], protocol: str) -> list[str]:
    learners = strategies_in(results)
    t = R.table1(results, protocol)
    if not t["all"]:
        return [f"## {TITLES[protocol]}", "", "Not measured: only one level was taught.", ""]
    lines = [f"## {TITLES[protocol]}", ""]
    for reuse, by_k in t["all"].items():
        sm = t["seed_means"][reuse]
        k4 = 4 if 4 in sm else sorted(sm)[0]
        lines += [f"### {reuse}: mean log10(1 + score) ± sd over seeds × test states", ""] + _table(by_k, learners)
        lines += ["", f"Spread between teaching runs at k = {k4} (mean ± sd of per-seed means): "
                  + "; ".join(f"{label(s)} {fmt(sm[k4].get(s, (0, 0, 0)))}" for s in learners), ""]
    paired = R.paired_differences(results, protocol=protocol)
    others = [s for s in learners if s.split("@")[0] != "knn"]
    if paired and others:
        lines += ["### Paired by seed: each learner minus kNN with the same spec", "",
                  "Per seed, the learner's mean log score minus kNN's (same teacher, same seed, same spec, so the "
                  "same first demonstrations); mean ± sd over seeds, and in how many seeds the learner did better.", ""]
        for reuse, by_k in paired.items():
            lines += [f"Reuse {reuse}:", ""] + paired_rows(by_k, others, label) + [""]
    reuse0 = next(iter(t["all"]))
    lines += [f"### Test variants' starts and later states ({reuse0})", "",
              "| k | states | " + " | ".join(label(s) for s in learners) + " |", "|---|---|" + "---|" * len(learners)]
    for k in sorted({1, 4} & set(t["all"][reuse0])):
        split = R.by_query_kind(results, reuse0, k, protocol)
        for kind in ("start", "later"):
            lines.append(f"| {k} | {kind} | " + " | ".join(fmt(split.get(s, {}).get(kind, (0, 0, 0)))
                                                        for s in learners) + " |")
    return lines + [""]


def specs_section(results: list[R.JobResult], meta: dict) -> list[str]:
    """Every spec side by side: rows spec, columns strategy, at k = 1 and 4, both protocols."""
    if len(meta["specs"]) < 2:
        return []
    strategies = list(dict.fromkeys(r.job.strategy for r in results))
    lines = ["## The specs side by side", "",
             "Mean log10(1 + score) ± sd over seeds × test states, per spec (rows) and strategy (columns).", ""]
    for protocol in ("unseen_variants", "unseen_levels"):
        cells = R.table1(results, protocol)["all"]
        for reuse, by_k in cells.items():
            for k in sorted({1, 4} & set(by_k)):
                lines += [f"{TITLES[protocol].split(' (')[0]}, {reuse}, k = {k}:", "",
                          "| spec | " + " | ".join(label(s) for s in strategies) + " |",
                          "|---|" + "---|" * len(strategies)]
                for spec in meta["specs"]:
                    lines.append(f"| `{spec}` | " + " | ".join(fmt(by_k[k].get(f"{s}@{spec}", (0, 0, 0)))
                                                             for s in strategies) + " |")
                lines.append("")
    return lines


def levels_section(meta: dict) -> list[str]:
    lines = ["## Levels and their variants", "",
             f"Each level's first {meta['variants']} variants (seed 0, as `teachpad level variants LEVEL --n "
             f"{meta['variants']}` writes them) were taught, its first {meta['test_variants']} variants with seed 1 "
             f"only tested; {meta['queries']} states per test variant (its start, then states a few shots in, "
             "reached by seeded novice play). Levels in teaching order:", "",
             "| level | taught | tested | notes |", "|---|---|---|---|"]
    for s in meta["variant_sets"]:
        notes = "; ".join(s.notes) or ("" if s.usable else "left out")
        lines.append(f"| `{shown(s.level)}` | {len(s.train)} | {len(s.test)} | {notes} |")
    lines += ["", "What moved in each variant (cached in `" + meta["cache"] + "`):", ""]
    for s in meta["variant_sets"]:
        for role, _, moves in s.moves:
            lines.append(f"- `{s.name}`, {role}: " + "; ".join(moves))
    if meta["tuning_run"]:
        lines += ["", "**A tuning run**: every level is a tuning level. Numbers from it choose parameters; they "
                  "are never reported as results."]
    else:
        lines += ["", "Tuning levels (used only to choose the parameters listed; never evaluated here):", ""]
        lines += [f"- `{shown(p)}`" for p in meta["tuning_levels"]] or ["- none"]
    if meta["tuning_note"]:
        lines += ["", meta["tuning_note"]]
    return lines + [""]


def findings(results: list[R.JobResult], meta: dict) -> list[str]:
    """Plain statements computed from the numbers, so the report says what came out."""
    out = []
    for protocol in ("unseen_variants", "unseen_levels"):
        name = TITLES[protocol].split(" (")[0].lower()
        for reuse, by_k in R.paired_differences(results, protocol=protocol).items():
            for learner, (m, sd, n, wins) in sorted(by_k.get(4, {}).items()):
                if learner.split("@")[0] in ("adaptive", "random") and n:
                    out.append(f"{name}, {reuse}, k = 4: {label(learner)} minus kNN {m:+.2f} ± {sd:.2f}, "
                               f"better in {wins} of {n} seeds.")
    t = R.table1(results, "unseen_variants")["all"].get("weighted-mean", {})
    if 1 in t and meta["oracle"][2]:
        best = max(t[1].items(), key=lambda kv: kv[1][0])
        out.append(f"Best learner on unseen variants at k = 1 (weighted-mean): {label(best[0])} {fmt(best[1])}, "
                   f"against the oracle's {fmt(meta['oracle'])} from the same states.")
    return out + demonstrations_finding(R.demonstrations_summary(results))


def markdown(results: list[R.JobResult], meta: dict) -> str:
    learners = strategies_in(results)
    teacher = R.teacher_summary(results, "unseen_variants")
    demos = R.demonstrations_summary(results)
    base_names = list(dict.fromkeys(a for r in results for a in r.demonstrations))
    lines = [f"# Generalisation: {meta['teacher']} teacher, {meta['seeds']} seed(s)", "",
             f"Command: `{shown_command(meta['command'])}`  ",
             f"Wall time: {meta['seconds']:.0f} s, CPU time {meta['cpu_seconds']:.0f} s (this process and its "
             f"workers), on {meta['machine']}  ",
             f"Seeds: {', '.join(map(str, meta['seed_list']))}; jobs: {len(results)}  ",
             f"Feature specs: {spec_text(meta)}", ""]
    lines += levels_section(meta)
    for protocol in ("unseen_variants", "unseen_levels"):
        lines += protocol_section(results, protocol)
    lines += specs_section(results, meta)
    lines += ["## The teacher and the upper limit", "",
              f"The teacher's mean log10(1 + score) over all its demonstrations (on the taught variants): "
              f"{fmt(teacher['teacher'])}. Robot on unseen variants minus teacher, per run (k = 4, first reuse "
              "method): " + "; ".join(f"{label(s)} {fmt(v)}" for s, v in teacher["robot_minus_teacher"].items())
              + ".", "",
              f"The oracle (a search by simulation, never a participant) from the same test states: "
              f"{fmt(meta['oracle'])}.", ""]
    lines += ["## Demonstrations needed (H2)", "",
              "Over all taught variants of a level; the teacher stopped on each variant by the paper's rule.", "",
              "| learner | all levels | " + " | ".join(f"`{lv}`" for lv in base_names) + " | why teaching stopped (variants) |",
              "|---|---|" + "---|" * len(base_names) + "---|"]
    lines += demonstration_rows(demos, learners, base_names, label)
    lines += ["", "## What the weighting changed (unseen variants)", "",
              "How often the k cases retrieved are as near under equal weights as kNN's own k on the same library "
              "(the weighting changed nothing but ties), how often a test state has an exact match in the library, "
              "and the shrinkage the final weight fit chose.", ""]
    lines += weighting_rows(results, learners, label)
    lines += ["", "## Findings", ""] + [f"- {x}" for x in findings(results, meta)] + [""]
    if meta.get("reach"):
        lines += ["## Darwin's reach", "", meta["reach"], ""]
    lines += ["## Files", "", "- `shots.csv`: every shot fired (teaching, Darwin's attempts, test states; "
              "`protocol` tells unseen variants from unseen levels)",
              "- `generalisation.png` (log score against k), `learning_curves.png`, `weights.png` (Fig. 7), "
              "`retrieval_scatter.png` (Fig. 8, at a test state)", ""]
    return "\n".join(lines)


def write_report(out_dir: Path, results: list[R.JobResult], meta: dict) -> dict:
    """Write report.md, shots.csv and the PNGs into `out_dir`; return the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"report": out_dir / "report.md", "csv": out_dir / "shots.csv",
             "generalisation": out_dir / "generalisation.png", "learning_curves": out_dir / "learning_curves.png",
             "weights": out_dir / "weights.png", "scatter": out_dir / "retrieval_scatter.png"}
    write_csv(paths["csv"], results)
    plot_generalisation(paths["generalisation"], results, meta)
    plot_learning_curves(paths["learning_curves"], results)
    plot_weights(paths["weights"], results)
    plot_scatter(paths["scatter"], results)
    paths["report"].write_text(markdown(results, meta))
    return paths
