"""The unseen-state protocol of `teachpad bench generalise`: Darwin is taught on some variants of each
level and scored on states he was never shown.

- **Variants** (`web_tablet.variants`): for each level, the first `variants` that can be made with seed
  `TRAIN_SEED` are taught (the very files `teachpad level variants LEVEL --n N` writes), and the first
  `test_variants` with seed `TEST_SEED` are only ever tested. A variant that cannot be made is skipped
  (the next index is drawn, up to `DRAWS_PER_VARIANT` per variant wanted), with its reason kept for the
  report; a level that gives none is left out of the run, with its reason.
- **Teaching**: levels in order, and on each level its taught variants in order, each taught as
  `bench.protocol` teaches a level (the teacher plays it from its start, Darwin plays it, until the
  paper's stopping rule says stop). The test variants are never played during teaching.
- **Unseen variants**: after teaching, Darwin plays every test variant from its start and from states a
  few shots in (`bench.protocol.query_shots`), at every k and reuse method, as Table I does.
- **Unseen levels** (leave one level out): for each level, a fresh learner of the same kind holds only
  the cases (demonstrations and Darwin's trials) of the other levels, fitted from scratch on them, and
  plays the same states of the level left out.
- **Oracle**: the oracle's shot from the same test states, the upper limit.

Variants and oracle searches are kept in a disk cache (`bench.cache`), so a second run, or a run with
other learners or specs, does not make them again.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from bench import results as R
from bench.cache import DiskCache, digest, file_digest
from bench.learners import make_learner
from bench.protocol import Run, oracle_reference, query_shots, run_job, unique_names
from web_tablet.level import load_level
from web_tablet.variants import Layout, Options, make_variant

TRAIN_SEED, TEST_SEED = 0, 1
DRAWS_PER_VARIANT = 2  # variant indices tried per variant wanted before a level gives up
VARIANT_OPTIONS = Options()
PROTOCOLS = ("unseen_variants", "unseen_levels")


@dataclass(frozen=True)
class VariantSet:
    """A level's variants for one run: the files taught and the files only tested."""
    level: str
    name: str
    train: tuple[str, ...]
    test: tuple[str, ...]
    notes: tuple[str, ...] = ()  # why a variant (or the whole level) could not be made
    moves: tuple[tuple[str, str, tuple[str, ...]], ...] = ()  # (taught 1 / tested 1 ..., file, what moved)

    @property
    def usable(self) -> bool:
        return bool(self.train) and bool(self.test)


@dataclass(frozen=True)
class VariantTask:
    level: str
    train: int
    test: int
    cache: str


def _variant(cache: DiskCache, level_path: str, seed: int, index: int, layout_of) -> dict:
    """Variant `index` of a level with `seed`, from the cache or made (and cached): {"file", "moves"} or
    {"reason"}. `layout_of()` gives the level's layout, made only when a variant must be made."""
    name = digest(kind="variant", level=file_digest(level_path), seed=seed, index=index,
                  options=asdict(VARIANT_OPTIONS))

    def make() -> dict:
        layout = layout_of()
        if isinstance(layout, str):
            return {"reason": layout}
        v = make_variant(layout, index, seed, VARIANT_OPTIONS)
        if v.level is None:
            return {"reason": f"variant {index} (seed {seed}): {v.reason}"}
        path = cache.folder("variants", name) / f"{v.level.name}.xml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(v.level.to_xml(), encoding="utf-8")
        return {"file": str(path), "moves": v.moves}

    entry = cache.fetch("variants", name, make)
    if "file" in entry and not Path(entry["file"]).is_file():  # the cache folder was moved: make it again
        entry = make()
    return entry


def variant_set(task: VariantTask) -> VariantSet:
    """The variants of one level for a run (what the pool runs for each level)."""
    cache = DiskCache(task.cache)
    level = load_level(task.level)
    layouts: list = []

    def layout_of():
        if not layouts:
            layout = Layout(level)
            refusal = layout.refusal()
            layouts.append(f"{level.name} gives no variants: {refusal}" if refusal else layout)
        return layouts[0]

    chosen: dict = {}
    notes: list[str] = []
    moves = []
    for kind, seed, wanted in (("train", TRAIN_SEED, task.train), ("test", TEST_SEED, task.test)):
        files: list[str] = []
        for index in range(1, DRAWS_PER_VARIANT * wanted + 1):
            if len(files) == wanted:
                break
            entry = _variant(cache, task.level, seed, index, layout_of)
            if "file" in entry:
                files.append(entry["file"])
                role = "taught" if kind == "train" else "tested"
                moves.append((f"{role} {len(files)} (seed {seed}, variant {index})", entry["file"],
                              tuple(entry["moves"])))
            else:
                notes.append(entry["reason"])
                if "gives no variants" in entry["reason"]:
                    break
        chosen[kind] = tuple(files)
    return VariantSet(task.level, level.name, chosen["train"], chosen["test"], tuple(dict.fromkeys(notes)),
                      tuple(moves))


