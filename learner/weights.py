"""Learning the retrieval weights in the feature-distance space (the paper's LWR, in the form F1 of the
project's learner notes), on arrays only: the caller computes the per-feature distances.

Model: g(w, d) = w0 + sum_k w_k d_k, fitted to a pairwise target (by default the solution distance
Delta(s_i, s_j)) over the pairs (i, j in E_i), E_i being case i's nearest cases under equal weights UNION
its nearest under the current weights (re-selecting under the current weights alone feeds back and makes
the weights oscillate), over a few rounds. Weights are non-negative (an exact active-set solver), shrunk
towards the best equal-weight fit with a strength lambda chosen by cross-validation of the held-out
retrieval error (plain equal weights is a candidate: the no-harm guard when every feature matters).

Cross-validation holds out groups, not cases: near-duplicate cases (twins, such as the same state
demonstrated in two rounds) share a fold, so a held-out case is never retrieved by its own twin and the
error measures retrieval in states the library has not seen. The held-out error of a case is the mean
target over its equally near training cases (the expected error of a random tie-break, not the first
row's). The lambda with the lowest held-out error is used, and chosen again whenever the library has
grown by `recheck_growth`.

Fixed-weight features enter as one column with their given ratios. The result is rescaled (the ranking
only depends on the direction of w) and falls back to equal weights when the fit collapses (every
learned weight 0). A calibration a + b * (w . d) fitted on the same pairs gives g-hat, the expected error
of reusing a retrieved case.

Option F2 ("reuse-outcome"): extra pairs (d(trial, reused case), 1 - utility of the trial's outcome)
from the robot's own attempts are added to the regression.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LAMBDAS = (0.0, 0.1, 1.0, 10.0, math.inf)  # math.inf: plain equal weights
MIN_CASES = 4  # below this there are too few pairs to learn anything; equal weights are used
TWIN_DISTANCE = 0.01  # mean per-feature distance at or below which two cases are twins (one CV group)
RECHECK_GROWTH = 1.1  # choose lambda again once the library has grown by 10%
SE_RULE = 0.0  # lambda: the most shrunk within this many standard errors of the lowest held-out error


@dataclass(frozen=True)
class WeightFit:
    weights: np.ndarray                 # (K,) retrieval weights
    calibration: tuple = (1.0, 0.0)     # g-hat = a + b * (weights . d); no evidence: expect the worst
    shrinkage: float = math.inf         # the lambda used (inf: equal weights)
    fallback: bool = False              # the fit collapsed and equal weights are used
    cv_errors: dict = field(default_factory=dict)  # lambda -> held-out retrieval error
    n_pairs: int = 0
    n_cases: int = 0                    # cases the fit saw
    n_cv: int = 0                       # cases when lambda was last chosen by CV
    theta: np.ndarray | None = None     # raw (w0, learned w, fixed-group scale), for warm starts

    def predicted_error(self, score) -> np.ndarray:
        a, b = self.calibration
        return np.clip(a + b * np.asarray(score, float), 0.0, 1.0)


def scores(D: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted distance of every (anchor, candidate) pair: sum_k w_k D[k] -> (m, c). D is stored
    feature-major (K, m, c), so each term is one contiguous vector operation (no BLAS threads, which
    only contend on a busy machine at these sizes)."""
    s = np.zeros(D.shape[1:], D.dtype)
    for k, wk in enumerate(np.asarray(w, float)):
        if wk:
            s += D.dtype.type(wk) * D[k]
    return s


def nearest_pairs(s: np.ndarray, allowed: np.ndarray, k: int) -> np.ndarray:
    """Flat indices into the (m, c) grid of the pairs (anchor, candidate) of each anchor's k nearest
    allowed candidates, and of every candidate as near as its k-th (equal distances are all taken: no
    order among twins is made up)."""
    s = np.where(allowed, s, np.inf)
    k = min(k, s.shape[1])
    if k <= 0 or s.shape[0] == 0:
        return np.zeros(0, np.int64)
    kth = np.partition(s, k - 1, axis=1)[:, k - 1:k]  # a partition, not an argpartition: 4x faster here
    return np.flatnonzero((s <= kth) & (s < np.inf))


