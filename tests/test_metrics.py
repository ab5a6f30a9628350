"""Every metric: values in [0, 1], symmetric, zero on identical values; plus each one's own meaning."""
from __future__ import annotations

import numpy as np
import pytest

from learner import metrics
from learner.metrics import PointSets, get_metric, register_metric
from learner.spec import parse_spec, SpecError
from learner_specs import SMALL_SPEC

RNG = np.random.default_rng(7)


def random_pointsets(n: int, max_points: int = 5, dim: int = 2) -> PointSets:
    counts = RNG.integers(0, max_points + 1, n)
    points = np.full((n, max_points, dim), np.nan)
    for i, c in enumerate(counts):
        points[i, :c] = RNG.uniform(-10, 10, (c, dim))
    return PointSets.from_points(points, counts)


def samples(name: str, n: int = 300):
    """Two independent random columns of the kind the metric takes, and its parameters."""
    if name == "range":
        return RNG.uniform(-5, 105, n), RNG.uniform(-5, 105, n), {"min": 0.0, "max": 100.0}
    if name == "circular":
        return RNG.uniform(-720, 720, n), RNG.uniform(-720, 720, n), {"period": 360.0}
    if name == "equality":
        return RNG.integers(0, 3, n).astype(float), RNG.integers(0, 3, n).astype(float), {}
    if name == "edit":
        words = np.array(["", "a", "level1", "level2", "tower", "towers", "stone"], object)
        return RNG.choice(words, n), RNG.choice(words, n), {}
    if name == "hamming":
        return RNG.integers(0, 2, (n, 6)).astype(float), RNG.integers(0, 2, (n, 6)).astype(float), {}
    if name == "euclidean":
        return RNG.normal(0, 1, (n, 3)), RNG.normal(0, 1, (n, 3)), {"scale": 2.0}
    if name == "pointset":
        return random_pointsets(n), random_pointsets(n), {"scale": 3.0}
    raise AssertionError(name)


BUILTIN = ["range", "circular", "equality", "edit", "hamming", "euclidean", "pointset"]


@pytest.mark.parametrize("name", BUILTIN)
def test_range_symmetry_identity(name):
    metric = get_metric(name)
    a, b, params = samples(name)
    d_ab, d_ba, d_aa = metric(a, b, **params), metric(b, a, **params), metric(a, a, **params)
    assert d_ab.shape == (len(d_ab),) and np.all((d_ab >= 0) & (d_ab <= 1))
    np.testing.assert_allclose(d_ab, d_ba, atol=1e-6)
    np.testing.assert_allclose(d_aa, 0.0, atol=1e-6)
    assert d_ab.max() > 0.2  # it does discriminate


@pytest.mark.parametrize("name", BUILTIN)
def test_one_query_broadcasts_against_many(name):
    metric = get_metric(name)
    a, b, params = samples(name, 50)
    one = PointSets.from_points(a.points[:1], a.counts[:1]) if name == "pointset" else a[:1]
    first = PointSets.from_points(np.repeat(a.points[:1], 50, 0), np.repeat(a.counts[:1], 50)) if name == "pointset" \
        else np.repeat(a[:1], 50, axis=0)
    np.testing.assert_allclose(metric(one, b, **params), metric(first, b, **params))


def test_range_scales_and_saturates():
    d = get_metric("range")(np.array([0.0, 0.0, 0.0]), np.array([25.0, 100.0, 400.0]), min=0.0, max=100.0)
    np.testing.assert_allclose(d, [0.25, 1.0, 1.0])


def test_range_auto_uses_a_robust_range():
    values = np.concatenate([np.linspace(0, 10, 99), [1e6]])  # one outlier
    params = get_metric("range").resolve({}, values)
    assert params["max"] < 11 and params["min"] >= 0
    assert get_metric("range").resolve({"min": -1.0, "max": 1.0}, values) == {"min": -1.0, "max": 1.0}


def test_circular_takes_the_short_way_round():
    d = get_metric("circular")(np.array([179.0, -90.0, 10.0, 0.0]), np.array([-179.0, 90.0, 370.0, 180.0]))
    np.testing.assert_allclose(d, [2 / 180, 1.0, 0.0, 1.0], atol=1e-12)


