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
from dataclasses import dataclass, field

import numpy as np

from learner.columns import CaseStore
from learner.metrics import PointSets

RIDGE = 0.1  # the local linear fit's shrinkage of its slopes, relative to the inputs' spread


def similarity_weights(distances, weights) -> np.ndarray:
    """Reuse weights of the retrieved cases from their weighted distances (each d_k <= 1, so a
    distance never exceeds the sum of the weights), along the last axis; an infinite distance (no case
    there) weighs 0."""
    total = float(np.sum(weights)) or 1.0
    d = np.asarray(distances, float)
    sim = np.where(np.isfinite(d), np.clip(1.0 - d / total, 0.0, 1.0) + 1e-9, 0.0)
    return sim / sim.sum(axis=-1, keepdims=True)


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


def adapt(spec, store: CaseStore, rows, distances, weights, method: str | None = None,
          solutions: list[dict] | None = None) -> dict:
    """The adapted solution (feature name -> value) from the retrieved rows of the store; `solutions`,
    the rows' solutions already adapted to the query (default: as stored)."""
    method = method or spec.reuse
    rows = list(rows)
    solutions = solutions if solutions is not None else [store.solution_value(r) for r in rows]
    if method == "best-outcome":
        return solutions[rows.index(best_outcome_row(store, rows))]
    if method != "weighted-mean":
        raise ValueError(f"unknown reuse method {method!r}; known: weighted-mean, best-outcome")
    sim = similarity_weights(distances, weights)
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


# ---------------------------------------------------------------- adapting to the query

def followed(points, case_points, query_points, scale: float) -> list[tuple]:
    """A solution's points moved to the query: each with the problem point of the case nearest it, by
    that point's move to the query's problem point nearest it (unmoved where either is beyond `scale`:
    nothing there corresponds)."""
    if not len(points):
        return []
    dim = len(points[0])
    moved = follow_points(*(padded([v], dim) for v in (points, case_points, query_points)), scale)[0]
    return [tuple(map(float, p)) for p in moved]


def padded(values: list, dim: int | None = None) -> np.ndarray:
    """Point set values (lists of points) as one (n, P, dim) float array, NaN beyond each set's count."""
    dim = dim or next((len(p) for v in values for p in v), 1)
    out = np.full((len(values), max((len(v) for v in values), default=0), dim), np.nan)
    for i, v in enumerate(values):
        if len(v):
            out[i, :len(v)] = np.asarray(v, float).reshape(len(v), dim)
    return out


