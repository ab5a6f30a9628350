"""Diagonal MLKR / soft-nearest-neighbour retrieval weights (the note's F3): choose non-negative
feature weights w that minimise the expected solution distance of a stochastic 1-NN retrieval,

    L(w) = (1/n) sum_i sum_{j != i} p_ij * D_ij + lam * |w|^2,   p_ij = softmax_j(-sum_k w_k d_ijk),

the diagonal, solution-distance form of MLKR (Weinberger & Tesauro 2007): MLKR averages scalar
solutions under the same softmax; using the pairwise solution distance D instead needs no averaging, so
it works for any solution type. The scale of w doubles as a learned kernel bandwidth; the L2 term and a
bounded number of steps keep it from running to a hard 1-NN on duplicate cases.
"""
from __future__ import annotations

import numpy as np


def _loss_grad(w, feature_d, solution_d, lam):
    logits = -(feature_d @ w)  # (n, n)
    np.fill_diagonal(logits, -np.inf)
    logits -= logits.max(axis=1, keepdims=True)
    p = np.exp(logits)
    p /= p.sum(axis=1, keepdims=True)
    per_case = (p * solution_d).sum(axis=1)  # L_i
    n = solution_d.shape[0]
    loss = per_case.mean() + lam * float(w @ w)
    coef = p * (solution_d - per_case[:, None])  # (n, n)
    grad = -np.einsum("ij,ijk->k", coef, feature_d) / n + 2 * lam * w
    return loss, grad


def softnn_weights(feature_d: np.ndarray, solution_d: np.ndarray, lam: float = 1e-3,
                   steps: int = 200) -> np.ndarray:
    """Weights (sum = number of features) from `feature_d` (n, n, K) and `solution_d` (n, n), by
    projected gradient descent with backtracking from equal weights scaled to a unit mean distance."""
    feature_d = np.asarray(feature_d, dtype=float)
    solution_d = np.asarray(solution_d, dtype=float)
    n, _, n_features = feature_d.shape
    if n < 3:
        return np.ones(n_features)
    off = ~np.eye(n, dtype=bool)
    mean_total = float(feature_d.sum(axis=2)[off].mean())
    w = np.full(n_features, 1.0 / max(mean_total, 1e-9))
    loss, grad = _loss_grad(w, feature_d, solution_d, lam)
    step = 1.0 / max(np.abs(grad).max(), 1e-12) * w.max()
    for _ in range(steps):
        while step > 1e-12:
            trial = np.clip(w - step * grad, 0.0, None)
            trial_loss, trial_grad = _loss_grad(trial, feature_d, solution_d, lam)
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
    if w.sum() <= 0:
        return np.ones(n_features)
    return w * (n_features / w.sum())