def test_edit_distance_values():
    d = get_metric("edit")(np.array(["kitten", "", "abc", "tower"], object),
                           np.array(["sitting", "", "xyz", "towers"], object))
    np.testing.assert_allclose(d, [3 / 7, 0.0, 1.0, 1 / 6])


def test_hamming_and_euclidean_values():
    h = get_metric("hamming")(np.array([[1, 0, 1, 1]], float), np.array([[1, 1, 0, 1]], float))
    assert h[0] == pytest.approx(0.5)
    e = get_metric("euclidean")(np.array([[0.0, 0.0]]), np.array([[3.0, 4.0]]), scale=10.0)
    assert e[0] == pytest.approx(0.5)


def test_pointset_handles_different_counts():
    def ps(*sets):
        width = max(len(s) for s in sets)
        points = np.full((len(sets), width, 2), np.nan)
        for i, s in enumerate(sets):
            points[i, :len(s)] = np.reshape(s, (-1, 2))
        return PointSets.from_points(points, np.array([len(s) for s in sets]))

    m = get_metric("pointset")
    one_pig = ps([(0, 0)], [(0, 0)], [(0, 0)], [], [])
    other = ps([(0, 0), (0, 0.3)], [(0, 0), (30, 30)], [], [], [(1, 1)])
    d = m(one_pig, other, scale=3.0)
    assert d[0] == pytest.approx(0.5 * (0 + 0.15) / 3.0)      # a second pig close by: small
    assert d[1] == pytest.approx(0.5 * (0 + 1.5) / 3.0)       # a second pig far away: capped at the scale
    assert d[2] == 1.0 and d[3] == 0.0 and d[4] == 1.0        # empty vs some, empty vs empty
    assert d[0] < d[1]


def test_pointset_row_has_the_same_bits_alone_and_among_others():
    """Retrieval scores a few cases exactly where a full scan scores all: a case's distance must not
    depend on the rows computed beside it (up to 12 points: past the 8 where numpy's sums turn pairwise)."""
    m = get_metric("pointset")
    a, b = random_pointsets(40, max_points=12), random_pointsets(40, max_points=12)
    together = m(a, b, scale=3.0)

    def row(sets, i):
        return PointSets(sets.planes[:, :, i:i + 1], sets.counts[i:i + 1])

    one_query = m(row(a, 0), b, scale=3.0)
    for i in range(40):
        assert m(row(a, i), row(b, i), scale=3.0)[0] == together[i]
        assert m(row(a, 0), row(b, i), scale=3.0)[0] == one_query[i]


def test_user_metric_registered_from_python_is_usable_in_a_spec():
    def log_ratio(a, b, base=10.0):
        return np.abs(np.log1p(np.abs(a)) - np.log1p(np.abs(b))) / np.log(base)

    register_metric("test-log-ratio", log_ratio, types=("int", "float"), params={"base": 10.0}, replace=True)
    try:
        spec = parse_spec(SMALL_SPEC.replace('<metric name="range" min="0" max="100"/>',
                                             '<metric name="test-log-ratio" base="1000"/>'))
        f = spec.problem[0]
        assert f.metric == "test-log-ratio" and f.metric_params == {"base": 1000.0}
        out = get_metric(f.metric)(np.array([0.0]), np.array([1e9]), **f.metric_params)
        assert out[0] == 1.0  # clipped to [0, 1] by the registry
        with pytest.raises(SpecError, match="no parameter 'scale'"):
            parse_spec(SMALL_SPEC.replace('<metric name="range" min="0" max="100"/>',
                                          '<metric name="test-log-ratio" scale="2"/>'))
    finally:
        metrics._REGISTRY.pop("test-log-ratio")


def test_register_rejects_duplicates_and_unknown_types():
    with pytest.raises(ValueError, match="already registered"):
        register_metric("range", lambda a, b: a)
    with pytest.raises(ValueError, match="unknown feature type"):
        register_metric("test-bad", lambda a, b: a, types=("complex",))