def _nearest_point(points: np.ndarray, others: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point of (n, a, dim), the index and distance of the nearest of (n, b, dim) in the same
    row (NaN padding never nearest; distance inf when the row has none)."""
    if others.shape[1] == 0:
        return np.zeros(points.shape[:2], np.int64), np.full(points.shape[:2], np.inf)
    d = np.linalg.norm(points[:, :, None, :] - others[:, None, :, :], axis=3)
    d = np.where(np.isnan(d), np.inf, d)
    j = np.argmin(d, axis=2)
    return j, np.take_along_axis(d, j[..., None], axis=2)[..., 0]


def follow_points(points: np.ndarray, case_points: np.ndarray, query_points: np.ndarray,
                  scale: float) -> np.ndarray:
    """`followed` over many rows at once, on NaN-padded (n, P, dim) arrays of the solution points, the
    case's problem points and the query's problem points; (n, P, dim), padding left NaN."""
    n, _, dim = points.shape
    case_points = case_points.reshape(n, -1, dim)
    query_points = query_points.reshape(n, -1, dim)
    ic, dc = _nearest_point(points, case_points)
    c = np.take_along_axis(case_points, ic[..., None], axis=1) if case_points.shape[1] else points
    iq, dq = _nearest_point(c, query_points)
    q = np.take_along_axis(query_points, iq[..., None], axis=1) if query_points.shape[1] else c
    move = (dc <= scale) & (dq <= scale)
    return np.where(move[..., None], points + (q - c), points)


def numeric_design(spec, space, weights, columns: dict, rows) -> np.ndarray:
    """(n, F) the numeric problem features that carry weight, at the given rows of the problem columns
    (a store's, or a query's), each over its metric's span and times its retrieval weight (what the
    metric counts as a difference): the inputs of the local linear fit of a solution on the problem."""
    cols = []
    for f, w in zip(spec.problem, weights):
        if w > 0 and f.type in ("int", "float"):
            p = space.params[f.name]
            span = (p["max"] - p["min"]) if "min" in p and "max" in p else p.get("period", 1.0)
            cols.append(np.asarray(columns[f.name].data(rows), float) * (w / (span or 1.0)))
    return np.stack(cols, axis=1) if cols else np.zeros((len(rows), 0))


def solution_delta(feature, values, origin) -> np.ndarray:
    """values - origin (broadcast) for a numeric solution feature, the short way round for a circular one."""
    d = np.asarray(values, float) - np.asarray(origin, float)
    if feature.metric == "circular":
        period = dict(feature.params).get("period", 360.0)
        d = np.mod(d + period / 2.0, period) - period / 2.0
    return d


def linear_slopes(X: np.ndarray, y: np.ndarray, sim: np.ndarray, ridge: float = RIDGE) -> np.ndarray:
    """Slopes of the similarity-weighted ridge fit y ~ c + X b over neighbourhoods, b shrunk towards 0
    by `ridge` times the mean spread of the inputs (so a direction the neighbours barely vary in gets
    a small correction, not a wild one). X (A, M, F), y and sim (A, M) for A neighbourhoods of M
    cases (sim 0: no case there); (A, F)."""
    A_, M, F = X.shape
    if F == 0 or M < 2:
        return np.zeros((A_, F))
    w = sim / np.maximum(sim.sum(axis=1, keepdims=True), 1e-300)
    Xc = X - np.einsum("am,amf->af", w, X)[:, None, :]
    yc = y - np.einsum("am,am->a", w, y)[:, None]
    G = np.einsum("am,amf,amg->afg", w, Xc, Xc)
    G += (ridge * np.einsum("aff->a", G)[:, None, None] / F + 1e-12) * np.eye(F)
    return np.linalg.solve(G, np.einsum("am,amf,am->af", w, Xc, yc)[..., None])[..., 0]


@dataclass(frozen=True)
class Adaptation:
    """How the adaptive learner adapts a retrieved solution to the query, as checked on its library:
    `follow`, the solution point sets moved with the problem points they follow; `linear`, the numeric
    solution features corrected by a local linear fit on the numeric problem features; `checks`, per
    feature tried, (error copying, error adapting, held-out cases) of the nearest case's solution."""
    follow: frozenset = frozenset()
    linear: frozenset = frozenset()
    checks: dict = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(self.follow or self.linear)


def adaptable(spec) -> tuple[list, list]:
    """The solution features that can adapt: point sets that follow a problem point set, and numbers."""
    follow = [f for f in spec.solution if f.follows is not None]
    linear = [f for f in spec.solution if f.type in ("int", "float") and f.metric in ("range", "circular")]
    return follow, linear


def adapt_one(spec, space, store, row: int, query: dict, adaptation: Adaptation, slopes: dict,
              x_row=None, x_query=None) -> dict:
    """The solution of the store's `row` adapted to the query problem: followed point sets moved, numeric
    features corrected by `slopes` (feature -> b) times the query's numeric difference from the row."""
    sol = store.solution_value(row)
    for f in spec.solution:
        if f.name in adaptation.follow:
            scale = float(dict(next(p for p in spec.problem if p.name == f.follows).params).get("scale", np.inf))
            sol[f.name] = followed(sol[f.name], store.problem[f.follows].value(row), query[f.follows], scale)
        elif f.name in adaptation.linear and f.name in slopes and x_row is not None:
            value = sol[f.name] + float(slopes[f.name] @ (x_query - x_row))
            sol[f.name] = int(round(value)) if f.type == "int" else value
    return sol


