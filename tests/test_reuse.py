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


# ---------------------------------------------------------------- adapting to the query (adaptive learner)

def linear_task(n, rng, slope=0.6, noise=0.003):
    """4 features; the solution depends linearly on x0 alone, y = 0.2 + slope * x0."""
    x = rng.uniform(0, 1, (n, 4))
    return x, 0.2 + slope * x[:, 0] + rng.normal(0, noise, n)


def reuse_error(retriever, lib, xq, yq) -> float:
    """Mean |reused y - true y| over fresh queries, k = 1 (the solution of the nearest case, as reuse
    gives it)."""
    errs = []
    for q, t in zip(xq, yq):
        problem = {f"x{j}": float(v) for j, v in enumerate(q)}
        errs.append(abs(retriever.solution(problem, retriever.query(problem, 1))["y"] - t))
    return float(np.mean(errs))


def synthetic(x, y, strategy):
    from learner.library import CaseLibrary
    from learner.retrieval import make_retriever
    from learner_specs import synthetic_packets, synthetic_spec

    spec = parse_spec(synthetic_spec(x.shape[1]))
    lib = CaseLibrary(":memory:", "synthetic")
    lib.reencode(spec)
    lib.add_cases(synthetic_packets(x, y))
    return make_retriever(spec, strategy, seed=0).fit(lib.store()), lib


def test_adaptive_reuse_follows_a_solution_linear_in_a_feature():
    """Copying the nearest case's y misses by the slope times the query's difference in x0; the adaptive
    learner's local linear fit over the neighbours corrects for it (kNN copies)."""
    for seed in range(3):
        rng = np.random.default_rng(seed)
        x, y = linear_task(30, rng)
        xq, yq = linear_task(100, rng, noise=0.0)
        ada, lib = synthetic(x, y, "adaptive")
        knn, _ = synthetic(x, y, "knn")
        assert "y" in ada.model_.adaptation.linear
        assert reuse_error(ada, lib, xq, yq) < 0.5 * reuse_error(knn, lib, xq, yq)


def test_adaptive_reuse_copies_where_adapting_does_not_pay():
    """Where the solution does not follow the problem linearly (a different y for every state, no
    trend), the library shows that a local fit only adds noise, so the adaptive learner copies."""
    for seed in range(3):
        rng = np.random.default_rng(seed)
        x = rng.uniform(0, 1, (40, 4))
        y = np.sign(np.sin(25 * x[:, 0])) * 0.3 + 0.5
        ada, _ = synthetic(x, y, "adaptive")
        assert "y" not in ada.model_.adaptation.linear


FOLLOW_SPEC = """<taskSpec name="follow">
  <problem packet="p">
    <feature name="targets" type="pointset"><extract>/p/t</extract><coord>number(@x)</coord>
      <coord>number(@y)</coord><metric name="pointset" scale="3"/></feature>
    <feature name="noise" type="float"><extract>number(/p/@n)</extract><metric name="range" min="0" max="1"/></feature>
  </problem>
  <solution packet="s">
    <feature name="effort" type="float"><extract>number(/s/@e)</extract><metric name="range" min="0" max="1"/></feature>
    <feature name="aim" type="pointset" weight="0" follows="targets"><extract>/s/a</extract>
      <coord>number(@x)</coord><coord>number(@y)</coord><metric name="pointset" scale="3"/></feature>
  </solution>
  <retrieval strategy="adaptive" k="1"/><reuse method="weighted-mean"/>
</taskSpec>"""


def follow_cases(n, rng):
    """A target somewhere on a 10 x 4 field and a second one to the right; the demonstrated aim is
    always a little short of the first target, whatever the effort."""
    out = []
    for _ in range(n):
        t = np.array([rng.uniform(0, 10), rng.uniform(0, 4)])
        other = t + [rng.uniform(3, 5), 0.0]
        aim = t + [-0.3, 0.1] + rng.normal(0, 0.02, 2)
        state = f'<p n="{rng.uniform():.4f}"><t x="{t[0]:.4f}" y="{t[1]:.4f}"/><t x="{other[0]:.4f}" y="{other[1]:.4f}"/></p>'
        touch = f'<s e="{rng.uniform():.4f}"><a x="{aim[0]:.4f}" y="{aim[1]:.4f}"/></s>'
        out.append((state, touch, t + [-0.3, 0.1]))
    return out


def test_a_solution_point_follows_the_problem_point_it_was_aimed_at():
    """The aim of a reused shot moves with the target it was aimed at: the adaptive learner's aim lands
    a little short of the query's own target; copying lands where the old target was."""
    from learner.library import CaseLibrary
    from learner.retrieval import make_retriever

    rng = np.random.default_rng(4)
    spec = parse_spec(FOLLOW_SPEC)
    lib = CaseLibrary(":memory:", "follow")
    lib.reencode(spec)
    lib.add_cases([(s, t, None, None) for s, t, _ in follow_cases(40, rng)])
    ada = make_retriever(spec, "adaptive", seed=0).fit(lib.store())
    knn = make_retriever(spec, "knn", seed=0).fit(lib.store())
    assert "aim" in ada.model_.adaptation.follow
    errors = {"adaptive": [], "knn": []}
    for state, _, truth in follow_cases(60, rng):
        problem = lib.encode_problem(state)
        for name, r in (("adaptive", ada), ("knn", knn)):
            aim = r.solution(problem, r.query(problem, 1))["aim"][0]
            errors[name].append(np.linalg.norm(np.subtract(aim, truth)))
    assert np.mean(errors["adaptive"]) < 0.1 < 0.5 < np.mean(errors["knn"])


def test_following_with_no_point_to_follow_leaves_the_solution_as_it_is():
    from learner.reuse import followed

    assert followed([(1.0, 2.0)], [], [(0.0, 0.0)], 3.0) == [(1.0, 2.0)]
    assert followed([(1.0, 2.0)], [(1.0, 1.0)], [], 3.0) == [(1.0, 2.0)]
    assert followed([], [(1.0, 1.0)], [(0.0, 0.0)], 3.0) == []
    assert followed([(1.0, 2.0)], [(1.0, 1.0)], [(9.0, 9.0)], 3.0) == [(1.0, 2.0)]  # nothing corresponds
    assert followed([(1.0, 2.0)], [(1.0, 1.0)], [(1.5, 0.5)], 3.0) == [(1.5, 1.5)]
