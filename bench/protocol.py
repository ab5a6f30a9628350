"""One bench job: the paper's protocol with a simulated teacher, then the Table I evaluation.

Levels are taught in order. On each level, a round is: the teacher plays the level from its start (every
shot a demonstration), then Darwin plays it from its start (an attempt). The teacher stops when the
stopping rule says so (`bench.stopping`). The `ask` learner differs in one way: after the first round the
teacher no longer demonstrates on its own, and Darwin asks for a demonstration when his predicted error is
above the tuned threshold; the teacher then demonstrates in that very state (it counts as a
demonstration), the state is put back, and Darwin shoots with what he has just learned, so his attempt
scores only his own shots.

Darwin sees only what he would in the workstation: state packets, the touch packets of demonstrations,
the shot-result packets, and his library. Every shot goes through the tablet (`web_tablet.tablet.Tablet`),
as a drag in screen pixels. The teacher's rounds are seeded by (seed, level, round) alone, so every
strategy taught with the same seed sees the same demonstrations as long as the teaching lasts.

After teaching, every (k, reuse method) is played from a fixed set of query states per level (the level
start and states a few shots in, seeded independently of the job), scoring log10(1 + score gained).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from bench import results as R
from bench.cache import DiskCache, digest, file_digest
from bench.learners import make_learner
from bench.stopping import Attempt, stop_reason
from bench.teachers import Novice, make_teacher
from learner.retrieval import AdaptiveRetriever, KNNRetriever
from robot.gesture import plan_touch
from web_tablet.ballistics import solution_launch
from web_tablet.level import load_level
from web_tablet.screen import MIN_POWER, px_to_uv
from web_tablet.tablet import Tablet

QUERY_SEED = 7_000_000  # the query states do not depend on the job's seed
QUERY_TEACHER = Novice()  # plays the seeded shots that lead to the "a few shots in" query states
QUERY_DEPTHS = (1, 2)  # shots into the level, alternating
TEACHER_STREAM, HELP_STREAM = 1, 2
REACH_BUDGET_S = 5.0  # most seconds a job spends planning Darwin's arm for his touches
TEACHER_ROUND_CACHE = 512  # teacher rounds remembered per process (a pure function of their key)
TEACHER_ROUNDS: dict[tuple, list] = {}


def drag(tablet: Tablet, angle: float, power: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The drag (start, end pixels) for a launch, the launch first brought into what the tablet takes."""
    return tablet.screen.drag_for_launch(float(np.clip(angle, -89.9, 90.0)),
                                         float(np.clip(power, MIN_POWER + 1e-3, 1.0)))


def fire(tablet: Tablet, angle: float, power: float, source: str):
    """A drag on the tablet that the game reads as this launch; (touch result, shot-result packet)."""
    start, end = drag(tablet, angle, power)
    touch, result = tablet.touch(start, end, source=source, run=True)
    if not touch.accepted:
        raise RuntimeError(f"the tablet refused a {source} drag for angle {angle}, power {power}: {touch.reason}")
    return touch, result


class Reach:
    """Darwin's arm on the tablet: each of his touches planned with `robot.gesture.plan_touch`, keeping
    the worst fingertip gap. Planning stops (counting what it skips) once it has cost `budget_s` in a job."""

    def __init__(self, budget_s: float = REACH_BUDGET_S):
        self.budget_s = budget_s
        self.spent = 0.0
        self.planned = 0
        self.skipped = 0
        self.worst_m = 0.0

    def plan(self, start_px, end_px) -> float | None:
        if self.spent > self.budget_s:
            self.skipped += 1
            return None
        t0 = time.perf_counter()
        plan = plan_touch(px_to_uv(start_px), px_to_uv(end_px))
        self.spent += time.perf_counter() - t0
        self.planned += 1
        self.worst_m = max(self.worst_m, plan.worst_error_m)
        return plan.worst_error_m



def shot_row(phase: str, level: str, tablet: Tablet, angle: float, power: float, **extra) -> dict:
    out = tablet.last_outcome
    return {"phase": phase, "level": level, "angle": round(angle, 4), "power": round(power, 4),
            "score_gained": out.score_gained, "level_score": out.score, "won": out.won,
            "log_score": R.log_score(out.score_gained), **extra}


