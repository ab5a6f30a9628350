"""Retrieval strategies with one scikit-learn-like interface: `fit(store)` on the library's encoded
cases, then `query(problem, k)`.

- `AdaptiveRetriever`: weights learned by `weights.WeightLearner`, cross-validated (Robot A);
- `KNNRetriever`: equal weights (Robot B);
- `RandomRetriever`: k cases uniformly at random (Robot C);
- `LWRRetriever`: the paper's own Robot A, its plain locally weighted regression.

A query computes each feature's metric once over the store (vectorised; point sets only on the cases
that can be among the nearest, `learner.nearest`), sums them with the weights and selects the k
smallest in linear time, breaking ties at random: with the seeded generator, or with a seed given for
this query. The `Retrieval` carries that seed and the number of the fit it used, so a replay of the same
query on the same cases breaks its ties the same way.
The store is live: cases added after `fit` are retrieved at once, with the weights of the last fit.
A fit builds a new model and swaps it in whole, so a fit in a worker thread never disturbs queries; it
sees the first n cases (all, unless given), counted before it starts, so a case appended meanwhile is
never half in it, and its `FitSummary` says what it saw.
"""
from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from learner import metrics
from learner.columns import CaseStore, make_column
from learner.nearest import nearest
from learner.reuse import Adaptation, adapt, adapt_one, check_adaptation, local_slopes, numeric_design
from learner.weights import MIN_CASES, WeightFit, WeightLearner, scores

MAX_ANCHORS = 250            # cases whose neighbourhoods the weight fit regresses on
ADAPT_NEIGHBOURS = 10        # cases the local linear fit of a solution on the problem spans
ADAPT_CHECKS = 100           # held-out cases that show which adaptations of a solution pay
MAX_PAIR_ELEMENTS = 8_000_000  # anchors x candidates x features held in memory by one fit
PAIR_BLOCK = 1_000_000       # pairs whose distances are computed at once


class EmptyLibraryError(LookupError):
    pass


@dataclass(frozen=True)
class Retrieval:
    case_ids: tuple             # nearest first
    distances: tuple            # weighted distance sum_k w_k d_k of each
    feature_distances: np.ndarray  # (k, K) per-feature distances, in spec order
    weights: dict               # feature name -> weight used
    confidence: float           # g-hat: predicted error (solution distance) of the solution reused
    strategy: str
    rows: np.ndarray            # rows in the store (internal)
    agreement: float = 1.0      # 1 - mean solution distance among the k retrieved (the better signal
                                # of doubt for discrete solutions, where g-hat is weak)
    seed: int | None = None     # what broke the ties, when the query was given one
    fit: int = 0                # the number of the fit whose model answered


@dataclass(frozen=True)
class FitSummary:
    """What one fit saw and gave: enough for a replay to make the same fit again."""
    number: int                 # fits of this retriever so far, this one included
    n_cases: int                # the first n demonstrations
    n_trials: int               # the first n trials
    weights: dict               # feature name -> weight


