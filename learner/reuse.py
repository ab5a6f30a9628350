"""Reuse: adapting the k retrieved solutions into the one the robot performs.

- `weighted-mean`: each solution feature is combined over the k cases with weights by similarity
  (1 - weighted distance / sum of weights): numbers by the weighted mean (ints rounded), features with
  the `circular` metric by the weighted circular mean (so 179 and -179 give 180, not 0), bools and
  strings by weighted vote, vectors component by component, point sets from the nearest case.
- `best-outcome`: the solution of the retrieved case with the best recorded outcome (log score, then
  success, then pigs killed; cases never revised rank last; the nearest wins ties).
"""
from __future__ import annotations

import math

import numpy as np

from learner.columns import CaseStore


def similarity_weights(distances, weights) -> np.ndarray:
    """Reuse weights of the retrieved cases from their weighted distances (each d_k <= 1, so a
    distance never exceeds the sum of the weights)."""
    total = float(np.sum(weights)) or 1.0
    sim = np.clip(1.0 - np.asarray(distances, float) / total, 0.0, 1.0) + 1e-9
    return sim / sim.sum()


def weighted_mean(values, weights) -> float:
    return float(np.dot(np.asarray(values, float), weights) / np.sum(weights))


def circular_mean(values, weights, period: float = 360.0) -> float:
    """Weighted mean direction, in (-period/2, period/2]."""
    theta = np.asarray(values, float) * (2.0 * math.pi / period)
    angle = math.atan2(float(np.dot(np.sin(theta), weights)), float(np.dot(np.cos(theta), weights)))
    mean = angle * period / (2.0 * math.pi)
    return period / 2.0 if mean <= -period / 2.0 + 1e-12 else mean


def weighted_vote(values, weights):
    """The value with the largest total weight (the first retrieved wins a tie)."""
    totals: dict = {}
    for v, w in zip(values, weights):
        totals[v] = totals.get(v, 0.0) + float(w)
    return max(totals, key=lambda v: (totals[v], -list(totals).index(v)))


def _combine(feature, values: list, weights):
    if feature.type == "pointset":
        return values[0]
    if feature.type == "vector":
        inner = type(feature)(name=feature.name, type=feature.of, extract=feature.extract,
                              metric="equality" if feature.of in ("bool", "string") else feature.metric,
                              params=feature.params)
        return tuple(_combine(inner, [v[i] for v in values], weights) for i in range(feature.length))
    if feature.type in ("bool", "string"):
        return weighted_vote(values, weights)
    if feature.metric == "circular":
        return circular_mean(values, weights, dict(feature.params).get("period", 360.0))
    mean = weighted_mean(values, weights)
    return int(round(mean)) if feature.type == "int" else mean


def adapt(spec, store: CaseStore, rows, distances, weights, method: str | None = None) -> dict:
    """The adapted solution (feature name -> value) from the retrieved rows of the store."""
    method = method or spec.reuse
    rows = list(rows)
    if method == "best-outcome":
        return store.solution_value(best_outcome_row(store, rows))
    if method != "weighted-mean":
        raise ValueError(f"unknown reuse method {method!r}; known: weighted-mean, best-outcome")
    sim = similarity_weights(distances, weights)
    solutions = [store.solution_value(r) for r in rows]
    return {f.name: _combine(f, [s[f.name] for s in solutions], sim) for f in spec.solution}


def best_outcome_row(store: CaseStore, rows) -> int:
    outcomes = store.outcomes

    def key(i_row):
        i, row = i_row
        score, killed, success = outcomes[row]
        if not np.isfinite(score):
            return (1, 0.0, 0.0, 0.0, i)
        return (0, -math.log10(1.0 + max(score, 0.0)), -success, -killed, i)

    return min(enumerate(rows), key=key)[1]
