"""What one bench job (teacher, strategy, seed) produces, and the summaries over many jobs: Table I
(log score of the retrieved and adapted solution per k and strategy), the teacher's own mean, and the
demonstrations each strategy needed (the paper's H2)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def log_score(score: float) -> float:
    """The paper's performance measure: log10(1 + score), so a shot that scores nothing counts 0."""
    return math.log10(1.0 + max(0.0, float(score)))


@dataclass(frozen=True)
class Job:
    """One protocol run: `teacher` teaches a learner using `strategy` over `levels`, seeded by `seed`."""
    teacher: str
    strategy: str
    seed: int
    levels: tuple[str, ...]
    ks: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    reuses: tuple[str, ...] = ("weighted-mean", "best-outcome")
    k_teach: int = 4
    queries_per_level: int = 4
    round_cap: int = 8
    scatter: bool = False  # also compute the Fig. 8 retrieval scatter (costly: one shot per case)
    params: dict = field(default_factory=dict)  # parameters chosen on the tuning levels (bench.learners)
    spec: str = ""  # the feature spec's XML ("": the default spec, web_tablet/default_spec.xml)
    spec_name: str = ""  # its name in reports (the file's stem)
    name: str = ""  # the learner's name in tables ("": the strategy; with several specs, strategy@spec)
    cache: str = ""  # a disk cache folder for the teacher's rounds (bench.cache; "": none)

    @property
    def learner(self) -> str:
        return self.name or self.strategy

    def label(self) -> str:
        return f"{self.teacher}/{self.learner}/seed {self.seed}"


@dataclass
class JobResult:
    job: Job
    shots: list[dict] = field(default_factory=list)  # every shot fired, teaching and evaluation
    attempts: list[dict] = field(default_factory=list)  # Darwin's whole-level attempts while taught
    demonstrations: dict[str, int] = field(default_factory=dict)  # level name -> demonstrations
    stops: dict[str, str] = field(default_factory=dict)  # level name -> why teaching stopped
    queries: list[dict] = field(default_factory=list)  # Table I evaluations: k, reuse, level, query, log_score
    weights: dict[str, float] = field(default_factory=dict)  # feature -> retrieval weight after teaching
    scatter: list[dict] = field(default_factory=list)  # Fig. 8 points
    diagnostics: list[dict] = field(default_factory=list)  # per Table I retrieval: vs kNN on this library
    fit: dict = field(default_factory=dict)  # the final weight fit: shrinkage chosen, fallback, cases
    reach_gap_mm: float = float("nan")  # worst fingertip gap over Darwin's touches, when planned
    reach_planned: int = 0  # Darwin's touches planned with the robot's arm
    reach_skipped: int = 0  # and not planned (the job's planning budget was spent)
    seconds: float = 0.0

    @property
    def teacher_log_scores(self) -> list[float]:
        return [s["log_score"] for s in self.shots if s["phase"] in ("teach", "help")]

    @property
    def total_demonstrations(self) -> int:
        return sum(self.demonstrations.values())


def mean_sd(values) -> tuple[float, float, int]:
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return float("nan"), float("nan"), 0
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0, int(v.size)


def queries_of(result: JobResult, protocol: str | None = None) -> list[dict]:
    """The job's evaluations, or those of one protocol (`bench generalise`: "unseen_variants",
    "unseen_levels")."""
    return [q for q in result.queries if protocol is None or q.get("protocol") == protocol]


def table1(results: list[JobResult], protocol: str | None = None) -> dict:
    """{reuse: {k: {learner: (mean, sd, n)}}} over every (seed, query state) evaluation (of one
    protocol, if given), and the same over per-seed means (the spread between teaching runs)."""
    cells: dict = {}
    seed_means: dict = {}
    for r in results:
        per: dict = {}
        for q in queries_of(r, protocol):
            per.setdefault((q["reuse"], q["k"]), []).append(q["log_score"])
        for (reuse, k), vals in per.items():
            cells.setdefault(reuse, {}).setdefault(k, {}).setdefault(r.job.learner, []).extend(vals)
            seed_means.setdefault(reuse, {}).setdefault(k, {}).setdefault(r.job.learner, []).append(
                float(np.mean(vals)))
    return {"all": _summarise_cells(cells), "seed_means": _summarise_cells(seed_means)}


def _summarise_cells(d: dict) -> dict:
    return {reuse: {k: {s: mean_sd(v) for s, v in by_s.items()} for k, by_s in by_k.items()}
            for reuse, by_k in d.items()}


def teacher_summary(results: list[JobResult], protocol: str | None = None) -> dict:
    """The teacher's own mean log score over all its demonstrations, and the robot-minus-teacher
    difference per run at k = k_teach with the first reuse method (the paper's "robot vs teacher")."""
    demos = [x for r in results for x in r.teacher_log_scores]
    diffs: dict = {}
    for r in results:
        at_k = [q["log_score"] for q in queries_of(r, protocol)
                if q["k"] == r.job.k_teach and q["reuse"] == r.job.reuses[0]]
        if at_k and r.teacher_log_scores:
            diffs.setdefault(r.job.learner, []).append(float(np.mean(at_k) - np.mean(r.teacher_log_scores)))
    return {"teacher": mean_sd(demos), "robot_minus_teacher": {s: mean_sd(v) for s, v in diffs.items()}}


