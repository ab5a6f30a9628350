"""RReliefF retrieval weights (Robnik-Sikonja & Kononenko 1997/2003), computed on the case library's
feature distances with the pairwise *solution distance* as the "prediction difference", so it works for
any solution type the spec can measure.

For every case i and its k nearest other cases j (equal weights), with a rank kernel r_ij:
    W_A = P(A differs | solution differs, near) - P(A differs | solution same, near)
        = N_dCdA / N_dC - (N_dA - N_dCdA) / (n - N_dC)
Negative weights ("more different means more similar") are clipped to 0; if nothing is left, the weights
fall back to equal ones, as the F1 learner does when its fit collapses.
"""
from __future__ import annotations

import numpy as np


def rrelieff_weights(feature_d: np.ndarray, solution_d: np.ndarray, k: int = 10,
                     sigma: float | None = None) -> np.ndarray:
    """Weights (sum = number of features) from `feature_d` (n, n, K) per-feature distances in [0, 1]
    between cases and `solution_d` (n, n) solution distances in [0, 1]."""
    feature_d = np.asarray(feature_d, dtype=float)
    solution_d = np.asarray(solution_d, dtype=float)
    n, _, n_features = feature_d.shape
    if n < 2:
        return np.ones(n_features)
    k = max(1, min(k, n - 1))
    sigma = sigma if sigma is not None else max(k / 3.0, 1e-9)
    total = feature_d.sum(axis=2)
    np.fill_diagonal(total, np.inf)
    neighbours = np.argsort(total, axis=1, kind="stable")[:, :k]  # (n, k)
    rank_kernel = np.exp(-((np.arange(1, k + 1) / sigma) ** 2))
    rank_kernel /= rank_kernel.sum()
    rows = np.arange(n)[:, None]
    d_sol = solution_d[rows, neighbours] * rank_kernel  # (n, k)
    d_feat = feature_d[rows, neighbours, :]  # (n, k, K)
    n_dc = d_sol.sum()
    n_da = (d_feat * rank_kernel[None, :, None]).sum(axis=(0, 1))
    n_dcda = (d_feat * d_sol[:, :, None]).sum(axis=(0, 1))
    if n_dc <= 0 or n_dc >= n:
        return np.ones(n_features)  # every neighbour agrees (or none does): nothing to learn from
    w = n_dcda / n_dc - (n_da - n_dcda) / (n - n_dc)
    w = np.clip(w, 0.0, None)
    if w.sum() <= 0:
        return np.ones(n_features)
    return w * (n_features / w.sum())
