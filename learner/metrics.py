"""The distance metrics a feature spec can name, in a registry users extend from Python.

A metric is an elementwise, vectorised function `fn(a, b, **params) -> ndarray` returning one distance in
[0, 1] per row; `a` and `b` broadcast (the query is one row against the whole library). What `a` and `b`
are depends on the feature's type:

- int, float, bool: float arrays of shape (n,) (bool as 0/1);
- string: object arrays of `str` (the library calls the metric on distinct value pairs only);
- vector: arrays of shape (n, length) (float, or object for strings);
- pointset: `PointSets` (float32 coordinate planes, NaN-padded, and counts).

`register_metric(name, fn, types=..., params=...)` adds one; `params` maps each parameter name to its
default (`REQUIRED` for none). An `auto` function may fill unset parameters from the library's values
(the range of a number, for instance) each time the learner fits.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

REQUIRED = object()  # a parameter without a default

NUMBER_TYPES = frozenset({"int", "float", "bool"})
VECTOR_NUMBER_TYPES = frozenset({"vector:int", "vector:float", "vector:bool"})
ALL_TYPES = frozenset(NUMBER_TYPES | {"string", "pointset"} | VECTOR_NUMBER_TYPES | {"vector:string"})


@dataclass(frozen=True)
class PointSets:
    """Variable-length point sets of a column: `planes` (dim, P, n) float32 coordinates, each
    (coordinate, slot) contiguous over the rows, NaN in the slots beyond a set's count; `counts` (n,)."""
    planes: np.ndarray
    counts: np.ndarray

    @classmethod
    def from_points(cls, points, counts) -> "PointSets":
        """From points (n, P, dim), NaN-padded."""
        return cls(np.ascontiguousarray(np.transpose(np.asarray(points), (2, 1, 0)), dtype=np.float32),
                   np.asarray(counts))

    @property
    def points(self) -> np.ndarray:
        """(n, P, dim) view of the same coordinates."""
        return np.transpose(self.planes, (2, 1, 0))

    def __len__(self) -> int:
        return len(self.counts)


@dataclass(frozen=True)
class Metric:
    name: str
    fn: Callable
    types: frozenset
    params: dict = field(default_factory=dict)
    auto: Callable | None = None  # auto(values, params) -> params with the unset ones filled
    check: Callable | None = None  # check(params) -> message when the spec's parameters cannot work
    pairwise: Callable | None = None  # pairwise(a, b, **params) -> (len(a), len(b)): fn over every pair

    def resolve(self, params: dict, values) -> dict:
        """The full parameter set: spec values, then `auto` from the library values, then defaults."""
        merged = {k: v for k, v in self.params.items() if v is not REQUIRED and v is not None}
        merged.update({k: v for k, v in params.items() if v is not None})
        if self.auto is not None:
            merged = self.auto(values, merged)
        return merged

    def __call__(self, a, b, **params) -> np.ndarray:
        return _clipped(self.fn(a, b, **params))

    def all_pairs(self, a, b, **params) -> np.ndarray:
        """(len(a), len(b)) distances of every a[i] to every b[j], with `pairwise` (None without it)."""
        return None if self.pairwise is None else _clipped(self.pairwise(a, b, **params))


def _clipped(d) -> np.ndarray:
    d = np.array(d, dtype=np.float64)  # a copy: clipped in place below
    # a user metric that strays outside [0, 1] or returns NaN is held to the contract here
    # (fmin/fmax ignore NaN, so NaN becomes 1)
    np.fmin(d, 1.0, out=d)
    return np.fmax(d, 0.0, out=d)


_REGISTRY: dict[str, Metric] = {}


