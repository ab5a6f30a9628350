"""Encoded cases in memory, column by column, so a metric runs once over the whole library (numpy),
never once per case. A `CaseStore` holds the problem and solution columns of one kind of case
(demonstrations or trials), their case ids and outcomes.

Appends are safe beside concurrent readers: a reader takes the length first, then the arrays; rows
below that length never change (growing allocates a new array and swaps the reference)."""
from __future__ import annotations

import threading

import numpy as np

from learner.metrics import PointSets


def _grow(array: np.ndarray, needed: int, fill=0) -> np.ndarray:
    if needed <= len(array):
        return array
    bigger = np.full((max(needed, 2 * len(array), 16),) + array.shape[1:], fill, dtype=array.dtype)
    bigger[:len(array)] = array
    return bigger


class Column:
    """One feature's values over the cases of a store."""

    def __init__(self, feature):
        self.feature = feature
        self.n = 0

    def __len__(self) -> int:
        return self.n

    def extend(self, values) -> None:
        for v in values:
            self.append(v)

    def distance(self, metric, params: dict, rows, other: "Column", other_rows) -> np.ndarray:
        """Elementwise distances between self[rows] and other[other_rows] (either side may be one row)."""
        return metric(self.data(rows), other.data(other_rows), **params)

    def pairwise(self, metric, params: dict, rows, other: "Column", other_rows) -> np.ndarray:
        """(len(rows), len(other_rows)) distances between every self[rows[i]] and other[other_rows[j]]."""
        m, c = len(rows), len(other_rows)
        return self.distance(metric, params, np.repeat(rows, c), other, np.tile(other_rows, m)).reshape(m, c)

    def auto_values(self, n: int | None = None):
        """The values `Metric.auto` sees (the whole column, or its first n)."""
        return self.data(slice(0, self.n if n is None else n))


class NumberColumn(Column):
    """int, float and bool features, as float64 (bool as 0/1)."""

    def __init__(self, feature):
        super().__init__(feature)
        self._v = np.zeros(16)

    def append(self, value) -> None:
        self._v = _grow(self._v, self.n + 1)
        self._v[self.n] = float(value)
        self.n += 1

    def data(self, rows):
        return self._v[rows]

    def pairwise(self, metric, params, rows, other: "NumberColumn", other_rows):
        """By broadcasting (an anchor column against a candidate row): no repeated copies of either."""
        return metric(self._v[rows][:, None], other._v[other_rows][None, :], **params)

    def value(self, row: int):
        v = float(self._v[row])
        if self.feature.type == "bool":
            return bool(v)
        return int(v) if self.feature.type == "int" else v