class Run:
    """The state of one job while it runs."""

    def __init__(self, job: R.Job, library_path: Path):
        self.job = job
        self.teacher = make_teacher(job.teacher)
        self.learner = make_learner(job.strategy, library_path, job.k_teach, job.seed, job.spec)
        self.paths, self.names, self.level_index = self.teaching_levels()
        self.levels = [load_level(p) for p in self.paths]
        self.result = R.JobResult(job=job)
        self.threshold = job.params.get("ask_threshold") if job.strategy == "ask" else None
        self.reach = Reach()

    def teaching_levels(self) -> tuple[list[str], list[str], list[int]]:
        """The level files taught, in order, their names in results, and the index each is played with
        (the state packets' levelIndex)."""
        names = unique_names([Path(p).stem for p in self.job.levels])
        return list(self.job.levels), names, list(range(len(names)))

    # ------------------------------------------------------------ teaching

    def teacher_shot(self, tablet: Tablet, rng, phase: str, level: str, **extra) -> tuple:
        """The teacher takes the shot in front of it: (state, touch, shot-result packets, CSV row)."""
        state = tablet.state_packet()
        shot = self.teacher.choose(tablet.game, rng)
        touch, result = fire(tablet, shot.angle, shot.power, "teacher")
        row = shot_row(phase, level, tablet, touch.angle, touch.power, source="teacher", kind=shot.kind, **extra)
        return state, touch.packet, result, row

    def acquire(self, state: str, touch: str, result: str, row: dict) -> None:
        """Darwin retains a demonstration as a case, with its outcome."""
        case_id = self.learner.acquire(state, touch, {"source": "teacher", "level": row["level"],
                                                      "session": self.job.label()})
        self.learner.revise(case_id, result)
        self.result.shots.append(dict(row))

    def teacher_round(self, i: int, level_round: int) -> int:
        """The teacher plays the level from its start; returns the demonstrations given. A round depends
        on nothing but (teacher, level, its place, seed, round), so it is played once per process (and,
        with the job's disk cache, once for every run) and replayed."""
        key = (self.job.teacher, self.paths[i], i, self.level_index[i], self.job.seed, level_round)
        if key not in TEACHER_ROUNDS:
            if len(TEACHER_ROUNDS) >= TEACHER_ROUND_CACHE:
                TEACHER_ROUNDS.pop(next(iter(TEACHER_ROUNDS)))
            TEACHER_ROUNDS[key] = self.cached_round(i, level_round)
        for state, touch, result, row in TEACHER_ROUNDS[key]:
            self.acquire(state, touch, result, {**row, "level": self.names[i]})
        return len(TEACHER_ROUNDS[key])

    def cached_round(self, i: int, level_round: int) -> list:
        if not self.job.cache:
            return self.play_teacher_round(i, level_round)
        name = digest(kind="teacher round", teacher=self.job.teacher, level=file_digest(self.paths[i]), place=i,
                      level_index=self.level_index[i], seed=self.job.seed, round=level_round)
        return DiskCache(self.job.cache).fetch(
            "teacher-rounds", name, lambda: {"shots": self.play_teacher_round(i, level_round)})["shots"]

    def play_teacher_round(self, i: int, level_round: int) -> list:
        tablet = Tablet(self.levels[i], level_index=self.level_index[i], seed=self.job.seed)
        rng = np.random.default_rng([self.job.seed, i, level_round, TEACHER_STREAM])
        shots = []
        while tablet.game.phase == "aiming":
            shots.append(self.teacher_shot(tablet, rng, "teach", self.names[i], round=level_round, shot=len(shots)))
        return shots

    def darwin_round(self, i: int, level_round: int, demos_so_far: int) -> tuple[Attempt, int]:
        """Darwin plays the level from its start; returns his attempt and the demonstrations he asked for."""
        level = self.names[i]
        tablet = Tablet(self.levels[i], level_index=self.level_index[i], seed=self.job.seed)
        help_rng = np.random.default_rng([self.job.seed, i, level_round, HELP_STREAM])
        asked, shot = 0, 0
        while tablet.game.phase == "aiming":
            state = tablet.state_packet()
            retrieval = self.learner.retrieve(state)
            ask = self.threshold is not None and retrieval.confidence > self.threshold
            if ask:
                snap = tablet.game.snapshot()
                self.acquire(*self.teacher_shot(tablet, help_rng, "help", level, round=level_round, shot=shot))
                tablet.game.restore(snap)
                asked += 1
                retrieval = self.learner.retrieve(state)
            angle, power = solution_launch(self.solution(state, retrieval), tablet.game)
            gap = self.reach.plan(*drag(tablet, angle, power))
            touch, result = fire(tablet, angle, power, "robot")
            self.learner.record_trial(state, touch.packet, result, reused=retrieval.case_ids[0],
                                      provenance={"source": "robot", "level": level,
                                                  "session": self.job.label()})
            self.result.shots.append(shot_row("darwin", level, tablet, touch.angle, touch.power, source="robot",
                                              round=level_round, shot=shot, asked=ask,
                                              confidence=round(retrieval.confidence, 4),
                                              demonstrations_so_far=demos_so_far + asked,
                                              reach_gap_mm="" if gap is None else round(gap * 1000, 2)))
            shot += 1
        return Attempt(tablet.game.score, tablet.game.phase == "won"), asked

    def solution(self, state: str, retrieval, method: str | None = None, learner=None) -> dict:
        """Darwin's reuse of what he retrieved in this state (adapted to it if his learner adapts)."""
        learner = learner or self.learner
        return learner.retriever.solution(learner.encode_problem(state), retrieval, method)

    def counted_as(self, i: int) -> str:
        """The level name the demonstrations and attempts on teaching level i are counted under."""
        return self.names[i]

    def teach_level(self, i: int) -> None:
        attempts: list[Attempt] = []
        name = self.counted_as(i)
        before = self.result.demonstrations.get(name, 0)  # on this level's other files, taught earlier
        demos, level_round = before, 0
        while True:
            if self.threshold is None or level_round == 0:
                demos += self.teacher_round(i, level_round)
            attempt, asked = self.darwin_round(i, level_round, demos)
            demos += asked
            attempts.append(attempt)
            self.result.attempts.append({"level": name, "round": level_round, "demonstrations": demos,
                                         "score": attempt.score, "won": attempt.won,
                                         "log_score": R.log_score(attempt.score)})
            reason = stop_reason(attempts, self.job.round_cap)
            level_round += 1
            if reason:
                break
        self.result.demonstrations[name] = demos
        self.result.stops[self.names[i]] = reason

    # ------------------------------------------------------------ Table I

    def evaluate(self) -> None:
        equal = self.equal_weights()
        for i, level in enumerate(self.levels):
            for q, shots in enumerate(query_shots(level, i, self.job.queries_per_level)):
                self.play_query(self.learner, level, i, shots, self.names[i], q, equal)
        self.keep_fit()

    def play_query(self, learner, level, level_index: int, shots, name: str, q: int, equal=None, **tags) -> None:
        """Darwin's adapted solution, at every k and reuse method, from one query state (reached by
        `shots` from the level's start), each scored log10(1 + score gained); `tags` go into every row.
        With `equal`, also what the weighting changed against kNN on the same library."""
        tablet, snap, state = reach_query(level, level_index, shots)
        problem = learner.encode_problem(state)
        played: dict = {}  # a launch from this state scores the same every time: play each one once
        for k in self.job.ks:
            retrieval = learner.retrieve(state, k)
            if equal is not None:
                self.result.diagnostics.append(self.compare_with_equal(equal, problem, retrieval, k))
            for reuse in self.job.reuses:
                launch = solution_launch(self.solution(state, retrieval, reuse, learner), tablet.game)
                if launch not in played:
                    tablet.game.restore(snap)
                    touch, _ = fire(tablet, *launch, "robot")
                    played[launch] = shot_row("query", name, tablet, touch.angle, touch.power, source="robot",
                                              query=f"{name}#{q}", **tags)
                row = {**played[launch], "k": k, "reuse": reuse, "confidence": round(retrieval.confidence, 4)}
                self.result.shots.append(row)
                self.result.queries.append({"k": k, "reuse": reuse, "level": name, "query": q,
                                            "log_score": row["log_score"], **tags})

    def keep_fit(self) -> None:
        """The learned weights and the final weight fit, for the reports."""
        self.result.weights = dict(self.learner.weights)
        fit = self.learner.retriever.model_.fit
        self.result.fit = {"shrinkage": float(fit.shrinkage), "fallback": bool(fit.fallback),
                           "cases": int(fit.n_cases), "cv_errors": self.cv_errors()}

    def cv_errors(self) -> dict:
        """F1's cross-validated held-out retrieval error (solution distance) per shrinkage on this final
        library, from a fresh fit: what the adaptive learner's choice of shrinkage is based on."""
        library = self.learner.library
        fresh = AdaptiveRetriever(self.learner.spec, seed=self.job.seed)
        fresh.fit(library.store("demonstration"), library.store("trial"))
        return {float(lam): float(err) for lam, err in fresh.model_.fit.cv_errors.items()}

    def equal_weights(self) -> KNNRetriever:
        """kNN on the very same library, to tell what the strategy's weighting changed."""
        store = self.learner.library.store("demonstration")
        return KNNRetriever(self.learner.spec, seed=self.job.seed).fit(store, self.learner.library.store("trial"))

    @staticmethod
    def compare_with_equal(equal: KNNRetriever, problem: dict, retrieval, k: int) -> dict:
        """Whether the k retrieved cases are as near, under equal weights, as kNN's own k (so the
        weighting changed nothing but ties), and whether a case matches the query exactly."""
        knn = equal.query(problem, len(equal.model_.store))
        d_equal = dict(zip(knn.case_ids, knn.distances))
        mine = sorted(d_equal[c] for c in retrieval.case_ids)
        return {"k": k, "same_as_knn": bool(np.allclose(mine, sorted(knn.distances[:k]), atol=1e-9)),
                "exact_match": bool(knn.distances[0] <= 1e-9)}

    def scatter(self) -> None:
        """Fig. 8: every demonstration's distance to one query state under this strategy's metric, and the
        log score its solution earns when played there; the k nearest marked."""
        i = min(1, len(self.levels) - 1)
        self.scatter_at(self.levels[i], i, self.names[i])

    def scatter_at(self, level, level_index: int, name: str) -> None:
        """The Fig. 8 scatter at a state a few shots into `level` (its start if it has none)."""
        queries = query_shots(level, level_index, 2)
        q = len(queries) - 1
        tablet, snap, state = reach_query(level, level_index, queries[q])
        n = len(self.learner.retriever.model_.store)
        everything = self.learner.retrieve(state, n)
        if self.job.strategy == "random":
            return
        store = self.learner.retriever.model_.store
        for rank, (row, dist) in enumerate(zip(everything.rows, everything.distances)):
            sol = store.solution_value(row)
            tablet.game.restore(snap)
            fire(tablet, sol["angle"], sol["power"], "robot")
            self.result.scatter.append({"query": f"{name}#{q}", "distance": dist,
                                        "log_score": R.log_score(tablet.last_outcome.score_gained),
                                        "retrieved": rank < self.job.k_teach})