def point_sets(values: list, dim: int) -> PointSets:
    """Point set values (lists of points) as the `PointSets` a metric takes."""
    points = padded(values, dim)
    if points.shape[1] == 0:
        points = np.full((len(values), 1, dim), np.nan)
    return PointSets.from_points(points, np.array([len(v) for v in values]))


def value_distances(space, feature, a: list, b: list) -> np.ndarray:
    """The solution metric between values a[i] and b[i] of one solution feature."""
    metric, params = dict(space.solution)[feature], space.solution_params[feature.name]
    if feature.type == "pointset":
        a, b = (v if isinstance(v, PointSets) else point_sets(v, len(feature.coords)) for v in (a, b))
        return metric(a, b, **params)
    return metric(np.asarray(a, float), np.asarray(b, float), **params)


def check_adaptation(spec, space, store, weights, anchors, near, near_scores, min_gain: float = 1.0) -> Adaptation:
    """Which adaptations pay, measured on the library: each held-out anchor's nearest case (`near[i]`,
    its nearest non-twin cases, nearest first, with their weighted distances) is adapted to the anchor's
    problem, and copying and adapting are compared by the feature's metric with the anchor's own
    solution. An adaptation is used where its mean gain exceeds `min_gain` standard errors."""
    follow_fs, linear_fs = adaptable(spec)
    keep = [i for i, nb in enumerate(near) if len(nb)]
    if not (follow_fs or linear_fs) or len(keep) < 4:
        return Adaptation()
    a = np.asarray(anchors)[keep]
    j = np.array([near[i][0] for i in keep])
    adapted, copied, own = {}, {}, {}
    for f in follow_fs:
        scale = float(dict(next(p for p in spec.problem if p.name == f.follows).params).get("scale", np.inf))
        sol, prob = store.solution[f.name], store.problem[f.follows]
        own[f], copied[f] = sol.data(a), sol.data(j)
        moved = follow_points(sol.padded(j), prob.padded(j), prob.padded(a), scale)
        adapted[f] = PointSets.from_points(moved, copied[f].counts)
    if linear_fs:
        X = numeric_design(spec, space, weights, store.problem, np.arange(len(store)))
        M = max(len(near[i]) for i in keep)
        rows = np.zeros((len(keep), M), np.int64)
        dist = np.full((len(keep), M), np.inf)
        for n, i in enumerate(keep):
            rows[n, :len(near[i])] = near[i]
            dist[n, :len(near[i])] = near_scores[i]
        sim = similarity_weights(dist, weights)
        for f in linear_fs:
            values = np.asarray(store.solution[f.name].data(np.arange(len(store))), float)
            slopes = linear_slopes(X[rows], solution_delta(f, values[rows], values[rows[:, :1]]) * (sim > 0), sim)
            own[f], copied[f] = values[a], values[j]
            adapted[f] = values[j] + np.einsum("af,af->a", slopes, X[a] - X[j])
    checks, follow, linear = {}, set(), set()
    for f in follow_fs + linear_fs:
        copy_err = value_distances(space, f, own[f], copied[f])
        gain = copy_err - value_distances(space, f, own[f], adapted[f])
        se = gain.std(ddof=1) / math.sqrt(len(gain))
        checks[f.name] = (float(copy_err.mean()), float(copy_err.mean() - gain.mean()), len(gain))
        if gain.mean() > 0 and gain.mean() > min_gain * se:
            (follow if f in follow_fs else linear).add(f.name)
    return Adaptation(frozenset(follow), frozenset(linear), checks)


def local_slopes(spec, store, linear_fs, X, rows, distances, weights) -> dict:
    """Per numeric solution feature, the local linear fit's slopes over the neighbourhood `rows`."""
    if not linear_fs or X.shape[1] == 0 or len(rows) < 2:
        return {}
    sim = similarity_weights(distances, weights)[None, :]
    rows = np.asarray(rows)
    out = {}
    for f in linear_fs:
        values = np.asarray(store.solution[f.name].data(rows), float)
        out[f.name] = linear_slopes(X[rows][None], solution_delta(f, values, values[0])[None], sim)[0]
    return out