def _union(a: np.ndarray, b: np.ndarray, size: int) -> np.ndarray:
    """The flat pairs in either set, each once, in order (a mask over the grid: linear, no hashing)."""
    mask = np.zeros(size, bool)
    mask[a] = True
    mask[b] = True
    return np.flatnonzero(mask)


def solve_nonneg_ls(G: np.ndarray, h: np.ndarray, theta0: np.ndarray | None = None,
                    max_iter: int | None = None) -> np.ndarray:
    """min theta' G theta - 2 h' theta with theta[1:] >= 0 (theta[0], the intercept, is free), exactly, by
    the Lawson-Hanson active-set method on the normal equations. `theta0` (an earlier solution) is the
    starting point, so a warm start usually ends after one solve. Variables with no signal (a zero
    diagonal) stay 0."""
    G, h = np.asarray(G, float), np.asarray(h, float)
    dim = len(h)
    diag = np.diag(G)
    usable = diag > 1e-14 * max(1.0, float(diag.max(initial=0.0)))
    usable[0] = True
    tol = 1e-10 * (1.0 + float(np.abs(h).max(initial=0.0)))
    theta = np.zeros(dim)
    if theta0 is not None:
        theta = np.where(usable, np.asarray(theta0, float), 0.0)
        theta[1:] = np.maximum(theta[1:], 0.0)
    free = (theta > 0) | (np.arange(dim) == 0)
    for _ in range(max_iter or 3 * dim + 10):
        theta = _solve_free(G, h, theta, free)
        free = (theta > 0) | (np.arange(dim) == 0)
        grad = h - G @ theta  # minus half the gradient: where raising a variable lowers the objective
        grad[~usable | free] = -np.inf
        j = int(np.argmax(grad))
        if grad[j] <= tol:
            break
        free[j] = True
    return theta


def _solve_free(G, h, theta, free) -> np.ndarray:
    """Lawson-Hanson's inner loop: the unconstrained minimum on the free set, stepping back from the
    feasible `theta` (and freeing no more) while that minimum has a negative variable."""
    while True:
        sub = np.zeros_like(theta)
        idx = np.flatnonzero(free)
        sub[idx] = _solve_spd(G[idx[:, None], idx], h[idx])
        neg = free & (sub < 0)
        neg[0] = False
        if not neg.any():
            return sub
        alpha = float(np.min(theta[neg] / (theta[neg] - sub[neg])))
        theta = theta + alpha * (sub - theta)
        free = free & ((theta > 1e-15) | (np.arange(len(theta)) == 0))
        theta[~free] = 0.0


def _solve_spd(G, h) -> np.ndarray:
    """The solution of G x = h for a (nearly) positive semi-definite G with a positive diagonal; a
    relative ridge of 1e-10 makes collinear columns (a feature constant over the pairs, two identical
    features) share their coefficient instead of failing."""
    G = G.copy()
    G.flat[::len(h) + 1] *= 1.0 + 1e-10
    try:
        return np.linalg.solve(G, h)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(G, h, rcond=None)[0]