class StringColumn(Column):
    """String features as codes into a vocabulary; a metric runs on distinct value pairs only."""

    def __init__(self, feature):
        super().__init__(feature)
        self._codes = np.zeros(16, np.int64)
        self.vocab: list[str] = []
        self._index: dict[str, int] = {}

    def append(self, value) -> None:
        code = self._index.get(value)
        if code is None:
            code = self._index[value] = len(self.vocab)
            self.vocab.append(value)
        self._codes = _grow(self._codes, self.n + 1)
        self._codes[self.n] = code
        self.n += 1

    def codes(self, rows) -> np.ndarray:
        return self._codes[rows]

    def data(self, rows):
        return np.asarray(self.vocab, dtype=object)[self._codes[rows]] if self.vocab else np.empty(0, object)

    def value(self, row: int) -> str:
        return self.vocab[self._codes[row]]

    def distance(self, metric, params, rows, other: "StringColumn", other_rows):
        a, b = np.atleast_1d(self.codes(rows)), np.atleast_1d(other.codes(other_rows))
        va, vb = np.asarray(self.vocab, object), np.asarray(other.vocab, object)
        if len(a) == 1:  # one query against many: once per distinct value of the other side
            return metric(va[a], vb, **params)[b]
        if len(b) == 1:
            return metric(va, vb[b], **params)[a]
        pair = a * len(vb) + b
        distinct, inverse = np.unique(pair, return_inverse=True)
        return metric(va[distinct // len(vb)], vb[distinct % len(vb)], **params)[inverse]

    def pairwise(self, metric, params, rows, other: "StringColumn", other_rows):
        """A table of the metric over the distinct values of both sides, looked up per pair."""
        ua, ia = np.unique(self.codes(rows), return_inverse=True)
        ub, ib = np.unique(other.codes(other_rows), return_inverse=True)
        if len(ua) * len(ub) > len(ia) * len(ib):
            return super().pairwise(metric, params, rows, other, other_rows)
        va, vb = np.asarray(self.vocab, object)[ua], np.asarray(other.vocab, object)[ub]
        table = metric(np.repeat(va, len(ub)), np.tile(vb, len(ua)), **params).reshape(len(ua), len(ub))
        return table[ia[:, None], ib[None, :]]


class VectorColumn(Column):
    """Fixed-length vectors: float64 (n, length), or object for vectors of strings."""

    def __init__(self, feature):
        super().__init__(feature)
        self._dtype = object if feature.of == "string" else np.float64
        self._v = np.zeros((16, feature.length), self._dtype)

    def append(self, value) -> None:
        self._v = _grow(self._v, self.n + 1)
        self._v[self.n] = [v if self._dtype is object else float(v) for v in value]
        self.n += 1

    def data(self, rows):
        return self._v[rows]

    def value(self, row: int):
        conv = {"int": int, "bool": bool, "float": float, "string": str}[self.feature.of]
        return tuple(conv(v) for v in self._v[row])


class PointSetColumn(Column):
    """Variable-length point sets, NaN-padded to the largest set seen so far: float64 points for the
    values, and float32 coordinate planes (dim, P, rows) for the metric."""

    def __init__(self, feature):
        super().__init__(feature)
        self.dim = len(feature.coords)
        self._p = np.full((16, 0, self.dim), np.nan)
        self._planes = np.full((self.dim, 0, 16), np.nan, np.float32)
        self._counts = np.zeros(16, np.int64)

    def append(self, value) -> None:
        points = np.asarray(value, float).reshape(-1, self.dim)
        rows, width = max(self.n + 1, len(self._p)), max(len(points), self._p.shape[1])
        p, planes = self._p, self._planes
        if rows > len(p) or width > p.shape[1]:
            rows = max(rows, 2 * len(p)) if rows > len(p) else rows
            p = np.full((rows, width, self.dim), np.nan)
            p[:self.n, :self._p.shape[1]] = self._p[:self.n]
            planes = np.full((self.dim, width, rows), np.nan, np.float32)
            planes[:, :self._planes.shape[1], :self.n] = self._planes[:, :, :self.n]
        p[self.n] = np.nan
        p[self.n, :len(points)] = points
        planes[:, :, self.n] = np.nan
        planes[:, :len(points), self.n] = points.T
        self._counts = _grow(self._counts, self.n + 1)
        self._counts[self.n] = len(points)
        self._p, self._planes = p, planes
        self.n += 1

    def data(self, rows):
        counts = self._counts[rows]
        if np.ndim(counts) == 0:
            rows = [rows]
            counts = self._counts[rows]
        width = int(counts.max()) if len(counts) else 0
        # rows by index: taken from the contiguous planes, each (coordinate, slot) contiguous over the rows
        # (a fancy index lays the copy out case by case, and every metric operation then strides across
        # it, ~10x slower; take from the width-cut view would first copy the whole column); a slice: a view
        planes = self._planes[:, :, rows] if isinstance(rows, slice) else self._planes.take(rows, axis=2)
        return PointSets(planes[:, :width], counts)

    def value(self, row: int):
        return [tuple(map(float, p)) for p in self._p[row, :self._counts[row]]]

    def padded(self, rows) -> np.ndarray:
        """(len(rows), P, dim) float64 points of the rows, NaN beyond each set's count."""
        rows = np.asarray(rows, np.int64)
        width = int(self._counts[rows].max(initial=0))
        return self._p[rows, :width]

    def pairwise(self, metric, params, rows, other: "PointSetColumn", other_rows):
        """The metric's all-pairs form when it has one (the built-in `pointset` does), else per pair."""
        if metric.pairwise is not None:
            return metric.all_pairs(self.data(rows), other.data(other_rows), **params)
        return super().pairwise(metric, params, rows, other, other_rows)


_KINDS = {"int": NumberColumn, "float": NumberColumn, "bool": NumberColumn, "string": StringColumn,
          "vector": VectorColumn, "pointset": PointSetColumn}


def make_column(feature) -> Column:
    return _KINDS[feature.type](feature)


class CaseStore:
    """The encoded cases of one kind: ids, problem and solution columns, outcomes, and for trials the
    demonstration each one reused."""

    def __init__(self, problem_features, solution_features):
        self.problem = {f.name: make_column(f) for f in problem_features}
        self.solution = {f.name: make_column(f) for f in solution_features}
        self._ids = np.zeros(16, np.int64)
        self._outcome = np.full((16, 3), np.nan)  # score, killed, success
        self._reused = np.full(16, -1, np.int64)
        self.n = 0
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return self.n

    def append(self, case_id: int, problem: dict, solution: dict, outcome=None, reused: int | None = None) -> None:
        with self._lock:
            row = self.n
            for name, col in self.problem.items():
                col.append(problem[name])
            for name, col in self.solution.items():
                col.append(solution[name])
            self._ids = _grow(self._ids, row + 1)
            self._ids[row] = case_id
            self._outcome = _grow(self._outcome, row + 1, np.nan)
            self._outcome[row] = outcome_row(outcome)
            self._reused = _grow(self._reused, row + 1, -1)
            self._reused[row] = -1 if reused is None else reused
            self.n = row + 1

    @property
    def ids(self) -> np.ndarray:
        return self._ids[:self.n]

    @property
    def outcomes(self) -> np.ndarray:
        """(n, 3): score, killed, success (NaN where unknown)."""
        return self._outcome[:self.n]

    @property
    def reused(self) -> np.ndarray:
        return self._reused[:self.n]

    def row_of(self, case_id: int) -> int | None:
        rows = np.flatnonzero(self.ids == case_id)
        return int(rows[0]) if len(rows) else None

    def set_outcome(self, case_id: int, outcome) -> None:
        row = self.row_of(case_id)
        if row is not None:
            self._outcome[row] = outcome_row(outcome)

    def solution_value(self, row: int) -> dict:
        return {name: col.value(row) for name, col in self.solution.items()}

    def problem_value(self, row: int) -> dict:
        return {name: col.value(row) for name, col in self.problem.items()}


def outcome_row(outcome) -> list[float]:
    if outcome is None:
        return [np.nan, np.nan, np.nan]
    return [float(outcome.score), float(outcome.killed), float(bool(outcome.success))]