def unique_names(names: list[str]) -> list[str]:
    """Level names, numbered where two levels share one, so per-level counts never merge."""
    out = []
    for i, n in enumerate(names):
        out.append(n if names.count(n) == 1 else f"{n}[{i}]")
    return out


def query_shots(level, level_index: int, n: int) -> list[list[tuple[float, float]]]:
    """The Table I query states of a level as the seeded shots that lead to them from its start: the
    start itself, then states 1 or 2 shots in (alternating) from seeded novice play, keeping only those
    where a bird is still on the slingshot. Deterministic for the level, whatever the job."""
    out: list[list[tuple[float, float]]] = [[]]
    j = 0
    while len(out) < n and j < 6 * n:
        j += 1
        rng = np.random.default_rng([QUERY_SEED, level_index, j])
        tablet = Tablet(level, level_index=level_index, seed=0)
        shots = []
        for _ in range(QUERY_DEPTHS[(j - 1) % len(QUERY_DEPTHS)]):
            if tablet.game.phase != "aiming":
                break
            shot = QUERY_TEACHER.choose(tablet.game, rng)
            touch, _ = fire(tablet, shot.angle, shot.power, "teacher")
            shots.append((touch.angle, touch.power))
        if tablet.game.phase == "aiming" and shots not in out:
            out.append(shots)
    return out


