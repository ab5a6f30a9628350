"""Learning the retrieval weights in the feature-distance space (the paper's LWR, in the form F1 of the
project's learner notes), on arrays only: the caller computes the per-feature distances.

Model: g(w, d) = w0 + sum_k w_k d_k, fitted to the solution distance Delta(s_i, s_j) over the pairs
(i, j in E_i), E_i being case i's nearest cases under equal weights UNION its nearest under the current
weights (re-selecting under the current weights alone feeds back and makes the weights oscillate),
over a few rounds. Weights are non-negative (projected, accelerated gradient descent with a Jacobi-
scaled 1/L step, so 0/1 and continuous features converge alike), shrunk towards the best equal-weight
fit with a strength lambda chosen by cross-validation of the held-out retrieval error (plain equal
weights is a candidate: the no-harm guard when every feature matters). Fixed-weight features enter as
one column with their given ratios. The result is rescaled (the ranking only depends on the direction
of w) and falls back to equal weights when the fit collapses (every learned weight 0). A calibration
a + b * (w . d) fitted on the same pairs gives g-hat, the expected error of reusing a retrieved case.

Option F2 ("reuse-outcome"): extra pairs (d(trial, reused case), 1 - utility of the trial's outcome)
from the robot's own attempts are added to the regression.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LAMBDAS = (0.0, 0.1, 1.0, 10.0, math.inf)  # math.inf: plain equal weights
MIN_CASES = 4  # below this there are too few pairs to learn anything; equal weights are used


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


def nearest_pairs(s: np.ndarray, allowed: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(anchor, candidate) index pairs of each anchor's k nearest allowed candidates."""
    s = np.where(allowed, s, np.inf)
    k = min(k, s.shape[1])
    if k <= 0 or s.shape[0] == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    idx = np.argpartition(s, k - 1, axis=1)[:, :k]
    rows = np.repeat(np.arange(s.shape[0]), k)
    cols = idx.ravel()
    ok = np.isfinite(s[rows, cols])
    return rows[ok], cols[ok]