def demonstrations_summary(results: list[JobResult]) -> dict:
    """{strategy: {"total": (mean, sd, n), "per_level": {level: (mean, sd, n)}, "stops": {reason: count}}}."""
    out: dict = {}
    for r in results:
        s = out.setdefault(r.job.learner, {"total": [], "per_level": {}, "stops": {}})
        s["total"].append(r.total_demonstrations)
        for level, n in r.demonstrations.items():
            s["per_level"].setdefault(level, []).append(n)
        for reason in r.stops.values():
            s["stops"][reason] = s["stops"].get(reason, 0) + 1
    return {strategy: {"total": mean_sd(s["total"]),
                       "per_level": {lv: mean_sd(v) for lv, v in s["per_level"].items()},
                       "stops": dict(sorted(s["stops"].items()))}
            for strategy, s in out.items()}


def weights_summary(results: list[JobResult]) -> dict:
    """{strategy: {feature: (mean, sd, n)}} of the retrieval weights, each run's weights scaled to sum 1."""
    out: dict = {}
    for r in results:
        total = sum(r.weights.values())
        if not r.weights or total <= 0:
            continue
        for f, w in r.weights.items():
            out.setdefault(r.job.learner, {}).setdefault(f, []).append(w / total)
    return {s: {f: mean_sd(v) for f, v in by_f.items()} for s, by_f in out.items()}


def diagnostics_summary(results: list[JobResult]) -> dict:
    """Per strategy, what its weighting changed: the share of Table I retrievals whose k cases are as
    near under equal weights as kNN's own on the same library, the share of query states with an exact
    match in the library, and how often each shrinkage was chosen by the final weight fit."""
    out: dict = {}
    for r in results:
        s = out.setdefault(r.job.learner, {"same": [], "exact": [], "shrinkage": {}})
        s["same"] += [d["same_as_knn"] for d in r.diagnostics]
        s["exact"] += [d["exact_match"] for d in r.diagnostics if d["k"] == r.job.ks[0]]
        if r.fit:
            lam = "equal weights" if r.fit["shrinkage"] == float("inf") else f"lambda {r.fit['shrinkage']:g}"
            s["shrinkage"][lam] = s["shrinkage"].get(lam, 0) + 1
    return {k: {"same_as_knn": float(np.mean(v["same"])) if v["same"] else float("nan"),
                "exact_match": float(np.mean(v["exact"])) if v["exact"] else float("nan"),
                "shrinkage": v["shrinkage"]} for k, v in out.items()}


def paired_differences(results: list[JobResult], baseline: str = "knn", protocol: str | None = None) -> dict:
    """{reuse: {k: {learner: (mean, sd, n, wins)}}}: per seed, the learner's mean log score minus the
    baseline strategy's with the same spec (both taught by the same teacher with the same seed, so the
    same first demonstrations), then the mean and sd over seeds and the number of seeds where the
    learner did better."""
    per: dict = {}
    for r in results:
        for q in queries_of(r, protocol):
            key = (r.job.learner, r.job.strategy, r.job.spec_name, r.job.seed, q["reuse"], q["k"])
            per.setdefault(key, []).append(q["log_score"])
    means = {key: float(np.mean(v)) for key, v in per.items()}
    base = {(spec, seed, reuse, k): m for (_, strategy, spec, seed, reuse, k), m in means.items()
            if strategy == baseline}
    out: dict = {}
    for (learner, strategy, spec, seed, reuse, k), m in means.items():
        b = base.get((spec, seed, reuse, k))
        if strategy == baseline or b is None:
            continue
        out.setdefault(reuse, {}).setdefault(k, {}).setdefault(learner, []).append(m - b)
    return {reuse: {k: {s: (*mean_sd(d), int(sum(x > 0 for x in d))) for s, d in by_s.items()}
                    for k, by_s in by_k.items()} for reuse, by_k in out.items()}


def by_query_kind(results: list[JobResult], reuse: str, k: int, protocol: str | None = None) -> dict:
    """{strategy: {"start": (mean, sd, n), "later": (mean, sd, n)}} at one (reuse, k): the level starts,
    where the library holds the very same state, apart from the states a few shots in, where it may not."""
    out: dict = {}
    for r in results:
        for q in queries_of(r, protocol):
            if q["reuse"] == reuse and q["k"] == k:
                kind = "start" if q["query"] == 0 else "later"
                out.setdefault(r.job.learner, {"start": [], "later": []})[kind].append(q["log_score"])
    return {s: {kind: mean_sd(v) for kind, v in d.items()} for s, d in out.items()}


def cv_summary(results: list[JobResult]) -> dict:
    """{shrinkage: (mean, sd, n)} of F1's held-out retrieval error on the final libraries (all runs)."""
    per: dict = {}
    for r in results:
        for lam, err in r.fit.get("cv_errors", {}).items():
            per.setdefault(lam, []).append(err)
    return {lam: mean_sd(v) for lam, v in sorted(per.items())}
