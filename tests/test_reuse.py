"""Reuse: similarity-weighted mean (circular for angles, across the +-180 wrap), votes, best outcome."""
from __future__ import annotations

import numpy as np
import pytest

from learner.columns import CaseStore
from learner.outcome import Outcome
from learner.reuse import adapt, circular_mean, similarity_weights, weighted_vote
from learner.spec import parse_spec

SPEC = parse_spec("""<taskSpec name="reuse">
  <problem packet="p"><feature name="x" type="float"><extract>number(/p/@x)</extract>
    <metric name="range" min="0" max="1"/></feature></problem>
  <solution packet="s">
    <feature name="heading" type="float"><extract>number(/s/@h)</extract><metric name="circular"/></feature>
    <feature name="power" type="float"><extract>number(/s/@p)</extract><metric name="range" min="0" max="1"/></feature>
    <feature name="taps" type="int"><extract>number(/s/@t)</extract><metric name="range" min="0" max="10"/></feature>
    <feature name="bird" type="string"><extract>string(/s/@b)</extract><metric name="equality"/></feature>
    <feature name="aim" type="vector" of="float" length="2"><extract>/s/aim/@*</extract><metric name="euclidean" scale="1"/></feature>
    <feature name="marks" type="pointset"><extract>/s/m</extract><coord>number(@x)</coord><coord>number(@y)</coord>
      <metric name="pointset" scale="1"/></feature>
  </solution>
  <outcome packet="r"><score>number(/r/@score)</score></outcome>
  <retrieval strategy="knn" k="3"/><reuse method="weighted-mean"/>
</taskSpec>""")


def store_of(solutions, outcomes=None) -> CaseStore:
    store = CaseStore(SPEC.problem, SPEC.solution)
    for i, s in enumerate(solutions):
        store.append(i + 1, {"x": 0.0}, s, (outcomes or [None] * len(solutions))[i])
    return store


def sol(h, p=0.5, t=1, b="red", aim=(0.0, 0.0), marks=()):
    return {"heading": h, "power": p, "taps": t, "bird": b, "aim": aim, "marks": list(marks)}


def test_circular_mean_across_the_wrap():
    assert abs(circular_mean([179.0, -179.0], [0.5, 0.5])) == pytest.approx(180.0)
    assert circular_mean([179.0, -179.0], [0.5, 0.5]) == pytest.approx(180.0)  # in (-180, 180]
    assert circular_mean([170.0, -150.0], [0.5, 0.5]) == pytest.approx(-170.0)
    assert circular_mean([10.0, 20.0], [0.75, 0.25]) == pytest.approx(12.5, abs=0.05)
    assert circular_mean([350.0, 10.0], [0.5, 0.5]) == pytest.approx(0.0, abs=1e-9)


def test_weighted_mean_reuse_of_every_type():
    store = store_of([sol(178.0, 0.2, 1, "red", (0, 0), [(0, 0)]),
                      sol(-178.0, 0.6, 2, "blue", (1, 1), [(5, 5)]),
                      sol(-176.0, 0.7, 3, "blue", (2, 0), [(9, 9)])])
    out = adapt(SPEC, store, [0, 1, 2], [0.0, 0.0, 0.0], [1.0])  # equally similar
    assert out["heading"] == pytest.approx(-178.67, abs=0.01)   # never near 0
    assert out["power"] == pytest.approx(0.5)
    assert out["taps"] == 2 and isinstance(out["taps"], int)
    assert out["bird"] == "blue"
    assert out["aim"] == pytest.approx((1.0, 1 / 3))
    assert out["marks"] == [(0.0, 0.0)]  # point sets come from the nearest case


def test_nearer_cases_weigh_more():
    store = store_of([sol(10.0, 0.0), sol(50.0, 1.0)])
    near_first = adapt(SPEC, store, [0, 1], [0.1, 0.9], [1.0])
    assert near_first["power"] == pytest.approx(0.1, abs=1e-6)  # 0.9 * 0.0 + 0.1 * 1.0
    w = similarity_weights([0.1, 0.9], [1.0])
    np.testing.assert_allclose(w, [0.9, 0.1], atol=1e-6)
    assert near_first["heading"] < 20.0


def test_vote_ties_go_to_the_first():
    assert weighted_vote(["a", "b"], [0.5, 0.5]) == "a"
    assert weighted_vote(["a", "b", "b"], [0.5, 0.3, 0.3]) == "b"


def test_best_outcome_among_k():
    store = store_of([sol(10.0), sol(20.0), sol(30.0)],
                     [Outcome(100), None, Outcome(9000, 2, True)])
    assert adapt(SPEC, store, [0, 1, 2], [0.0, 0.1, 0.5], [1.0], "best-outcome")["heading"] == 30.0
    # no outcome known: the nearest
    assert adapt(SPEC, store, [1], [0.0], [1.0], "best-outcome")["heading"] == 20.0
    unknown = store_of([sol(10.0), sol(20.0)])
    assert adapt(SPEC, unknown, [1, 0], [0.0, 0.1], [1.0], "best-outcome")["heading"] == 20.0
    with pytest.raises(ValueError, match="unknown reuse method"):
        adapt(SPEC, store, [0], [0.0], [1.0], "median")