class FeatureSpace:
    """The metrics of a spec's features with their parameters resolved on a store (auto ranges)."""

    def __init__(self, spec, store: CaseStore, n: int | None = None):
        """Parameters resolved on the store's first `n` cases (all by default)."""
        self.problem = [(f, metrics.get_metric(f.metric)) for f in spec.problem]
        self.solution = [(f, metrics.get_metric(f.metric)) for f in spec.solution]
        self.params = {f.name: m.resolve(f.metric_params, store.problem[f.name].auto_values(n))
                       for f, m in self.problem}
        self.solution_params = {f.name: m.resolve(f.metric_params, store.solution[f.name].auto_values(n))
                                for f, m in self.solution}
        w = np.array([f.weight for f, _ in self.solution], float)
        self.solution_weights = w / w.sum() if w.sum() > 0 else np.full(len(w), 1.0 / max(len(w), 1))

    def query_feature_distances(self, query_cols: dict, store: CaseStore, rows) -> list[np.ndarray]:
        """Per feature, the (n,) distances of one query to the given rows of the store."""
        return [query_cols[f.name].distance(m, self.params[f.name], 0, store.problem[f.name], rows)
                for f, m in self.problem]

    def query_distances(self, query_cols: dict, store: CaseStore, rows) -> np.ndarray:
        """(n, K) distances of one query to the given rows of the store."""
        return np.stack(self.query_feature_distances(query_cols, store, rows), axis=1)

    def pair_feature_distances(self, a: CaseStore, rows_a, b: CaseStore, rows_b) -> list[np.ndarray]:
        """Per feature, the (N,) distances between a[rows_a[i]] and b[rows_b[i]]."""
        return [a.problem[f.name].distance(m, self.params[f.name], rows_a, b.problem[f.name], rows_b)
                for f, m in self.problem]

    def pairwise_feature_distances(self, store: CaseStore, rows_a, rows_b) -> list[np.ndarray]:
        """Per feature, the (len(rows_a), len(rows_b)) distances between every pair of the rows."""
        return [store.problem[f.name].pairwise(m, self.params[f.name], rows_a, store.problem[f.name], rows_b)
                for f, m in self.problem]

    def pairwise_solution_distances(self, store: CaseStore, rows_a, rows_b) -> np.ndarray:
        """(len(rows_a), len(rows_b)) solution distances between every pair of the rows."""
        total = np.zeros((len(rows_a), len(rows_b)))
        for (f, m), share in zip(self.solution, self.solution_weights):
            if share > 0:  # a solution feature of weight 0 does not count in the distance
                col = store.solution[f.name]
                total += share * col.pairwise(m, self.solution_params[f.name], rows_a, col, rows_b)
        return total

    def pair_distances(self, a: CaseStore, rows_a, b: CaseStore, rows_b) -> np.ndarray:
        """(N, K) distances between a[rows_a[i]] and b[rows_b[i]]."""
        return np.stack(self.pair_feature_distances(a, rows_a, b, rows_b), axis=1)

    def solution_distances(self, store: CaseStore, rows_a, rows_b) -> np.ndarray:
        """(N,) the spec's solution distance: the weighted mean of the solution features' metrics."""
        total = np.zeros(np.broadcast(np.asarray(rows_a), np.asarray(rows_b)).shape)
        for (f, m), share in zip(self.solution, self.solution_weights):
            if share > 0:  # a solution feature of weight 0 does not count in the distance
                col = store.solution[f.name]
                total = total + share * col.distance(m, self.solution_params[f.name], rows_a, col, rows_b)
        return total


def agreement(space: FeatureSpace, store: CaseStore, rows) -> float:
    """1 - the mean solution distance over the pairs of retrieved cases (1 for a single case)."""
    if len(rows) < 2:
        return 1.0
    i, j = np.triu_indices(len(rows), 1)
    return float(1.0 - np.mean(space.solution_distances(store, np.asarray(rows)[i], np.asarray(rows)[j])))


def query_columns(spec, problem: dict) -> dict:
    """One encoded problem as one-row columns, to run the metrics against the store."""
    cols = {}
    for f in spec.problem:
        col = make_column(f)
        col.append(problem[f.name])
        cols[f.name] = col
    return cols