def _union(a: tuple, b: tuple, shape: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The pairs in either set, each once (a mask over the (m, c) grid: linear, no hashing)."""
    mask = np.zeros(shape, bool)
    mask[a] = True
    mask[b] = True
    return np.nonzero(mask)


def solve_nonneg_ls(G: np.ndarray, h: np.ndarray, theta0: np.ndarray | None = None,
                    max_iter: int = 2000, block: int = 8, tol: float = 1e-10) -> np.ndarray:
    """min theta' G theta - 2 h' theta with theta[1:] >= 0 (theta[0], the intercept, is free), by
    projected accelerated gradient descent on the Jacobi-scaled problem with step 1/L_max. Every
    `block` steps the free set the descent has found is tried exactly (one Newton step on it) and
    kept if it satisfies the optimality (KKT) conditions, which ends the descent early."""
    dim = len(h)
    theta = np.zeros(dim)
    diag = np.diag(G).copy()
    active = diag > 1e-14
    active[0] = True
    if diag[0] <= 1e-14:
        diag[0] = 1.0
    idx = np.flatnonzero(active)
    scale = 1.0 / np.sqrt(diag[idx])
    Gs = G[np.ix_(idx, idx)] * scale[:, None] * scale[None, :]
    hs = h[idx] * scale
    lipschitz = float(np.linalg.eigvalsh(Gs)[-1]) or 1.0
    start = np.zeros(dim) if theta0 is None else np.asarray(theta0, float)
    phi = start[idx] / scale
    phi[1:] = np.maximum(phi[1:], 0.0)
    z, t = phi.copy(), 1.0
    for it in range(1, max_iter + 1):
        nxt = z - (Gs @ z - hs) / lipschitz
        nxt[1:] = np.maximum(nxt[1:], 0.0)
        t_next = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * t * t))
        step = nxt - phi
        z = nxt + ((t - 1.0) / t_next) * step
        phi, t = nxt, t_next
        if float(step @ step) <= tol * tol * (1.0 + float(phi @ phi)):
            break
        if it % block == 0:
            exact = _kkt_polish(Gs, hs, phi)
            if exact is not None:
                phi = exact
                break
    theta[idx] = phi * scale
    return theta


def _kkt_polish(G, h, phi) -> np.ndarray | None:
    """The exact minimiser on the free set of `phi` if it is optimal for the constrained problem."""
    free = phi > 0
    free[0] = True
    sub, *_ = np.linalg.lstsq(G[np.ix_(free, free)], h[free], rcond=None)
    if np.any(sub[1:] < 0):
        return None
    cand = np.zeros_like(phi)
    cand[free] = sub
    grad = G @ cand - h
    if np.all(grad[~free] >= -1e-9 * (1.0 + np.abs(h).max())):
        return cand
    return None


def calibrate(score: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """(a, b >= 0) of the least-squares line y ~ a + b * score: g-hat's calibration."""
    if len(y) < 2:
        return (float(np.mean(y)) if len(y) else 0.0, 0.0)
    X = np.stack([np.ones_like(score), score], axis=1)
    ab = solve_nonneg_ls(X.T @ X / len(y), X.T @ y / len(y))
    return float(ab[0]), float(ab[1])


class WeightLearner:
    """Fits `WeightFit`s for one feature layout. `learned` marks the features whose weight is learned;
    `fixed` gives the others' weights."""

    def __init__(self, learned, fixed, k_e: int = 10, rounds: int = 3, lambdas=LAMBDAS, folds: int = 5,
                 seed: int = 0, recheck_growth: float = 1.25):
        self.learned = np.asarray(learned, bool)
        self.fixed = np.where(self.learned, 0.0, np.asarray(fixed, float))
        self.L = np.flatnonzero(self.learned)
        self.F = np.flatnonzero(~self.learned & (self.fixed > 0))
        self.k_e, self.rounds, self.lambdas, self.folds = k_e, rounds, tuple(lambdas), folds
        self.rng = np.random.default_rng(seed)
        self.recheck_growth = recheck_growth

    @property
    def equal(self) -> np.ndarray:
        """kNN's weights: 1 on each learned feature, the given value on fixed ones."""
        return np.where(self.learned, 1.0, self.fixed)

    # ------------------------------------------------------------ design

    @staticmethod
    def _pair_rows(D, Y, pairs, extra=None) -> tuple[np.ndarray, np.ndarray]:
        """Per-feature distances (N, K) and targets (N,) of the pairs, with F2's extra pairs appended."""
        rows, cols = pairs
        d = D[:, rows, cols].T.astype(np.float64)
        y = Y[rows, cols].astype(np.float64)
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

    def _solve(self, X, y, lam, theta0) -> np.ndarray:
        N = len(y)
        G = X.T @ X / N
        h = X.T @ y / N
        nl = len(self.L)
        if lam > 0 and nl:
            # shrink towards the best equal-weight fit mu * 1 (towards kNN, not towards 0)
            Xe = np.hstack([X[:, :1], X[:, 1:1 + nl].sum(axis=1, keepdims=True), X[:, 1 + nl:]])
            mu = solve_nonneg_ls(Xe.T @ Xe / N, Xe.T @ y / N)[1]
            sbar = float(np.mean(np.diag(G)[1:1 + nl]))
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
                pairs = _union(e_eq, nearest_pairs(scores(D, w), allowed, self.k_e), D.shape[1:])
            if len(pairs[0]) == 0:
                return self.equal, pairs, None, True
            X, y = self._design(D, Y, pairs, extra)
            theta = self._solve(X, y, lam, theta)
            w, collapsed = self._theta_to_weights(theta)
        return w, pairs, theta, collapsed

    def _held_out_errors(self, D, Y, allowed, w) -> np.ndarray:
        s = np.where(allowed, scores(D, w), np.inf)
        best = np.argmin(s, axis=1)
        ok = np.isfinite(s[np.arange(len(s)), best])
        return np.where(ok, Y[np.arange(len(s)), best], np.nan)

    def cross_validate(self, D, Y, allowed, fold_a, fold_c, extra=None) -> dict:
        """Per lambda, the held-out losses: each held-out anchor's retrieval error (the solution distance
        to its nearest training case) and, with F2's extra pairs, each held-out pair's squared error of
        the calibrated prediction (how well the weighted distance predicts the loss of reuse)."""
        s_eq = scores(D, self.equal)
        n_extra = 0 if extra is None else len(extra[1])
        fold_x = self.rng.permutation(n_extra) % max(1, len(np.unique(fold_a)))
        m = D.shape[1]
        per = {lam: np.full(m + n_extra, np.nan) for lam in self.lambdas}
        for i, f in enumerate(np.unique(fold_a)):
            train, test = fold_a != f, fold_a == f
            allowed_f = allowed & (fold_c != f)[None, :]
            e_eq = nearest_pairs(s_eq[train], allowed_f[train], self.k_e)
            D_train, Y_train = D[:, train], Y[train]
            extra_train = None if not n_extra else (extra[0][fold_x != i], extra[1][fold_x != i])
            for lam in self.lambdas:
                w, pairs, _, _ = self._fit_one(D_train, Y_train, allowed_f[train], lam, e_eq, extra=extra_train,
                                               rounds=2)
                per[lam][:m][test] = self._held_out_errors(D[:, test], Y[test], allowed_f[test], w)
                if n_extra:
                    d_fit, y_fit = self._pair_rows(D_train, Y_train, pairs, extra_train)
                    a, b = calibrate(d_fit @ w, y_fit)
                    held = fold_x == i
                    per[lam][m:][held] = (a + b * (extra[0][held] @ w) - extra[1][held]) ** 2
        return per

    def choose_lambda(self, per: dict) -> float:
        """The most shrunk lambda whose held-out error is within one standard error (of the paired
        difference) of the best one."""
        means = {lam: np.nanmean(e) if np.isfinite(e).any() else np.inf for lam, e in per.items()}
        best = min(means, key=means.get)
        for lam in sorted(per, reverse=True):
            diff = per[lam] - per[best]
            diff = diff[np.isfinite(diff)]
            if len(diff) == 0:
                continue
            se = diff.std(ddof=1) / math.sqrt(len(diff)) if len(diff) > 1 else 0.0
            if diff.mean() <= se:
                return lam
        return best

    def fit(self, D, Y, anchor_rows, cand_rows, warm: WeightFit | None = None, extra=None,
            n_cases: int | None = None) -> WeightFit:
        """Fit on the per-feature distances D (K features, m anchors, c candidates) and the solution
        distances Y (m, c);
        anchor_rows / cand_rows are the library rows of both (to leave out self-pairs and make folds).
        `warm` (the previous fit) warm-starts the weights and keeps its lambda while the library has not
        grown by more than `recheck_growth`."""
        n = int(n_cases if n_cases is not None else len(np.union1d(anchor_rows, cand_rows)))
        if n < MIN_CASES or not len(self.L):
            return self._calibrated(D, Y, anchor_rows, cand_rows, self.equal, math.inf, False, {}, None, n, 0)
        allowed = anchor_rows[:, None] != cand_rows[None, :]
        cv_errors = {}
        if warm is not None and warm.n_cv and n <= self.recheck_growth * warm.n_cv:
            lam, n_cv, theta0, rounds = warm.shrinkage, warm.n_cv, warm.theta, 2
        else:
            folds = min(self.folds, n)
            fold_of_row = self.rng.permutation(int(max(anchor_rows.max(), cand_rows.max())) + 1) % folds
            per = self.cross_validate(D, Y, allowed, fold_of_row[anchor_rows], fold_of_row[cand_rows], extra)
            cv_errors = {lam: float(np.nanmean(e)) for lam, e in per.items()}
            lam, n_cv, rounds = self.choose_lambda(per), n, None
            theta0 = warm.theta if warm is not None else None
        e_eq = nearest_pairs(scores(D, self.equal), allowed, self.k_e)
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
        if len(pairs[0]) >= 2:
            d, y = self._pair_rows(D, Y, pairs)
            calibration = calibrate(d @ w, y)
        return WeightFit(weights=np.asarray(w, float), calibration=calibration, shrinkage=lam,
                         fallback=bool(collapsed), cv_errors=cv_errors, n_pairs=len(pairs[0]), n_cases=n,
                         n_cv=n_cv, theta=theta)