def register_metric(name: str, fn: Callable, types=("float", "int"), params: dict | None = None,
                    auto: Callable | None = None, check: Callable | None = None,
                    replace: bool = False, pairwise: Callable | None = None) -> Metric:
    """Add a metric under `name` for the given feature types (see module doc); returns it. `pairwise`,
    optional, computes the same distances for every pair of two sets of values at once (the weight fit
    needs all pairs of cases)."""
    types = frozenset(types)
    unknown = types - ALL_TYPES
    if unknown:
        raise ValueError(f"metric {name!r}: unknown feature type(s) {sorted(unknown)}; known: {sorted(ALL_TYPES)}")
    if name in _REGISTRY and not replace:
        raise ValueError(f"metric {name!r} is already registered (pass replace=True to replace it)")
    metric = Metric(name, fn, types, dict(params or {}), auto, check, pairwise)
    _REGISTRY[name] = metric
    return metric


def get_metric(name: str) -> Metric:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown metric {name!r}; known: {', '.join(sorted(_REGISTRY))}") from None


def metric_names() -> list[str]:
    return sorted(_REGISTRY)


# ---------------------------------------------------------------- numbers


def _span(lo, hi) -> float:
    span = float(hi) - float(lo)
    return span if span > 0 else 1.0


def range_distance(a, b, min=0.0, max=1.0):
    """|a - b| over the feature's range."""
    return np.abs(np.asarray(a, float) - np.asarray(b, float)) / _span(min, max)


def robust_range(values, params: dict) -> dict:
    """Fill an unset min/max with the 5-95 % quantile range of the library's values (robust to one
    outlier rescaling every distance), falling back to the full range, then to [0, 1]."""
    if "min" in params and "max" in params:
        return params
    v = np.asarray(values, float).reshape(-1)
    v = v[np.isfinite(v)]
    lo, hi = (0.0, 1.0)
    if v.size:
        lo, hi = np.quantile(v, [0.05, 0.95])
        if hi <= lo:
            lo, hi = v.min(), v.max()
        if hi <= lo:
            lo, hi = lo, lo + 1.0
    out = dict(params)
    out.setdefault("min", float(lo))
    out.setdefault("max", float(hi))
    return out


def circular_distance(a, b, period=360.0):
    """Angular difference, the short way round, over half the period (so opposite angles are 1)."""
    half = float(period) / 2.0
    diff = np.mod(np.asarray(a, float) - np.asarray(b, float) + half, float(period)) - half
    return np.abs(diff) / half


def equality_distance(a, b):
    """0 when equal, else 1 (any scalar type)."""
    return (np.asarray(a) != np.asarray(b)).astype(np.float64)


# ---------------------------------------------------------------- strings


def levenshtein(s: str, t: str) -> int:
    if len(s) < len(t):
        s, t = t, s
    prev = list(range(len(t) + 1))
    for i, cs in enumerate(s, 1):
        cur = [i]
        for j, ct in enumerate(t, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (cs != ct)))
        prev = cur
    return prev[-1]


def edit_distance(a, b):
    """Levenshtein distance over the longer string's length."""
    a, b = np.broadcast_arrays(np.asarray(a, object), np.asarray(b, object))
    out = np.empty(a.shape, float)
    for i, (s, t) in enumerate(zip(a.ravel(), b.ravel())):
        longest = max(len(s), len(t))
        out.flat[i] = levenshtein(s, t) / longest if longest else 0.0
    return out


# ---------------------------------------------------------------- vectors


def hamming_distance(a, b):
    """Share of components that differ."""
    return np.mean(np.asarray(a) != np.asarray(b), axis=-1)


def euclidean_distance(a, b, scale=1.0):
    """Euclidean norm of the difference over `scale` (the distance counted as fully different)."""
    return np.linalg.norm(np.asarray(a, float) - np.asarray(b, float), axis=-1) / float(scale)


def vector_spread(values, params: dict) -> dict:
    """Fill an unset scale with the norm of the per-component 5-95 % ranges."""
    if "scale" in params:
        return params
    v = np.asarray(values, float)
    scale = 1.0
    if v.ndim == 2 and len(v):
        lo, hi = np.nanquantile(v, [0.05, 0.95], axis=0)
        scale = float(np.linalg.norm(hi - lo)) or 1.0
    return {**params, "scale": scale}


# ---------------------------------------------------------------- point sets