@dataclass(frozen=True)
class GeneraliseJob(R.Job):
    """A `bench generalise` job: `levels` are the original files; `train` and `test` the variant files
    of each level, taught and only tested."""
    train: tuple = ()
    test: tuple = ()


class GeneraliseRun(Run):
    """One teaching run on the taught variants, then the unseen-variant and unseen-level evaluations."""

    def teaching_levels(self):
        self.base_names = unique_names([Path(p).stem for p in self.job.levels])
        paths, names, index = [], [], []
        for i, files in enumerate(self.job.train):
            for v, f in enumerate(files):
                paths.append(f)
                names.append(f"{self.base_names[i]}~{v + 1}")
                index.append(i)
        return paths, names, index

    def counted_as(self, i: int) -> str:
        return self.base_names[self.level_index[i]]

    def test_states(self):
        """(level index, test variant name, query number, level, query shots) of every test state, in
        order; query 0 of a variant is its start."""
        for i, files in enumerate(self.job.test):
            for v, f in enumerate(files):
                level = load_level(f)
                for q, shots in enumerate(query_shots(level, i, self.job.queries_per_level)):
                    yield i, f"{self.base_names[i]}~t{v + 1}", q, level, shots

    def evaluate(self) -> None:
        equal = self.equal_weights()
        states = list(self.test_states())
        for i, name, q, level, shots in states:
            self.play_query(self.learner, level, i, shots, name, q, equal, protocol="unseen_variants")
        self.keep_fit()
        for left_out in range(len(self.base_names)):
            fold = self.fold_learner(left_out)
            if fold is None:
                continue
            try:
                for i, name, q, level, shots in states:
                    if i == left_out:
                        self.play_query(fold, level, i, shots, name, q, protocol="unseen_levels")
            finally:
                fold.library.close()

    def fold_learner(self, left_out: int):
        """A fresh learner of this job's kind holding the cases of every level but one, fitted on them
        alone (a throw-away copy, in an in-memory SQLite database); None when no other level was taught."""
        keep = {n for i, n in enumerate(self.names) if self.level_index[i] != left_out}
        if not keep:
            return None
        fold = make_learner(self.job.strategy, ":memory:", self.job.k_teach, self.job.seed, self.job.spec)
        fold.auto_fit = False
        library, ids = self.learner.library, {}
        for c in library.cases("demonstration"):
            if c.provenance.level in keep:
                ids[c.id] = fold.library.add_case(c.problem_xml, c.solution_xml, c.outcome, c.provenance)
        for c in library.cases("trial"):
            if c.provenance.level in keep:
                fold.library.add_case(c.problem_xml, c.solution_xml, c.outcome, c.provenance, kind="trial",
                                      reused=ids.get(c.reused))
        fold.fit()
        return fold

    def scatter(self) -> None:
        i = min(1, len(self.base_names) - 1)
        self.scatter_at(load_level(self.job.test[i][0]), i, f"{self.base_names[i]}~t1")


@dataclass(frozen=True)
class OracleTask:
    level: str  # a test variant file
    index: int  # its level's index
    queries: int
    cache: str

    def label(self) -> str:
        return f"oracle at {Path(self.level).stem}"


def oracle_scores(task: OracleTask) -> list[dict]:
    """The oracle from a test variant's query states, cached."""
    name = digest(kind="oracle", level=file_digest(task.level), index=task.index, queries=task.queries)
    entry = DiskCache(task.cache).fetch(
        "oracle", name, lambda: {"scores": oracle_reference((task.level, task.index, task.queries))})
    return entry["scores"]


def run_task(task):
    """What the pool runs: a level's variant set, an oracle search, or a generalise job."""
    if isinstance(task, VariantTask):
        return variant_set(task)
    if isinstance(task, OracleTask):
        return oracle_scores(task)
    return run_job(task, GeneraliseRun)


def task_label(task) -> str:
    if isinstance(task, VariantTask):
        return f"variants of {Path(task.level).stem}"
    return task.label()