def reach_query(level, level_index: int, shots):
    """A tablet in the query state, its snapshot and the state packet Darwin gets there."""
    tablet = Tablet(level, level_index=level_index, seed=0)
    for angle, power in shots:
        fire(tablet, angle, power, "teacher")
    snap = tablet.game.snapshot()
    return tablet, snap, tablet.state_packet()


def oracle_reference(task: tuple[str, int, int]) -> list[dict]:
    """The upper limit at one level's Table I query states: the oracle's shot from each, as
    {"level", "query", "log_score"}. `task` is (level path, level index, query states per level)."""
    path, i, n = task
    level = load_level(path)
    oracle = make_teacher("oracle")
    out = []
    for q, shots in enumerate(query_shots(level, i, n)):
        tablet, _, _ = reach_query(level, i, shots)
        shot = oracle.choose(tablet.game)
        fire(tablet, shot.angle, shot.power, "teacher")
        out.append({"level": level.name, "query": q, "log_score": R.log_score(tablet.last_outcome.score_gained)})
    return out


def run_job(job: R.Job, run_class: type[Run] = Run) -> R.JobResult:
    """Teach, evaluate, and (if asked) compute the Fig. 8 scatter; the library lives in a temporary
    SQLite file for the job's lifetime."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="teachpad-bench-") as tmp:
        run = run_class(job, Path(tmp) / "cases.sqlite")
        try:
            for i in range(len(run.levels)):
                run.teach_level(i)
            run.evaluate()
            if job.scatter:
                run.scatter()
        finally:
            run.learner.library.close()
    run.result.seconds = time.perf_counter() - t0
    run.result.reach_gap_mm = run.reach.worst_m * 1000 if run.reach.planned else float("nan")
    run.result.reach_planned, run.result.reach_skipped = run.reach.planned, run.reach.skipped
    return run.result


def run_task(task):
    """What the pool runs: a `Job`, or an oracle reference task (a tuple, see `oracle_reference`)."""
    return run_job(task) if isinstance(task, R.Job) else oracle_reference(task)


def task_label(task) -> str:
    return task.label() if isinstance(task, R.Job) else f"oracle at {Path(task[0]).stem}"
