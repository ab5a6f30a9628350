"""The k cases nearest to one query, exactly, with the costly features computed on few cases.

A case's score is the weighted sum of its per-feature distances, each in [0, 1]. Point-set features
cost tens of vector operations per case, every other feature a few, so the cheap features are summed
over the whole store first: with the point sets' weights >= 0 that sum is a lower bound of the score
(rounded addition is monotonic, so the bound holds in floating point too). The exact scores of the few cases with the
smallest bounds give an upper bound of the k-th smallest score; only cases whose lower bound is
within it can be among the k nearest or tie with the k-th, and only they get the costly features.
Their exact scores are summed in the spec's feature order as over the whole store, so the scores, the
order and the tie-break (`select` runs on the candidates in row order) are those of the full
computation, bit for bit.
"""
from __future__ import annotations

import numpy as np

from learner.columns import PointSetColumn

SEED_ROWS = 64            # cases (smallest lower bounds) whose exact scores give the first cut
MARGIN = 1e-9             # relative slack on the cut: covers any tie tolerance of `select`


def nearest(space, qcols: dict, store, n: int, weights, k: int, select):
    """(rows, scores, per-feature distances (k, K)) of the k nearest of the store's first n cases,
    nearest first; `select(scores)` picks positions from scores (nearest first, ties broken)."""
    weights = np.asarray(weights, float)
    costly = np.array([isinstance(store.problem[f.name], PointSetColumn) for f, _ in space.problem])
    seed = max(SEED_ROWS, 2 * k)
    if not costly.any() or (weights[costly] < 0).any() or n <= 2 * seed:   # no bound: score every case
        return _scored(space, qcols, store, weights, slice(0, n), {}, select)
    cheap = {i: _distance(space, qcols, store, i, slice(0, n)) for i, c in enumerate(costly) if not c}
    lower = np.zeros(n)
    for i, d in cheap.items():
        if weights[i]:
            lower += weights[i] * d
    first = np.argpartition(lower, seed - 1)[:seed]
    scores = _scores(_features(space, qcols, store, first, cheap), weights, len(first))
    cut = float(np.partition(scores, k - 1)[k - 1])   # >= the k-th smallest score of the whole store
    candidates = np.flatnonzero(lower <= cut + MARGIN * max(1.0, abs(cut)))
    return _scored(space, qcols, store, weights, candidates, cheap, select)


def _scored(space, qcols, store, weights, rows, cheap, select):
    per_feature = _features(space, qcols, store, rows, cheap)
    scores = _scores(per_feature, weights, len(per_feature[0]) if per_feature else 0)
    pick = select(scores)
    chosen = pick if isinstance(rows, slice) else rows[pick]   # the slice starts at row 0
    return chosen, scores[pick], np.stack([d[pick] for d in per_feature], axis=1)


def _features(space, qcols, store, rows, cheap) -> list[np.ndarray]:
    """Per feature, the distances of the query to `rows`, taken from `cheap` (whole-store distances)
    where computed."""
    return [cheap[i][rows] if i in cheap else _distance(space, qcols, store, i, rows)
            for i in range(len(space.problem))]


def _distance(space, qcols, store, i: int, rows) -> np.ndarray:
    f, metric = space.problem[i]
    return qcols[f.name].distance(metric, space.params[f.name], 0, store.problem[f.name], rows)


def _scores(per_feature, weights, n: int) -> np.ndarray:
    """sum_k w_k d_k in feature order, the zero weights skipped (the whole store's very arithmetic)."""
    s = np.zeros(n)
    for w, d in zip(weights, per_feature):
        if w:
            s += w * d
    return s