POINTSET_BLOCK = 8192   # rows per block: the (slots x slots x rows) float32 temporaries stay in cache


def pointset_distance(a: PointSets, b: PointSets, scale=1.0):
    """Symmetric chamfer distance with a cutoff: each point's distance to the nearest point of the other
    set, capped at `scale`, averaged over each set, the two averages averaged, over `scale`. Handles
    different counts; an empty set is 0 from an empty set and 1 from any other."""
    return _pointset_rows(a, b, float(scale))


def _chamfer_sums(A, B, na, nb, scale: float, sum_a, sum_b) -> None:
    """Add to sum_a (sum_b) each row's a (b) points' distances to the nearest point of the other set,
    capped at `scale`, for a block of rows: the squared distances of every a slot to every b slot at
    once (wa, wb, rows), the nearest taken on the squares (sqrt is monotonic: the same value, fewer
    roots); padded slots are NaN and drop out through fmin, which ignores NaN."""
    d2 = np.subtract(B[0][None], A[0][:, None])
    np.multiply(d2, d2, out=d2)
    for axis in range(1, A.shape[0]):
        t = np.subtract(B[axis][None], A[axis][:, None])
        np.multiply(t, t, out=t)
        np.add(d2, t, out=d2)
    for axis, counts, total in ((1, na, sum_a), (0, nb, sum_b)):
        nearest = np.fmin.reduce(d2, axis=axis, initial=np.inf)
        np.sqrt(nearest, out=nearest)
        np.minimum(nearest, scale, out=nearest)
        np.multiply(nearest, np.arange(len(nearest))[:, None] < counts, out=nearest)   # slots past the count: 0
        total += _slot_sums(nearest)


def _slot_sums(x: np.ndarray) -> np.ndarray:
    """Column sums of x (slots, rows), added slot after slot, so a row's sum has the same bits whatever
    rows are beside it. numpy adds along axis 0 of a 2-D array row after row, but a single column is
    summed as a 1-D array, pairwise (other bits from 8 slots on); accumulate is always sequential."""
    return np.add.reduce(x, axis=0) if x.shape[1] > 1 else np.add.accumulate(x, axis=0)[-1]


def _pointset_rows(a: PointSets, b: PointSets, scale: float) -> np.ndarray:
    """Row blocks of POINTSET_BLOCK, each a few float32 vector operations over all point slot pairs; a
    side of one set (the query) broadcasts against every row of the other."""
    na, nb = np.asarray(a.counts), np.asarray(b.counts)
    n = max(len(na), len(nb))
    width_a, width_b = int(na.max(initial=0)), int(nb.max(initial=0))
    A, B = a.planes[:, :width_a], b.planes[:, :width_b]
    sum_a, sum_b = np.zeros(n, np.float32), np.zeros(n, np.float32)
    for lo in range(0, n if width_a and width_b else 0, POINTSET_BLOCK):
        block = slice(lo, lo + POINTSET_BLOCK)
        _chamfer_sums(_rows(A, block), _rows(B, block), _rows(na, block), _rows(nb, block), scale,
                      sum_a[block], sum_b[block])
    d = 0.5 * (sum_a / np.maximum(na, 1) + sum_b / np.maximum(nb, 1)) / scale   # an empty side: set below
    d[(na == 0) | (nb == 0)] = 1.0
    d[(na == 0) & (nb == 0)] = 0.0
    return d


def _rows(x: np.ndarray, block: slice) -> np.ndarray:
    """The block of rows (the last axis) of x, or x itself when it has one row (it broadcasts)."""
    return x if x.shape[-1] == 1 else x[..., block]


def pointset_pairwise(a: PointSets, b: PointSets, scale=1.0):
    """`pointset_distance` of every set of `a` to every set of `b`, (len(a), len(b)): rows with about
    the same number of points go together, and each block loops over its point slots with outer
    differences (an (m, c) array per slot pair, no repeated copies of either side)."""
    scale = float(scale)
    out = np.empty((len(a), len(b)))
    for ia in _count_bins(np.asarray(a.counts)):
        for ib in _count_bins(np.asarray(b.counts)):
            out[np.ix_(ia, ib)] = _chamfer_block(a.planes[:, :, ia], np.asarray(a.counts)[ia],
                                                 b.planes[:, :, ib], np.asarray(b.counts)[ib], scale)
    return out


