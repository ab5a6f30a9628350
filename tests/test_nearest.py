"""The bounded nearest-case search returns what scoring every case would, bit for bit: the same rows in
the same order, the same scores and per-feature distances, the same ties broken the same way, while it
computes the point-set feature on a fraction of the cases."""
from __future__ import annotations

import numpy as np
import pytest

import learner.nearest as nearest_module
from learner.columns import CaseStore
from learner.nearest import nearest
from learner.retrieval import FeatureSpace, query_columns, top_k
from learner.spec import parse_spec

SPEC = parse_spec("""<taskSpec name="toy">
  <problem packet="state">
    <feature name="score" type="int"><extract>number(/s/@score)</extract><metric name="range" min="0" max="100"/></feature>
    <feature name="pigs" type="pointset"><extract>/s/pig</extract><coord>number(@x)</coord><coord>number(@y)</coord>
      <metric name="pointset" scale="3"/></feature>
    <feature name="level" type="string"><extract>string(/s/@level)</extract><metric name="equality"/></feature>
    <feature name="birds" type="int"><extract>number(/s/@birds)</extract><metric name="range" min="0" max="4"/></feature>
  </problem>
  <solution packet="touch">
    <feature name="angle" type="float"><extract>number(/t/@angle)</extract><metric name="circular"/></feature>
  </solution>
  <retrieval strategy="knn" k="4"/>
  <reuse method="weighted-mean"/>
</taskSpec>""")


def random_problem(rng) -> dict:
    pigs = [tuple(np.round(rng.uniform(0, 9, 2), 1)) for _ in range(int(rng.integers(0, 5)))]
    return {"score": int(rng.integers(0, 20)) * 5, "pigs": pigs, "level": str(rng.choice(["a", "b", "c"])),
            "birds": int(rng.integers(0, 5))}


def make_store(rng, n: int):
    problems = [random_problem(rng) for _ in range(n // 2)]
    problems += [problems[int(i)] for i in rng.integers(0, len(problems), n - len(problems))]  # exact twins
    store = CaseStore(SPEC.problem, SPEC.solution)
    for i, p in enumerate(problems):
        store.append(i + 1, p, {"angle": float(rng.uniform(-80, 80))})
    return store, problems


def search(space, qcols, store, weights, k, seed, full: bool, monkeypatch):
    """nearest() bounded, or with the bound switched off (every case scored); the generator's state after."""
    with monkeypatch.context() as m:
        if full:
            m.setattr(nearest_module, "SEED_ROWS", 10 ** 9)
        rng = np.random.default_rng(seed)
        rows, scores, per_feature = nearest(space, qcols, store, len(store), weights, k, lambda s: top_k(s, k, rng))
        return rows, scores, per_feature, rng.bit_generator.state


WEIGHTS = [(1.0, 1.0, 1.0, 1.0), (0.3, 2.0, 0.5, 0.0), (0.0, 1.0, 0.0, 0.0), (1.0, 0.0, 1.0, 1.0),
           (0.1, 0.1, 3.0, 0.2)]


@pytest.mark.parametrize("weights", WEIGHTS)
@pytest.mark.parametrize("k", [1, 4, 25])
def test_bounded_search_equals_scoring_every_case(weights, k, monkeypatch):
    rng = np.random.default_rng(len(WEIGHTS) * k + WEIGHTS.index(weights))
    store, problems = make_store(rng, 1500)
    space = FeatureSpace(SPEC, store)
    pointset_rows = []
    real_distance = nearest_module._distance

    def counting(space_, qcols, store_, i, rows):
        if space_.problem[i][0].name == "pigs":
            pointset_rows.append(len(np.arange(len(store_))[rows]))
        return real_distance(space_, qcols, store_, i, rows)

    monkeypatch.setattr(nearest_module, "_distance", counting)
    for q in range(12):
        problem = problems[int(rng.integers(0, len(problems)))] if q % 3 == 0 else random_problem(rng)
        qcols = query_columns(SPEC, problem)
        pointset_rows.clear()
        got = search(space, qcols, store, weights, k, q, False, monkeypatch)
        bounded_cost = sum(pointset_rows)
        want = search(space, qcols, store, weights, k, q, True, monkeypatch)
        np.testing.assert_array_equal(got[0], want[0])           # same cases, same order
        assert got[1].tobytes() == want[1].tobytes()              # same scores to the last bit
        assert got[2].tobytes() == want[2].tobytes()
        assert got[3] == want[3]                                  # the ties drew the same numbers
        assert np.all(np.diff(got[1]) >= 0) and len(got[0]) == k
        if weights == WEIGHTS[0] and k < 25:                      # equal weights: the cheap features
            assert bounded_cost < len(store) / 3                  # rule out most cases


def test_ties_at_the_cut_are_all_candidates(monkeypatch):
    """Many cases tie with the k-th: the bound keeps every one of them, so the draw among them is the
    full computation's."""
    store = CaseStore(SPEC.problem, SPEC.solution)
    same = {"score": 50, "pigs": [(1.0, 1.0)], "level": "a", "birds": 2}
    for i in range(400):
        store.append(i + 1, same if i % 2 else {**same, "score": 55}, {"angle": 0.0})
    space = FeatureSpace(SPEC, store)
    qcols = query_columns(SPEC, same)
    for seed in range(5):
        got = search(space, qcols, store, (1.0, 1.0, 1.0, 1.0), 3, seed, False, monkeypatch)
        want = search(space, qcols, store, (1.0, 1.0, 1.0, 1.0), 3, seed, True, monkeypatch)
        np.testing.assert_array_equal(got[0], want[0])
        assert np.all(got[0] % 2 == 1) and got[3] == want[3]


def test_a_negative_point_set_weight_scores_every_case(monkeypatch):
    """A negative weight on the point sets breaks the lower bound (a far set lowers the score): every
    case is then scored. A negative weight elsewhere keeps it (the point sets only add)."""
    rng = np.random.default_rng(3)
    store, problems = make_store(rng, 600)
    space = FeatureSpace(SPEC, store)
    for weights in ((1.0, -0.5, 1.0, 1.0), (1.0, 1.0, -0.5, 1.0)):
        for q in range(6):
            qcols = query_columns(SPEC, random_problem(rng))
            got = search(space, qcols, store, weights, 4, q, False, monkeypatch)
            want = search(space, qcols, store, weights, 4, q, True, monkeypatch)
            np.testing.assert_array_equal(got[0], want[0])
            assert got[1].tobytes() == want[1].tobytes()


def test_a_point_set_distance_does_not_depend_on_the_rows_beside_it(monkeypatch):
    """What the bound relies on: a case's point-set distance is the same bits whether computed over the
    whole store, in small blocks or alone."""
    import learner.metrics as metrics
    rng = np.random.default_rng(8)
    store, problems = make_store(rng, 1000)
    space = FeatureSpace(SPEC, store)
    qcols = query_columns(SPEC, random_problem(rng))
    whole = nearest_module._distance(space, qcols, store, 1, slice(0, len(store)))
    monkeypatch.setattr(metrics, "POINTSET_BLOCK", 7)
    assert nearest_module._distance(space, qcols, store, 1, slice(0, len(store))).tobytes() == whole.tobytes()
    alone = [nearest_module._distance(space, qcols, store, 1, np.array([r]))[0] for r in range(0, 1000, 37)]
    assert np.array(alone).tobytes() == whole[::37].tobytes()
