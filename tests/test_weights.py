"""Retrieval-weight learning (F1 with CV shrinkage; F2 option) on synthetic XML tasks, through the
real library: it finds the features that matter and beats kNN when only some matter, does not lose to
kNN when all matter, falls back on collapse, warm-starts, and its solver is exact."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from learner.library import CaseLibrary
from learner.outcome import Outcome
from learner.retrieval import AdaptiveRetriever, KNNRetriever
from learner.spec import parse_spec
from learner.weights import solve_nonneg_ls
from learner_specs import dense_task, sparse_task, synthetic_packets, synthetic_spec


def fitted_library(spec, x, y) -> CaseLibrary:
    lib = CaseLibrary(":memory:", "synthetic")
    lib.reencode(spec)
    lib.add_cases(synthetic_packets(x, y))
    return lib


def held_out_error(retriever, store, y_cases, xq, yq) -> float:
    span = np.ptp(y_cases)
    errs = [abs(y_cases[retriever.query({f"x{j}": float(v) for j, v in enumerate(q)}, 1).rows[0]] - t) / span
            for q, t in zip(xq, yq)]
    return float(np.mean(errs))


def compare(task, n, seed, n_queries=150):
    rng = np.random.default_rng(seed)
    spec = parse_spec(synthetic_spec(8))
    x, y, _ = task(n, rng)
    lib = fitted_library(spec, x, y)
    xq, _, yq = task(n_queries, rng)
    ada = AdaptiveRetriever(spec, seed=seed).fit(lib.store())
    knn = KNNRetriever(spec, seed=seed).fit(lib.store())
    w = ada.model_.fit.weights
    return held_out_error(ada, lib.store(), y, xq, yq), held_out_error(knn, lib.store(), y, xq, yq), w


def test_learned_weights_pick_the_relevant_features_and_beat_knn():
    results = [compare(sparse_task, 150, seed) for seed in range(3)]
    for ada, knn, w in results:
        assert w[:3].sum() / w.sum() > 0.8       # x0..x2 carry the weight (equal weights: 3/8)
        assert ada < knn
    assert np.mean([r[0] for r in results]) < 0.7 * np.mean([r[1] for r in results])


def test_no_harm_when_every_feature_matters():
    results = [compare(dense_task, 40, seed) for seed in range(6)]
    diff = np.array([ada - knn for ada, knn, _ in results])
    # not worse than kNN beyond the seed-to-seed noise of the difference
    assert diff.mean() <= 2 * diff.std(ddof=1) / math.sqrt(len(diff)) + 1e-9
    knn_mean = np.mean([r[1] for r in results])
    assert diff.mean() < 0.1 * knn_mean


def test_collapse_falls_back_to_equal_weights():
    rng = np.random.default_rng(0)
    spec = parse_spec(synthetic_spec(4))
    x = rng.uniform(0, 1, (30, 4))
    lib = fitted_library(spec, x, np.full(30, 0.5))  # one solution for every problem: nothing to learn
    fit = AdaptiveRetriever(spec).fit(lib.store()).model_.fit
    np.testing.assert_array_equal(fit.weights, np.ones(4))
    assert fit.fallback or fit.shrinkage == math.inf


def test_collapsed_fit_without_shrinkage_is_flagged_and_uses_equal_weights():
    from learner.weights import WeightLearner

    rng = np.random.default_rng(4)
    K, n = 4, 40
    D = rng.uniform(0, 1, (K, n, n)).astype(np.float32)
    Y = np.zeros((n, n), np.float32)  # every solution the same: the best fit is w = 0
    rows = np.arange(n)
    fit = WeightLearner([True] * K, [0.0] * K, lambdas=(0.0,)).fit(D, Y, rows, rows)
    assert fit.fallback and fit.shrinkage == 0.0
    np.testing.assert_array_equal(fit.weights, np.ones(K))


def test_fixed_weights_are_kept():
    rng = np.random.default_rng(1)
    text = synthetic_spec(8).replace('<feature name="x7" type="float">', '<feature name="x7" type="float" weight="2.5">')
    spec = parse_spec(text)
    x, y, _ = sparse_task(120, rng)
    lib = fitted_library(spec, x, y)
    fit = AdaptiveRetriever(spec).fit(lib.store()).model_.fit
    assert fit.weights[7] == 2.5
    assert fit.weights[:3].sum() > fit.weights[3:7].sum()


def test_warm_start_keeps_lambda_and_weights():
    rng = np.random.default_rng(2)
    spec = parse_spec(synthetic_spec(8))
    x, y, _ = sparse_task(120, rng)
    lib = fitted_library(spec, x, y)
    r = AdaptiveRetriever(spec, seed=0).fit(lib.store())
    first = r.model_.fit
    assert first.cv_errors and first.n_cv == 120
    x1, y1, _ = sparse_task(1, rng)
    lib.add_cases(synthetic_packets(x1, y1))
    r.fit(lib.store())
    second = r.model_.fit
    assert second.cv_errors == {} and second.shrinkage == first.shrinkage and second.n_cases == 121
    assert np.abs(second.weights - first.weights).sum() < 0.25 * first.weights.sum()
    # growing by a tenth runs the cross-validation again, so the lambda in force is never stale
    x2, y2, _ = sparse_task(12, rng)
    lib.add_cases(synthetic_packets(x2, y2))
    r.fit(lib.store())
    assert r.model_.fit.cv_errors and r.model_.fit.n_cv == 133


def brute_force_nnls(G, h):
    """The exact minimiser by trying every set of free variables (intercept always free)."""
    best, best_val = None, np.inf
    dim = len(h)
    for free_rest in itertools.product([False, True], repeat=dim - 1):
        free = np.array([True, *free_rest])
        theta = np.zeros(dim)
        theta[free] = np.linalg.lstsq(G[np.ix_(free, free)], h[free], rcond=None)[0]
        if np.any(theta[1:] < -1e-12):
            continue
        val = theta @ G @ theta - 2 * h @ theta
        if val < best_val:
            best, best_val = theta, val
    return best


@pytest.mark.parametrize("seed", range(8))
def test_solver_matches_the_exact_constrained_minimum(seed):
    rng = np.random.default_rng(seed)
    X = np.hstack([np.ones((60, 1)), rng.uniform(0, 1, (60, 5)) * rng.uniform(0.01, 10, 5)])
    y = X[:, 1:] @ rng.normal(0, 1, 5) + rng.normal(0, 0.1, 60)
    G, h = X.T @ X / 60, X.T @ y / 60
    np.testing.assert_allclose(solve_nonneg_ls(G, h), brute_force_nnls(G, h), atol=1e-6)


def test_reuse_outcome_target_learns_from_trials():
    """F2: every demonstration has the same solution (F1 has nothing to learn), but the robot's trials
    failed whenever the reused case differed from the problem in x1."""
    rng = np.random.default_rng(3)
    base = synthetic_spec(3).replace("<retrieval strategy", '<outcome packet="r"><score>number(/r/@s)</score>'
                                     "</outcome><retrieval target=\"reuse-outcome\" strategy")
    spec = parse_spec(base)
    x = rng.uniform(0, 1, (40, 3))
    lib = fitted_library(spec, x, np.full(40, 0.5))
    demos = lib.store()
    for _ in range(120):
        q = rng.uniform(0, 1, 3)
        j = int(rng.integers(0, 40))
        miss = abs(q[1] - x[j, 1])
        score = 10000.0 * max(0.0, 1.0 - 3.0 * miss)
        packets = synthetic_packets(q[None, :], [0.5])[0]
        lib.add_trial(packets[0], packets[1], Outcome(score), reused=int(demos.ids[j]))
    r = AdaptiveRetriever(spec, seed=0).fit(demos, lib.store("trial"))
    w = r.model_.fit.weights
    assert w[1] > w[0] + w[2]
    f1 = AdaptiveRetriever(parse_spec(synthetic_spec(3)), seed=0).fit(demos, lib.store("trial"))
    np.testing.assert_array_equal(f1.model_.fit.weights, np.ones(3))  # F1 alone learns nothing here


def spearman(a, b) -> float:
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    return float(np.corrcoef(ra, rb)[0, 1])


def test_predicted_error_ranks_the_actual_error():
    """g-hat, the confidence returned with each retrieval, is higher where the reused solution is worse,
    so asking for help on the least confident 30 % leaves a lower error on the rest."""
    rng = np.random.default_rng(5)
    spec = parse_spec(synthetic_spec(8))
    x, y, _ = sparse_task(200, rng)
    lib = fitted_library(spec, x, y)
    r = AdaptiveRetriever(spec, seed=0).fit(lib.store())
    xq, _, yq = sparse_task(300, rng)
    span = np.ptp(y)
    conf, err = [], []
    for q, t in zip(xq, yq):
        got = r.query({f"x{j}": float(v) for j, v in enumerate(q)}, 1)
        conf.append(got.confidence)
        err.append(abs(y[got.rows[0]] - t) / span)
    conf, err = np.array(conf), np.array(err)
    assert np.all((conf >= 0) & (conf <= 1)) and conf.std() > 0
    assert spearman(conf, err) > 0.2
    confident = conf <= np.quantile(conf, 0.7)
    assert err[confident].mean() < 0.95 * err.mean()


def test_cross_validation_keeps_twins_in_one_fold():
    """Near-duplicate cases (the same state demonstrated twice) are one group: they share a fold, so
    no held-out case is retrieved by its own twin, and the folds stay balanced."""
    from learner.weights import WeightLearner

    rng = np.random.default_rng(8)
    spec = parse_spec(synthetic_spec(8))
    x, y, _ = sparse_task(60, rng)
    x = np.repeat(x, 2, axis=0)  # every state twice, the teacher's shot a little different each time
    y = np.repeat(y, 2) + rng.normal(0, 0.05, 120)
    lib = fitted_library(spec, x, y)
    r = AdaptiveRetriever(spec, seed=0)
    from learner.retrieval import FeatureSpace
    space = FeatureSpace(spec, lib.store())
    anchors, cands, D, Y = r.pairs(space, lib.store(), 120)
    wl = WeightLearner([True] * 8, [0.0] * 8, seed=0)
    allowed = anchors[:, None] != cands[None, :]
    from learner.weights import scores
    fold_a, fold_c = wl.folds_of(scores(D, wl.equal), allowed, anchors, cands)
    twin_of = {int(row): int(row) ^ 1 for row in cands}  # rows 2i and 2i+1 are twins
    fold = dict(zip(map(int, cands), fold_c))
    assert all(fold[row] == fold[twin_of[row]] for row in fold)
    assert all(f == fold[int(a)] for a, f in zip(anchors, fold_a))
    sizes = np.bincount(fold_c)
    assert len(sizes) == 5 and sizes.max() - sizes.min() <= 2


def test_held_out_error_measures_unseen_states_when_every_state_was_shown_twice():
    """With per-case folds a held-out case is retrieved by its own twin whatever the weights: the
    held-out error drops to the noise between twins, alike for every lambda, and the most shrunk one
    wins. Grouped folds hold twins out together, so the error is that of states the library has not
    seen (as without twins) and the learned weights are kept."""
    spec = parse_spec(synthetic_spec(8))
    for seed in range(4):
        rng = np.random.default_rng(seed)
        x, y, _ = sparse_task(40, rng)
        single = AdaptiveRetriever(spec, seed=seed).fit(fitted_library(spec, x, y).store()).model_.fit
        x2, y2 = np.repeat(x, 2, axis=0), np.repeat(y, 2) + rng.normal(0, 0.05, 80)
        twin = AdaptiveRetriever(spec, seed=seed).fit(fitted_library(spec, x2, y2).store()).model_.fit
        assert twin.cv_errors[math.inf] >= 0.8 * single.cv_errors[math.inf]
        assert twin.shrinkage < math.inf and twin.weights[:3].sum() > 0.6 * twin.weights.sum()


def test_held_out_error_of_equally_near_cases_is_their_mean_whatever_their_order():
    """A held-out case with two equally near training cases scores the mean of their errors (what a
    random tie-break would expect), not the error of whichever comes first."""
    from learner.weights import WeightLearner

    D = np.zeros((1, 1, 3), np.float32)
    D[0, 0] = [0.2, 0.2, 0.9]
    for Y in (np.array([[0.0, 1.0, 0.3]], np.float32), np.array([[1.0, 0.0, 0.3]], np.float32)):
        err = WeightLearner([True], [0.0])._held_out_errors(D, Y, np.ones((1, 3), bool), [np.ones(1)])
        np.testing.assert_allclose(err, [[0.5]])


def paper_lwr(D, Y, k_e=10, passes=3, steps=4000) -> np.ndarray:
    """The paper's LWR (Section IV-C) written out plainly: every case is a query point, E its k_e nearest
    cases under the current weights; w = (w0, w1..wK) minimises 1/2 sum over E of (Delta - w0 - w.d)^2 by
    gradient descent (kept >= 0); then E is restated and the descent repeated."""
    K, m, c = D.shape
    theta = np.r_[0.0, np.ones(K)]
    for _ in range(passes):
        s = np.einsum("k,kmc->mc", theta[1:], D.astype(float))
        np.fill_diagonal(s, np.inf)
        near = np.argsort(s, axis=1)[:, :k_e]
        rows = np.repeat(np.arange(m), k_e)
        X = np.hstack([np.ones((len(rows), 1)), D[:, rows, near.ravel()].T.astype(float)])
        y = Y[rows, near.ravel()].astype(float)
        step = len(y) / np.linalg.eigvalsh(X.T @ X)[-1]
        for _ in range(steps):
            theta -= step * X.T @ (X @ theta - y) / len(y)
            theta[1:] = np.maximum(theta[1:], 0.0)
    return theta[1:]


def test_lwr_is_the_papers_locally_weighted_regression():
    from learner.retrieval import FeatureSpace, LWRRetriever

    for seed in range(2):
        rng = np.random.default_rng(seed)
        spec = parse_spec(synthetic_spec(8))
        x, y, _ = sparse_task(80, rng)
        store = fitted_library(spec, x, y).store()
        lwr = LWRRetriever(spec, seed=seed).fit(store)
        _, _, D, Y = lwr.pairs(FeatureSpace(spec, store), store, len(store))
        expected = paper_lwr(D, Y)
        got = lwr.model_.fit.weights
        assert lwr.model_.fit.cv_errors == {} and lwr.model_.fit.shrinkage == 0.0
        cosine = got @ expected / (np.linalg.norm(got) * np.linalg.norm(expected))
        assert cosine > 0.995, (got, expected)
        assert got[:3].sum() > 0.7 * got.sum()


def test_a_fold_without_training_pairs_is_skipped_cleanly():
    """Three twins and one other case: holding out the twins leaves a single case to train on, with no
    pair; the fit still ends with finite weights and no numerical warning."""
    import warnings

    spec = parse_spec(synthetic_spec(3))
    x = np.array([[0.2, 0.5, 0.5]] * 3 + [[0.9, 0.1, 0.4]])
    lib = fitted_library(spec, x, np.array([0.1, 0.15, 0.12, 0.8]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = AdaptiveRetriever(spec, seed=0).fit(lib.store()).model_.fit
    assert np.all(np.isfinite(fit.weights)) and np.all(np.isfinite(fit.calibration))