def _chamfer_block(A, na, B, nb, scale: float) -> np.ndarray:
    """(m, c) chamfer distances between the sets of planes A (dim, P, m) and B (dim, Q, c)."""
    wa, wb = int(na.max(initial=0)), int(nb.max(initial=0))
    m, c = len(na), len(nb)
    if wa == 0 or wb == 0:
        return np.where((na[:, None] == 0) & (nb[None, :] == 0), 0.0, 1.0)
    near_b = np.full((wb, m, c), np.inf, np.float32)  # each b point's distance to the nearest a point
    sum_a = np.zeros((m, c), np.float32)
    d, t = np.empty((m, c), np.float32), np.empty((m, c), np.float32)
    for i in range(wa):
        nearest = np.full((m, c), np.inf, np.float32)  # a point i's distance to the nearest b point
        for j in range(wb):
            np.subtract.outer(A[0, i], B[0, j], out=d)
            np.multiply(d, d, out=d)
            for axis in range(1, A.shape[0]):
                np.subtract.outer(A[axis, i], B[axis, j], out=t)
                np.multiply(t, t, out=t)
                np.add(d, t, out=d)
            np.sqrt(d, out=d)
            np.fmin(nearest, d, out=nearest)  # fmin: NaN (an empty slot) never wins
            np.fmin(near_b[j], d, out=near_b[j])
        np.minimum(nearest, scale, out=nearest)
        sum_a += np.where((i < na)[:, None], nearest, 0.0)
    np.minimum(near_b, scale, out=near_b)
    sum_b = np.where((np.arange(wb)[:, None] < nb[None, :])[:, None, :], near_b, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        dist = 0.5 * (sum_a / na[:, None] + sum_b / nb[None, :]) / scale
    empty_a, empty_b = (na == 0)[:, None], (nb == 0)[None, :]
    return np.where(empty_a & empty_b, 0.0, np.where(empty_a | empty_b, 1.0, dist))


def _count_bins(counts: np.ndarray, min_share: float = 0.1) -> list[np.ndarray]:
    """Positions grouped by count, neighbouring counts merged until a group holds at least `min_share`
    of the positions (few blocks, each with little padding)."""
    order = np.argsort(counts, kind="stable")
    _, starts = np.unique(counts[order], return_index=True)
    bins, begin = [], 0
    for end in [*starts[1:], len(order)]:
        if end - begin >= min_share * len(order) or end == len(order):
            bins.append(order[begin:end])
            begin = end
    return [b for b in bins if len(b)]


def _positive(name: str) -> Callable:
    def check(params: dict):
        if name in params and params[name] <= 0:
            return f"{name} must be > 0, not {params[name]:g}"
        return None
    return check


def _ordered_range(params: dict):
    if "min" in params and "max" in params and params["max"] <= params["min"]:
        return f"max ({params['max']:g}) must be greater than min ({params['min']:g})"
    return None


register_metric("range", range_distance, types=NUMBER_TYPES, params={"min": None, "max": None},
                auto=robust_range, check=_ordered_range)
register_metric("circular", circular_distance, types={"int", "float"}, params={"period": 360.0},
                check=_positive("period"))
register_metric("equality", equality_distance, types=NUMBER_TYPES | {"string"})
register_metric("edit", edit_distance, types={"string"})
register_metric("hamming", hamming_distance, types=VECTOR_NUMBER_TYPES | {"vector:string"})
register_metric("euclidean", euclidean_distance, types={"vector:int", "vector:float"},
                params={"scale": None}, auto=vector_spread, check=_positive("scale"))
register_metric("pointset", pointset_distance, types={"pointset"}, params={"scale": REQUIRED},
                check=_positive("scale"), pairwise=pointset_pairwise)
