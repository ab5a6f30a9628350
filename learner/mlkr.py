"""Diagonal MLKR / soft-nearest-neighbour retrieval weights (the learner notes' F3), and
`SoftNNRetriever`, the retrieval strategy "softnn" that uses them. Non-negative feature weights w
minimise the expected solution distance of a stochastic 1-NN retrieval,

    L(w) = (1/m) sum_i sum_{j != i} p_ij * Y_ij + lam * |w|^2,   p_ij = softmax_j(-sum_k w_k d_ijk),

the diagonal, solution-distance form of MLKR (Weinberger & Tesauro 2007): MLKR averages scalar
solutions under the same softmax; using the pairwise solution distance Y instead needs no averaging, so
it works for any solution type. The scale of w doubles as a learned kernel bandwidth; the L2 term and a
bounded number of steps keep it from running to a hard 1-NN on duplicate cases.
"""
from __future__ import annotations

import numpy as np

from learner.relief import LearnedWeightsRetriever, mean_one, self_pairs_excluded


def _loss_grad(w, feature_d, solution_d, allowed, lam):
    logits = np.where(allowed, -(feature_d @ w), -np.inf)
    logits -= logits.max(axis=1, keepdims=True)
    p = np.exp(logits)
    p /= p.sum(axis=1, keepdims=True)
    per_case = (p * solution_d).sum(axis=1)  # L_i
    loss = per_case.mean() + lam * float(w @ w)
    coef = p * (solution_d - per_case[:, None])  # (m, c)
    grad = -np.einsum("ij,ijk->k", coef, feature_d) / len(per_case) + 2 * lam * w
    return loss, grad


def softnn_weights(feature_d: np.ndarray, solution_d: np.ndarray, lam: float = 1e-3, steps: int = 200,
                   allowed: np.ndarray | None = None) -> np.ndarray:
    """Weights (sum = number of features) from `feature_d` (m, c, K) and `solution_d` (m, c), by
    projected gradient descent with backtracking, from equal weights scaled to a unit mean distance."""
    feature_d = np.asarray(feature_d, dtype=float)
    solution_d = np.asarray(solution_d, dtype=float)
    m, c, n_features = feature_d.shape
    allowed = self_pairs_excluded(feature_d, allowed)
    keep = allowed.any(axis=1)
    feature_d, solution_d, allowed = feature_d[keep], solution_d[keep], allowed[keep]
    if len(feature_d) < 3:
        return np.ones(n_features)
    mean_total = float(feature_d.sum(axis=2)[allowed].mean())
    w = np.full(n_features, 1.0 / max(mean_total, 1e-9))
    loss, grad = _loss_grad(w, feature_d, solution_d, allowed, lam)
    step = w.max() / max(np.abs(grad).max(), 1e-12)
    for _ in range(steps):
        while step > 1e-12:
            trial = np.clip(w - step * grad, 0.0, None)
            trial_loss, trial_grad = _loss_grad(trial, feature_d, solution_d, allowed, lam)
            if trial_loss <= loss - 1e-4 * float(grad @ (w - trial)):
                break
            step *= 0.5
        else:
            break
        moved = np.abs(trial - w).max()
        w, loss, grad = trial, trial_loss, trial_grad
        step *= 1.5
        if moved < 1e-9 * max(w.max(), 1e-12):
            break
    return mean_one(w)


class SoftNNRetriever(LearnedWeightsRetriever):
    """Retrieval with diagonal soft-nearest-neighbour (MLKR-style) weights."""
    strategy = "softnn"

    @staticmethod
    def learn(D, Y, allowed):
        return softnn_weights(D, Y, allowed=allowed)
