"""RReliefF retrieval weights (Robnik-Sikonja & Kononenko 1997/2003), computed on the case library's
feature distances with the pairwise *solution distance* as the "prediction difference", so it works for
any solution type the spec can measure; and `RReliefFRetriever`, the retrieval strategy "rrelieff" that
uses them.

For every case i and its k nearest other cases j (equal weights), with a rank kernel r_ij:
    W_A = P(A differs | solution differs, near) - P(A differs | solution same, near)
        = N_dCdA / N_dC - (N_dA - N_dCdA) / (m - N_dC)
Negative weights ("more different means more similar") are clipped to 0; if nothing is left, the weights
fall back to equal ones, as the F1 learner does when its fit collapses.
"""
from __future__ import annotations

import abc

import numpy as np

from learner.retrieval import STRATEGY_CLASSES, Retriever
from learner.weights import WeightFit


def self_pairs_excluded(feature_d: np.ndarray, allowed: np.ndarray | None) -> np.ndarray:
    """Which (anchor, candidate) pairs may be compared: as given, else all but the diagonal."""
    if allowed is not None:
        return np.asarray(allowed, bool)
    m, c = feature_d.shape[:2]
    return ~np.eye(m, c, dtype=bool)


def mean_one(w: np.ndarray) -> np.ndarray:
    """Weights scaled to mean 1 (equal weights, kNN's, are all 1); equal weights if none is positive."""
    return w * (len(w) / w.sum()) if w.sum() > 0 else np.ones(len(w))


def rrelieff_weights(feature_d: np.ndarray, solution_d: np.ndarray, k: int = 10,
                     sigma: float | None = None, allowed: np.ndarray | None = None) -> np.ndarray:
    """Weights (sum = number of features) from `feature_d` (m, c, K) per-feature distances in [0, 1]
    between anchor and candidate cases and `solution_d` (m, c) solution distances in [0, 1]. `allowed`
    (m, c) marks the pairs that are not a case with itself (default: off-diagonal)."""
    feature_d = np.asarray(feature_d, dtype=float)
    solution_d = np.asarray(solution_d, dtype=float)
    m, c, n_features = feature_d.shape
    allowed = self_pairs_excluded(feature_d, allowed)
    k = min(k, int(allowed.sum(axis=1).min(initial=c)))
    if m < 2 or k < 1:
        return np.ones(n_features)
    sigma = sigma if sigma is not None else max(k / 3.0, 1e-9)
    total = np.where(allowed, feature_d.sum(axis=2), np.inf)
    neighbours = np.argsort(total, axis=1, kind="stable")[:, :k]  # (m, k)
    rank_kernel = np.exp(-((np.arange(1, k + 1) / sigma) ** 2))
    rank_kernel /= rank_kernel.sum()
    rows = np.arange(m)[:, None]
    d_sol = solution_d[rows, neighbours] * rank_kernel  # (m, k)
    d_feat = feature_d[rows, neighbours, :]  # (m, k, K)
    n_dc = d_sol.sum()
    n_da = (d_feat * rank_kernel[None, :, None]).sum(axis=(0, 1))
    n_dcda = (d_feat * d_sol[:, :, None]).sum(axis=(0, 1))
    if n_dc <= 1e-12 or n_dc >= m - 1e-12:
        return np.ones(n_features)  # every neighbour agrees (or none does): nothing to learn from
    w = np.clip(n_dcda / n_dc - (n_da - n_dcda) / (m - n_dc), 0.0, None)
    return mean_one(w)


def learned_weights(retriever: Retriever, learn, space, store, n: int) -> WeightFit:
    """A `WeightFit` whose learned features get the weights `learn(D, Y, allowed)` found on the
    library's pairs (fixed-weight features keep theirs), calibrated for g-hat like the F1 learner."""
    wl = retriever.learner
    anchors, cands, D, Y = retriever.pairs(space, store, n)
    if n < 4 or not len(wl.L):
        return wl.equal_fit(D, Y, anchors, cands, n)
    allowed = anchors[:, None] != cands[None, :]
    w_l = learn(np.moveaxis(D[wl.L], 0, -1), Y, allowed)  # D is feature-major (K, m, c)
    w = wl.equal.copy()
    w[wl.L] = w_l
    return wl._calibrated(D, Y, anchors, cands, w, 0.0, False, {}, None, n, 0)


class LearnedWeightsRetriever(Retriever):
    """A retriever whose learned features get the weights of a generic learner `learn(D, Y, allowed)`
    on the feature distances; a subclass names its strategy and its learner, and is registered."""

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        STRATEGY_CLASSES.setdefault(cls.strategy, cls)

    @staticmethod
    @abc.abstractmethod
    def learn(D: np.ndarray, Y: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """Weights (K,) from feature distances D (m, c, K), solution distances Y (m, c) and the pairs allowed."""

    def _fit_weights(self, space, store, trials, n, previous, n_trials) -> WeightFit:
        return learned_weights(self, self.learn, space, store, n)


class RReliefFRetriever(LearnedWeightsRetriever):
    """Retrieval with RReliefF weights on the solution distance."""
    strategy = "rrelieff"

    @staticmethod
    def learn(D, Y, allowed):
        return rrelieff_weights(D, Y, allowed=allowed)