def calibrate(score: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(a, b >= 0) of the least-squares line y ~ a + b * score: g-hat's calibration."""
    if len(y) < 2:
        return (float(np.mean(y)) if len(y) else 0.0, 0.0)
    X = np.stack([np.ones_like(score), score], axis=1)
    ab = solve_nonneg_ls(X.T @ X / len(y), X.T @ y / len(y))
    return float(ab[0]), float(ab[1])


def twin_labels(s_eq: np.ndarray, allowed: np.ndarray, anchor_rows, cand_rows, threshold: float):
    """(rows, label per row): the library rows seen by a fit and, for each, the smallest row of its
    group of twins (cases linked by chains of pairs at or below `threshold` under equal weights)."""
    rows = np.union1d(anchor_rows, cand_rows)
    a, c = np.nonzero(allowed & (s_eq <= threshold))
    ea, ec = np.searchsorted(rows, anchor_rows[a]), np.searchsorted(rows, cand_rows[c])
    label = np.arange(len(rows))
    while True:  # label propagation with pointer jumping: a few passes over the twin pairs
        low = np.minimum(label[ea], label[ec])
        new = label.copy()
        np.minimum.at(new, ea, low)
        np.minimum.at(new, ec, low)
        new = new[new]
        if np.array_equal(new, label):
            return rows, rows[label]
        label = new


def group_folds(labels: np.ndarray, folds: int, rng: np.random.Generator) -> np.ndarray:
    """A fold for each row such that rows with the same label share a fold and folds are about equal
    in size: groups of twins go first, each to the smallest fold, then single rows fill the folds."""
    groups, inverse, sizes = np.unique(labels, return_inverse=True, return_counts=True)
    fold_of_group = np.empty(len(groups), np.int64)
    load = np.zeros(folds, np.int64)
    multi = np.flatnonzero(sizes > 1)
    multi = multi[rng.permutation(len(multi))]
    for g in multi[np.argsort(-sizes[multi], kind="stable")]:
        f = int(np.argmin(load))
        fold_of_group[g] = f
        load[f] += sizes[g]
    single = np.flatnonzero(sizes == 1)
    need = np.maximum(0, -(-(load.sum() + len(single)) // folds) - load)
    order = np.repeat(np.arange(folds), need)[:len(single)]
    fold_of_group[single] = rng.permutation(order)
    return fold_of_group[inverse]


class WeightLearner:
    """Fits `WeightFit`s for one feature layout. `learned` marks the features whose weight is learned;
    `fixed` gives the others' weights."""

    def __init__(self, learned, fixed, k_e: int = 10, rounds: int = 3, lambdas=LAMBDAS, folds: int = 5,
                 seed: int = 0, recheck_growth: float = RECHECK_GROWTH, twin_distance: float = TWIN_DISTANCE,
                 cv_rounds: int = 2, union: bool = True, se_rule: float = SE_RULE):
        self.learned = np.asarray(learned, bool)
        self.fixed = np.where(self.learned, 0.0, np.asarray(fixed, float))
        self.L = np.flatnonzero(self.learned)
        self.F = np.flatnonzero(~self.learned & (self.fixed > 0))
        self.k_e, self.rounds, self.lambdas, self.folds = k_e, rounds, tuple(lambdas), folds
        self.cv_rounds = cv_rounds
        self.union = union  # E = neighbours under equal UNION current weights (False: current only, the paper's)
        self.se_rule = se_rule
        self.rng = np.random.default_rng(seed)
        self.recheck_growth = recheck_growth
        self.twin_distance = twin_distance

    @property
    def equal(self) -> np.ndarray:
        """kNN's weights: 1 on each learned feature, the given value on fixed ones."""
        return np.where(self.learned, 1.0, self.fixed)

    # ------------------------------------------------------------ design

    @staticmethod
    def _pair_rows(D, Y, pairs, extra=None) -> tuple[np.ndarray, np.ndarray]:
        """Per-feature distances (N, K) and targets (N,) of the (flat) pairs, with F2's extra pairs
        appended."""
        d = D.reshape(D.shape[0], -1).take(pairs, axis=1).T.astype(np.float64)  # faster than D[:, rows, cols]
        y = Y.reshape(-1).take(pairs).astype(np.float64)
        if extra is not None and len(extra[1]):
            d = np.vstack([d, extra[0]])
            y = np.concatenate([y, extra[1]])
        return d, y

    def _design(self, D, Y, pairs, extra=None) -> tuple[np.ndarray, np.ndarray]:
        d, y = self._pair_rows(D, Y, pairs, extra)
        parts = [np.ones((len(y), 1)), d[:, self.L]]
        if len(self.F):
            parts.append((d[:, self.F] @ self.fixed[self.F])[:, None])
        return np.hstack(parts), y

    def _theta_to_weights(self, theta) -> tuple[np.ndarray, bool]:
        w = self.equal.copy()
        wl = theta[1:1 + len(self.L)]
        beta = theta[-1] if len(self.F) else 0.0
        if len(self.F) and beta > 1e-12:
            w[self.L] = wl / beta
        elif wl.sum() > 1e-12:
            w[self.L] = wl * len(self.L) / wl.sum()
        else:
            return self.equal, True
        return w, False

    @staticmethod
    def _normal(X, y) -> tuple[np.ndarray, np.ndarray]:
        return X.T @ X / len(y), X.T @ y / len(y)

    def _equal_fit(self, G, h) -> float:
        """mu of the best equal-weight fit (w0, mu * 1, beta) of the normal equations."""
        nl = len(self.L)
        T = np.zeros((G.shape[0], G.shape[0] - nl + 1))  # (w0, w_L, beta) -> (w0, sum w_L, beta)
        T[0, 0] = 1.0
        T[1:1 + nl, 1] = 1.0
        T[1 + nl:, 2:] = np.eye(G.shape[0] - 1 - nl)
        return float(solve_nonneg_ls(T.T @ G @ T, T.T @ h)[1])

    def _solve(self, G, h, lam, theta0, mu=None) -> np.ndarray:
        """The non-negative least-squares fit of the normal equations (G, h), shrunk towards the best
        equal-weight fit mu * 1 (towards kNN, not towards 0) with strength lam."""
        nl = len(self.L)
        if lam > 0 and nl:
            mu = self._equal_fit(G, h) if mu is None else mu
            sbar = float(np.mean(np.diag(G)[1:1 + nl]))
            G, h = G.copy(), h.copy()
            G[1:1 + nl, 1:1 + nl] += lam * sbar * np.eye(nl)
            h[1:1 + nl] += lam * sbar * mu
        return solve_nonneg_ls(G, h, theta0)

    # ------------------------------------------------------------ fitting

    def _fit_one(self, D, Y, allowed, lam, e_eq, theta0=None, extra=None, rounds=None):
        """Weights for one lambda on the given anchors; returns (weights, pairs, theta, collapsed)."""
        if lam == math.inf or not len(self.L):
            return self.equal, e_eq, None, False
        w, theta, pairs, collapsed = self.equal, theta0, e_eq, False
        if theta0 is not None:
            w, _ = self._theta_to_weights(theta0)
        for r in range(rounds or self.rounds):
            if r > 0 or theta0 is not None:
                pairs = nearest_pairs(scores(D, w), allowed, self.k_e)
                pairs = _union(e_eq, pairs, Y.size) if self.union else pairs
            if len(pairs) == 0:
                return self.equal, pairs, None, True
            theta = self._solve(*self._normal(*self._design(D, Y, pairs, extra)), lam, theta)
            w, collapsed = self._theta_to_weights(theta)
        return w, pairs, theta, collapsed

    @staticmethod
    def _held_out_errors(D_test, Y_test, allowed_test, W) -> np.ndarray:
        """(L, m_test): for each weight vector, each held-out anchor's retrieval error, the mean target
        over its nearest allowed candidates (all of them when several are equally near: the expected
        error of a random tie-break); NaN where no candidate is allowed."""
        S = np.stack([np.where(allowed_test, scores(D_test, w), np.inf) for w in W])  # (L, m_test, c)
        best = S.min(axis=2, keepdims=True)
        tied = S <= best + 1e-9 * np.maximum(1.0, np.abs(best))
        with np.errstate(invalid="ignore"):
            err = (tied * Y_test[None]).sum(axis=2) / tied.sum(axis=2)
        return np.where(np.isfinite(best[..., 0]), err, np.nan)

    def cross_validate(self, D, Y, allowed, fold_a, fold_c, extra=None, s_eq=None) -> dict:
        """Per lambda, the held-out losses: each held-out anchor's retrieval error (the target to its
        nearest training cases) and, with F2's extra pairs, each held-out pair's squared error of the
        calibrated prediction (how well the weighted distance predicts the loss of reuse)."""
        s_eq = scores(D, self.equal) if s_eq is None else s_eq
        n_extra = 0 if extra is None else len(extra[1])
        fold_x = self.rng.permutation(n_extra) % max(1, len(np.unique(fold_a)))
        m = D.shape[1]
        per = {lam: np.full(m + n_extra, np.nan) for lam in self.lambdas}
        order = sorted(self.lambdas)  # each lambda's solve warm-starts from the previous one's
        for i, f in enumerate(np.unique(fold_a)):
            train, test = fold_a != f, fold_a == f
            allowed_f = allowed & (fold_c != f)[None, :]
            allowed_train = allowed_f & train[:, None]
            e_eq = nearest_pairs(s_eq, allowed_train, self.k_e)
            extra_train = None if not n_extra else (extra[0][fold_x != i], extra[1][fold_x != i])
            # every lambda is fitted on the same pairs: the equal-weight neighbours and, after the first
            # round, the neighbours under this fold's unshrunk weights (one design, one solve per lambda)
            w0, pairs, theta, _ = self._fit_one(D, Y, allowed_train, 0.0, e_eq, extra=extra_train,
                                                rounds=self.cv_rounds)
            if len(pairs) == 0:  # no training pair in this fold: it cannot tell the lambdas apart
                continue
            G, h = self._normal(*self._design(D, Y, pairs, extra_train))
            mu = self._equal_fit(G, h)
            ws = {}
            for lam in order:
                if lam == math.inf or not len(self.L):
                    ws[lam] = self.equal
                elif lam == 0.0:  # the unshrunk fit of these very pairs
                    ws[lam] = w0
                else:
                    theta = self._solve(G, h, lam, theta, mu)
                    ws[lam] = self._theta_to_weights(theta)[0]
            errors = self._held_out_errors(D[:, test], Y[test], allowed_f[test], [ws[lam] for lam in self.lambdas])
            for lam, err in zip(self.lambdas, errors):
                per[lam][:m][test] = err
                if n_extra:
                    w = ws[lam]
                    d_fit, y_fit = self._pair_rows(D, Y, pairs, extra_train)
                    a, b = calibrate(d_fit @ w, y_fit)
                    held = fold_x == i
                    per[lam][m:][held] = (a + b * (extra[0][held] @ w) - extra[1][held]) ** 2
        return per

    def choose_lambda(self, per: dict) -> float:
        """The most shrunk lambda whose mean held-out error is within `se_rule` standard errors (of the
        paired difference) of the lowest; `se_rule` 0: the lowest (the most shrunk among equal errors)."""
        means = {lam: float(np.nanmean(e)) if np.isfinite(e).any() else np.inf for lam, e in per.items()}
        best = min(means, key=means.get)
        for lam in sorted(per, reverse=True):
            diff = per[lam] - per[best]
            diff = diff[np.isfinite(diff)]
            se = diff.std(ddof=1) / math.sqrt(len(diff)) if len(diff) > 1 else 0.0
            if len(diff) and diff.mean() <= self.se_rule * se + 1e-12 * max(1.0, abs(means[best])):
                return lam
        return best

    def folds_of(self, s_eq, allowed, anchor_rows, cand_rows) -> tuple[np.ndarray, np.ndarray] | None:
        """The CV fold of every anchor and candidate, twins in one fold; None when the library holds
        fewer than two groups of twins (nothing can be held out)."""
        threshold = self.twin_distance * float(self.equal.sum())
        rows, label = twin_labels(s_eq, allowed, anchor_rows, cand_rows, threshold)
        n_groups = len(np.unique(label))
        if n_groups < 2:
            return None
        fold = group_folds(label, min(self.folds, n_groups), self.rng)
        return fold[np.searchsorted(rows, anchor_rows)], fold[np.searchsorted(rows, cand_rows)]

    def fit(self, D, Y, anchor_rows, cand_rows, warm: WeightFit | None = None, extra=None,
            n_cases: int | None = None) -> WeightFit:
        """Fit on the per-feature distances D (K features, m anchors, c candidates) and the targets Y
        (m, c); anchor_rows / cand_rows are the library rows of both (to leave out self-pairs and make
        folds). `warm` (the previous fit) warm-starts the weights and keeps its lambda while the library
        has grown by less than `recheck_growth`."""
        n = int(n_cases if n_cases is not None else len(np.union1d(anchor_rows, cand_rows)))
        if n < MIN_CASES or not len(self.L):
            return self._calibrated(D, Y, anchor_rows, cand_rows, self.equal, math.inf, False, {}, None, n, 0)
        allowed = anchor_rows[:, None] != cand_rows[None, :]
        s_eq = scores(D, self.equal)
        cv_errors = {}
        if len(self.lambdas) == 1:  # nothing to choose
            lam, n_cv, rounds = self.lambdas[0], n, None
            theta0 = warm.theta if warm is not None else None
        elif warm is not None and warm.n_cv and n < self.recheck_growth * warm.n_cv:
            lam, n_cv, theta0, rounds = warm.shrinkage, warm.n_cv, warm.theta, 2
        else:
            folds = self.folds_of(s_eq, allowed, anchor_rows, cand_rows)
            if folds is None:  # every case a twin of every other: nothing to tell the features apart
                return self._calibrated(D, Y, anchor_rows, cand_rows, self.equal, math.inf, False, {}, None, n, n)
            per = self.cross_validate(D, Y, allowed, *folds, extra, s_eq=s_eq)
            cv_errors = {lam: float(np.nanmean(e)) for lam, e in per.items()}
            lam, n_cv, rounds = self.choose_lambda(per), n, None
            theta0 = warm.theta if warm is not None else None
        e_eq = nearest_pairs(s_eq, allowed, self.k_e)
        w, pairs, theta, collapsed = self._fit_one(D, Y, allowed, lam, e_eq, theta0, extra, rounds)
        return self._calibrated(D, Y, anchor_rows, cand_rows, w, lam, collapsed, cv_errors, theta, n, n_cv,
                                pairs)

    def equal_fit(self, D, Y, anchor_rows, cand_rows, n_cases: int) -> WeightFit:
        """Equal weights (kNN), calibrated on the same kind of pairs."""
        return self._calibrated(D, Y, anchor_rows, cand_rows, self.equal, math.inf, False, {}, None, n_cases, 0)

    def _calibrated(self, D, Y, anchor_rows, cand_rows, w, lam, collapsed, cv_errors, theta, n, n_cv,
                    pairs=None) -> WeightFit:
        if pairs is None:
            allowed = anchor_rows[:, None] != cand_rows[None, :]
            pairs = nearest_pairs(scores(D, w), allowed, self.k_e)
        calibration = (float(np.mean(Y)) if Y.size else 0.0, 0.0)
        if len(pairs) >= 2:
            d, y = self._pair_rows(D, Y, pairs)
            calibration = calibrate(d @ w, y)
        return WeightFit(weights=np.asarray(w, float), calibration=calibration, shrinkage=lam,
                         fallback=bool(collapsed), cv_errors=cv_errors, n_pairs=len(pairs), n_cases=n,
                         n_cv=n_cv, theta=theta)