def top_k(s: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of the k smallest scores, nearest first; equal scores in random order (linear time)."""
    n = len(s)
    k = min(k, n)
    if k == 0:
        return np.zeros(0, np.int64)
    kth = np.partition(s, k - 1)[k - 1]
    tol = 1e-12 * max(1.0, abs(float(kth)))
    below = np.flatnonzero(s < kth - tol)
    tied = np.flatnonzero(np.abs(s - kth) <= tol)
    chosen = np.concatenate([below, rng.choice(tied, k - len(below), replace=False)])
    order = rng.permutation(len(chosen))  # random order among equal scores, then a stable sort
    chosen = chosen[order]
    return chosen[np.argsort(s[chosen], kind="stable")]


@dataclass(frozen=True)
class _Model:
    space: FeatureSpace
    fit: WeightFit
    store: CaseStore
    summary: FitSummary
    adaptation: Adaptation = Adaptation()  # how reuse adapts a retrieved solution (none: it copies)


class Retriever(abc.ABC):
    """Base of the strategies; subclasses define `_fit_weights`."""
    strategy = "base"
    adapts = False  # whether reuse adapts retrieved solutions to the query (where the library shows it pays)

    def __init__(self, spec, k: int | None = None, seed: int = 0, max_anchors: int = MAX_ANCHORS):
        self.spec = spec
        self.k = k or spec.k
        # two generators, so a fit in a worker thread does not change which tied case a query picks
        self.rng = np.random.default_rng(seed)
        self.fit_rng = np.random.default_rng([seed, 1])
        self.max_anchors = max_anchors
        self.fits = 0
        self.learner = WeightLearner([f.learned for f in spec.problem],
                                     [0.0 if f.weight is None else f.weight for f in spec.problem], seed=seed)
        self.model_: _Model | None = None
        self._fit_pairs = None  # the last weight fit's (anchors, cands, D, Y), kept for the adaptation check

    @property
    def weights_(self) -> dict:
        model = self._model()
        return dict(zip(self.spec.problem_names, map(float, model.fit.weights)))

    def fit(self, store: CaseStore, trials: CaseStore | None = None, n: int | None = None,
            n_trials: int | None = None) -> "Retriever":
        """Fit on the first `n` cases of `store` and `n_trials` of `trials` (default: all there are now)."""
        n = len(store) if n is None else n
        n_trials = (len(trials) if trials is not None else 0) if n_trials is None else n_trials
        space = FeatureSpace(self.spec, store, n)
        previous = self.model_
        fit = self._fit_weights(space, store, trials, n, previous.fit if previous is not None else None, n_trials)
        adaptation = self._fit_adaptation(space, store, n, fit, previous) if self.adapts else Adaptation()
        self.fits += 1
        summary = FitSummary(self.fits, n, n_trials, dict(zip(self.spec.problem_names, map(float, fit.weights))))
        self.model_ = _Model(space, fit, store, summary, adaptation)
        self._fit_pairs = None
        return self

    @property
    def last_fit(self) -> FitSummary:
        return self._model().summary

    def _fit_adaptation(self, space, store, n: int, fit: WeightFit, previous) -> Adaptation:
        """Which adaptations of a retrieved solution pay on this library (`reuse.check_adaptation`), each
        held-out case's neighbours taken under the fitted weights, its twins left out. Checked again
        when the weights' lambda is (otherwise the previous choice stands)."""
        if previous is not None and not fit.cv_errors and fit.n_cv and previous.fit.n_cv == fit.n_cv:
            return previous.adaptation
        if n < MIN_CASES:
            return Adaptation()
        anchors, cands, D, _ = self._fit_pairs or self.pairs(space, store, n)
        s = scores(D, fit.weights).astype(np.float64)
        equal = self.learner.equal
        s[(anchors[:, None] == cands[None, :]) | (scores(D, equal) <= self.learner.twin_distance * equal.sum())] = np.inf
        s = s[:ADAPT_CHECKS]
        k = min(ADAPT_NEIGHBOURS, s.shape[1])
        order = np.argsort(s, axis=1, kind="stable")[:, :k]
        near_s = np.take_along_axis(s, order, axis=1)
        near = [cands[o[np.isfinite(d)]] for o, d in zip(order, near_s)]
        return check_adaptation(self.spec, space, store, fit.weights, anchors[:ADAPT_CHECKS], near,
                                [d[np.isfinite(d)] for d in near_s])

    def solution(self, problem: dict, retrieval: Retrieval, method: str | None = None) -> dict:
        """Reuse: the solution to perform for an encoded problem from what `query` retrieved for it. A
        learner that adapts moves each retrieved solution to the problem first, as far as its library
        showed that pays (`reuse.Adaptation`); the others copy (the paper's reuse)."""
        model = self._model()
        store, weights = model.store, list(retrieval.weights.values())
        solutions = None
        if model.adaptation:
            qcols = query_columns(self.spec, problem)
            w = model.fit.weights
            X = numeric_design(self.spec, model.space, w, store.problem, np.arange(len(store)))
            x_q = numeric_design(self.spec, model.space, w, qcols, [0])[0]
            slopes = {}
            if model.adaptation.linear:
                rows, dist = self._nearest(model, qcols, ADAPT_NEIGHBOURS)
                linear = [f for f in self.spec.solution if f.name in model.adaptation.linear]
                slopes = local_slopes(self.spec, store, linear, X, rows, dist, w)
            solutions = [adapt_one(self.spec, model.space, store, int(r), problem, model.adaptation, slopes,
                                   X[int(r)], x_q) for r in retrieval.rows]
        return adapt(self.spec, store, retrieval.rows, retrieval.distances, weights, method, solutions)

    @staticmethod
    def _nearest(model, qcols, k) -> tuple[np.ndarray, np.ndarray]:
        """The k nearest cases by the model's weights, ties in row order (no random draw: reuse leaves
        the retrieval's tie-breaking generator alone)."""
        n = len(model.store)
        s = np.zeros(n)
        for w, d in zip(model.fit.weights, model.space.query_feature_distances(qcols, model.store, slice(0, n))):
            if w:
                s += w * d
        rows = np.argsort(s, kind="stable")[:k]
        return rows, s[rows]

    def _model(self) -> _Model:
        if self.model_ is None:
            raise RuntimeError(f"{type(self).__name__} is not fitted; call fit(store) first")
        return self.model_

    def _sample(self, n: int, K: int) -> tuple[np.ndarray, np.ndarray]:
        """Anchor rows and candidate rows for a fit, within the memory budget (linear in n)."""
        m = min(n, self.max_anchors)
        c = min(n, max(m, MAX_PAIR_ELEMENTS // max(1, m * K)))
        anchors = np.sort(self.fit_rng.choice(n, m, replace=False))
        cands = np.arange(n) if c == n else np.sort(self.fit_rng.choice(n, c, replace=False))
        return anchors, cands

    def _pair_tensors(self, space: FeatureSpace, store: CaseStore, anchors, cands):
        """D (K, m, c) per-feature and Y (m, c) solution distances of every anchor to every candidate,
        a block of anchors at a time (about PAIR_BLOCK pairs, so temporaries stay small)."""
        m, c, K = len(anchors), len(cands), len(space.problem)
        D = np.empty((K, m, c), np.float32)  # feature-major: see weights.scores
        Y = np.empty((m, c), np.float32)
        step = max(1, PAIR_BLOCK // max(c, 1))
        for start in range(0, m, step):
            block = anchors[start:start + step]
            for k, d in enumerate(space.pairwise_feature_distances(store, block, cands)):
                D[k, start:start + len(block)] = d
            Y[start:start + len(block)] = space.pairwise_solution_distances(store, block, cands)
        return D, Y

    def pairs(self, space: FeatureSpace, store: CaseStore, n: int):
        """(anchors, cands, D, Y) on the store's first n cases: the training pairs of every weight fit."""
        anchors, cands = self._sample(n, len(space.problem))
        return (anchors, cands, *self._pair_tensors(space, store, anchors, cands))

    @abc.abstractmethod
    def _fit_weights(self, space, store, trials, n, previous, n_trials) -> WeightFit:
        """The weights (and calibration) of this strategy on the store's first n cases (and first
        n_trials trials)."""

    def query(self, problem: dict, k: int | None = None, seed: int | None = None) -> Retrieval:
        """The k cases nearest to an encoded problem (feature name -> value); ties broken with `seed`
        (default: the retriever's generator)."""
        model = self._model()
        store = model.store
        n = len(store)
        if n == 0:
            raise EmptyLibraryError("the library has no cases to retrieve from")
        k = min(k or self.k, n)
        rng = self.rng if seed is None else np.random.default_rng(seed)
        rows, d, s = self._select(model, query_columns(self.spec, problem), n, k, rng)
        w = model.fit.weights
        confidence = float(np.mean(model.fit.predicted_error(s))) if len(s) else 1.0
        ids = store.ids
        return Retrieval(case_ids=tuple(int(ids[r]) for r in rows), distances=tuple(map(float, s)),
                         feature_distances=d, weights=dict(zip(self.spec.problem_names, map(float, w))),
                         confidence=confidence, strategy=self.strategy, rows=rows,
                         agreement=agreement(model.space, store, rows), seed=seed, fit=model.summary.number)

    def _select(self, model, qcols, n, k, rng):
        rows, s, d = nearest(model.space, qcols, model.store, n, model.fit.weights, k,
                             lambda scores: top_k(scores, k, rng))
        return rows, d, s


class KNNRetriever(Retriever):
    """Equal weights on every feature (fixed weights as given): the paper's k-NN robot."""
    strategy = "knn"

    def _fit_weights(self, space, store, trials, n, previous, n_trials) -> WeightFit:
        if n < 2:
            return WeightFit(weights=self.learner.equal, n_cases=n)
        anchors, cands, D, Y = self.pairs(space, store, n)
        return self.learner.equal_fit(D, Y, anchors, cands, n)


class AdaptiveRetriever(Retriever):
    """Weights learned from the demonstrations (F1), or with the robot's trials too (F2); reuse adapts
    the retrieved solutions to the query where the library shows it pays."""
    strategy = "adaptive"
    adapts = True

    def _fit_weights(self, space, store, trials, n, previous, n_trials) -> WeightFit:
        if n < 2:
            return WeightFit(weights=self.learner.equal, n_cases=n)
        anchors, cands, D, Y = self._fit_pairs = self.pairs(space, store, n)
        extra = None
        if self.spec.target == "reuse-outcome" and trials is not None:
            extra = reuse_outcome_pairs(space, store, trials, n, n_trials)
        return self.learner.fit(D, Y, anchors, cands, warm=previous, extra=extra, n_cases=n)


class LWRRetriever(AdaptiveRetriever):
    """The paper's Robot A: locally weighted regression in the feature-distance space with no guard, the
    weights fitted to the solution distance over each case's nearest cases, the nearest set restated
    under the current weights each round, and used as they come out (no shrinkage, no cross-validation).
    Its one liberty: weights are kept >= 0 (a negative weight would make a more different feature count
    as more similar)."""
    strategy = "lwr"
    adapts = False

    def __init__(self, spec, k: int | None = None, seed: int = 0, max_anchors: int = MAX_ANCHORS):
        super().__init__(spec, k, seed, max_anchors)
        self.learner.lambdas, self.learner.union = (0.0,), False


class RandomRetriever(Retriever):
    """k cases uniformly at random (the paper's random robot). Distances are reported with equal
    weights; the confidence is the mean solution distance between random pairs."""
    strategy = "random"

    def _fit_weights(self, space, store, trials, n, previous, n_trials) -> WeightFit:
        if n < 2:
            return WeightFit(weights=self.learner.equal, n_cases=n)
        I = self.fit_rng.integers(0, n, 512)
        J = self.fit_rng.integers(0, n, 512)
        keep = I != J
        y = space.solution_distances(store, I[keep], J[keep])
        return WeightFit(weights=self.learner.equal, calibration=(float(np.mean(y)) if len(y) else 0.0, 0.0),
                         n_cases=n)

    def _select(self, model, qcols, n, k, rng):
        rows = rng.choice(n, k, replace=False)
        d = model.space.query_distances(qcols, model.store, rows)
        return rows, d, d @ model.fit.weights


def reuse_outcome_pairs(space: FeatureSpace, store: CaseStore, trials: CaseStore, n: int | None = None,
                        n_trials: int | None = None):
    """F2's extra regression pairs: (d(trial problem, reused demonstration), 1 - utility of the trial's
    outcome), utility being log10(1 + score) over the best in the library, or success when no score
    was ever positive. On the first n demonstrations and n_trials trials (default: all)."""
    reused, outcomes = trials.reused[:n_trials], trials.outcomes[:n_trials]
    known = np.flatnonzero((reused >= 0) & np.isfinite(outcomes[:, 0]))
    pos = {int(cid): row for row, cid in enumerate(store.ids[:n])}
    pairs = [(t, pos[int(reused[t])]) for t in known if int(reused[t]) in pos]
    if not pairs:
        return None
    t_rows = np.array([p[0] for p in pairs])
    j_rows = np.array([p[1] for p in pairs])
    d = space.pair_distances(trials, t_rows, store, j_rows)
    log_scores = np.log10(1.0 + np.maximum(np.concatenate([outcomes[:, 0], store.outcomes[:n, 0]]), 0.0))
    best = np.nanmax(log_scores) if np.isfinite(log_scores).any() else 0.0
    o = outcomes[t_rows]
    utility = np.log10(1.0 + np.maximum(o[:, 0], 0.0)) / best if best > 0 else np.nan_to_num(o[:, 2])
    return d, 1.0 - np.clip(utility, 0.0, 1.0)


STRATEGY_CLASSES = {"adaptive": AdaptiveRetriever, "knn": KNNRetriever, "random": RandomRetriever,
                    "lwr": LWRRetriever}


def make_retriever(spec, strategy: str | None = None, k: int | None = None, seed: int = 0) -> Retriever:
    strategy = strategy or spec.strategy
    try:
        cls = STRATEGY_CLASSES[strategy]
    except KeyError:
        raise ValueError(f"unknown retrieval strategy {strategy!r}; known: {', '.join(STRATEGY_CLASSES)}") from None
    return cls(spec, k=k, seed=seed)


__all__ = ["AdaptiveRetriever", "KNNRetriever", "LWRRetriever", "RandomRetriever", "Retrieval", "EmptyLibraryError",
           "FitSummary", "make_retriever", "top_k", "FeatureSpace"]
