"""RReliefF and the diagonal soft-NN (MLKR-style) weight learners on a synthetic task where only some
features decide the solution."""
import numpy as np
import pytest

from learner.mlkr import softnn_weights
from learner.relief import rrelieff_weights


def synthetic(n, seed, relevant=3, features=8):
    rng = np.random.default_rng(seed)
    x = rng.uniform(size=(n, features))
    s = 0.5 * np.sin(2 * np.pi * x[:, 0]) + x[:, 1] + 0.5 * x[:, 2] ** 2 + rng.normal(0, 0.05, n)
    d = np.abs(x[:, None, :] - x[None, :, :])
    sd = np.abs(s[:, None] - s[None, :])
    return x, s, d, sd / sd.max()


def nn_error(w, x_train, s_train, x_test, s_test):
    dist = (np.abs(x_test[:, None, :] - x_train[None, :, :]) * w).sum(axis=2)
    return float(np.abs(s_train[dist.argmin(axis=1)] - s_test).mean())


@pytest.mark.parametrize("learn", [rrelieff_weights, softnn_weights])
def test_weight_goes_to_the_relevant_features_and_beats_equal_weights(learn):
    shares, gains = [], []
    for seed in range(5):
        x, s, d, sd = synthetic(60, seed)
        xt, st, _, _ = synthetic(300, 100 + seed)
        w = learn(d, sd)
        assert w.shape == (8,) and np.all(w >= 0) and np.isclose(w.sum(), 8)
        shares.append(w[:3].sum() / w.sum())
        gains.append(nn_error(np.ones(8), x, s, xt, st) - nn_error(w, x, s, xt, st))
    assert np.mean(shares) > 0.8  # equal weights would give 3/8
    assert np.mean(gains) > 0


@pytest.mark.parametrize("learn", [rrelieff_weights, softnn_weights])
def test_degenerate_libraries_fall_back_to_equal_weights(learn):
    d = np.random.default_rng(0).uniform(size=(6, 6, 4))
    d = (d + d.transpose(1, 0, 2)) / 2
    assert np.allclose(learn(d, np.zeros((6, 6))), 1.0)  # every case has the same solution
    assert np.allclose(learn(d[:1, :1], np.zeros((1, 1))), 1.0)  # a single case
