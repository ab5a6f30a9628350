"""Retrieval strategies: kNN returns the nearest cases, each id with its own distance (against a
reference worked out from the metric definitions), random is uniform, ties are
broken at random with a seeded generator, the store is live."""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from learner.library import CaseLibrary
from learner.retrieval import (AdaptiveRetriever, EmptyLibraryError, KNNRetriever, RandomRetriever,
                               make_retriever, top_k)
from learner.spec import parse_spec
from learner_specs import SMALL_SPEC, toy_state, toy_touch

SPEC = parse_spec(SMALL_SPEC)
CHI2_999 = {9: 27.877, 19: 43.820}  # chi-square 99.9 % quantiles by degrees of freedom


def library(cases) -> CaseLibrary:
    lib = CaseLibrary(":memory:", "toy")
    lib.reencode(SPEC)
    lib.add_cases([(toy_state(s, pigs), toy_touch(a), None, None) for s, pigs, a in cases])
    return lib


def random_cases(n, rng):
    return [(int(rng.integers(0, 100)), [tuple(rng.uniform(0, 9, 2)) for _ in range(rng.integers(0, 4))],
             float(rng.uniform(-80, 80))) for _ in range(n)]


def chamfer(p, q, scale):
    """The point-set metric worked out from its definition (symmetric chamfer: each point's distance to
    the nearest point of the other set, capped at `scale`, averaged per set, the two averages averaged,
    over `scale`; empty against empty 0, empty against any other 1), point by point in plain Python."""
    if not p and not q:
        return 0.0
    if not p or not q:
        return 1.0

    def side(a, b):
        return sum(min(min(math.dist(x, y) for y in b), scale) for x in a) / len(a)
    return 0.5 * (side(p, q) + side(q, p)) / scale


def packet_problem(state_xml):
    """(score, pig points) read back from a stored state packet with ElementTree."""
    root = ET.fromstring(state_xml)
    return int(root.get("score")), [(float(e.get("x")), float(e.get("y"))) for e in root.iter("pig")]


def reference_distance(query, case):
    """SMALL_SPEC's equal-weight distance: the score's range metric over [0, 100] plus the chamfer."""
    (qs, qp), (cs, cp) = query, case
    return min(abs(qs - cs) / 100.0, 1.0) + chamfer(qp, cp, 3.0)


def test_knn_ids_are_the_nearest_cases_with_their_own_distances():
    """Each id comes with its own distance (recomputed from the packet stored under that id), nearest
    first, and no case left out is nearer than one retrieved."""
    rng = np.random.default_rng(1)
    lib = library(random_cases(200, rng))
    stored = {c.id: packet_problem(c.problem_xml) for c in lib.cases()}
    knn = KNNRetriever(SPEC, k=5, seed=0).fit(lib.store())
    for _ in range(20):
        qs, qp, _ = random_cases(1, rng)[0]
        got = knn.query({"score": qs, "pigs": qp}, 5)
        ref = {cid: reference_distance((qs, qp), case) for cid, case in stored.items()}
        kth = sorted(ref.values())[4]
        assert len(set(got.case_ids)) == 5
        for cid, d in zip(got.case_ids, got.distances):
            assert d == pytest.approx(ref[cid], abs=1e-5), cid
        assert list(got.distances) == sorted(got.distances)
        assert max(ref[cid] for cid in got.case_ids) <= kth + 1e-5
        assert {cid for cid, d in ref.items() if d < kth - 1e-5} <= set(got.case_ids)
        assert got.weights == {"score": 1.0, "pigs": 1.0}
        assert 0.0 <= got.confidence <= 1.0 and got.strategy == "knn"


def test_a_stored_problem_retrieves_its_own_case_first():
    """The first id is the one the workstation and the bench record as the case reused: asked a stored
    problem, every strategy but random puts that very case first, at distance 0."""
    rng = np.random.default_rng(8)
    lib = library([(int(score), [tuple(rng.uniform(0, 9, 2))], 0.0) for score in rng.permutation(100)[:40]])
    for strategy in ("knn", "adaptive"):
        r = make_retriever(SPEC, strategy, k=3, seed=0).fit(lib.store())
        for case in lib.cases():
            score, pigs = packet_problem(case.problem_xml)
            got = r.query({"score": score, "pigs": pigs})
            assert got.case_ids[0] == case.id, strategy
            assert got.distances[0] == pytest.approx(0.0, abs=1e-6) and got.distances[1] > 0


def test_random_retrieval_is_uniform():
    lib = library(random_cases(10, np.random.default_rng(2)))
    rnd = RandomRetriever(SPEC, k=1, seed=3).fit(lib.store())
    draws = 5000
    counts = np.bincount([rnd.query({"score": 50, "pigs": []}).rows[0] for _ in range(draws)], minlength=10)
    expected = draws / 10
    assert ((counts - expected) ** 2 / expected).sum() < CHI2_999[9]
    assert counts.min() > 0


def test_random_k_draws_distinct_cases_uniformly():
    lib = library(random_cases(20, np.random.default_rng(4)))
    rnd = RandomRetriever(SPEC, k=4, seed=5).fit(lib.store())
    counts = np.zeros(20)
    for _ in range(2000):
        r = rnd.query({"score": 1, "pigs": [(1, 1)]})
        assert len(set(r.rows.tolist())) == 4
        counts[r.rows] += 1
    expected = counts.sum() / 20
    assert ((counts - expected) ** 2 / expected).sum() < CHI2_999[19]


def test_ties_are_broken_at_random_reproducibly():
    lib = library([(50, [(1, 1)], float(a)) for a in range(10)])  # ten identical problems
    def draw(seed):
        knn = KNNRetriever(SPEC, k=1, seed=seed).fit(lib.store())
        return [knn.query({"score": 50, "pigs": [(1, 1)]}).case_ids[0] for _ in range(400)]
    first = draw(11)
    assert draw(11) == first                      # seeded
    assert draw(12) != first
    counts = np.bincount(first)[1:]
    assert len(counts) == 10 and counts.min() > 15  # every tied case gets picked


def test_top_k_orders_and_breaks_ties():
    """The smallest scores in order; the ties at the k-th score fill the rest, each tied index picked
    in some draws (at random) and the same ones again from the same seed."""
    rng = np.random.default_rng(0)
    distinct = rng.permutation(1000).astype(float)
    assert top_k(distinct, 50, rng).tolist() == np.argsort(distinct)[:50].tolist()
    s = np.array([5.0, 1.0, 3.0, 3.0, 0.5, 3.0, 9.0, 2.0, 3.0, 3.0, 7.0])
    tied = {2, 3, 5, 8, 9}                       # score 3, the 4th and 5th smallest
    draws = [top_k(s, 5, np.random.default_rng(seed)).tolist() for seed in range(200)]
    for got in draws:
        assert got[:3] == [4, 1, 7] and set(got[3:]) <= tied and len(set(got)) == 5
    assert {i for got in draws for i in got[3:]} == tied
    assert top_k(s, 5, np.random.default_rng(7)).tolist() == draws[7]
    assert len(top_k(s[:3], 10, rng)) == 3


def test_query_fills_k_from_the_tied_cases_after_the_nearer_ones():
    """Through a query: five cases nearer than a group of six equal ones come first, in order; the
    remaining two places go to tied cases, every one of them chosen for some seed."""
    nearer = [(s, [(1, 1)], 0.0) for s in range(5)]
    lib = library(nearer + [(20, [(1, 1)], float(a)) for a in range(6)])
    ids = [c.id for c in lib.cases()]
    picked = set()
    for seed in range(60):
        got = KNNRetriever(SPEC, k=7, seed=seed).fit(lib.store()).query({"score": 0, "pigs": [(1, 1)]})
        assert list(got.case_ids[:5]) == ids[:5]
        assert set(got.case_ids[5:]) <= set(ids[5:]) and len(set(got.case_ids)) == 7
        assert got.distances[5:] == pytest.approx((0.2, 0.2))
        picked |= set(got.case_ids[5:])
    assert picked == set(ids[5:])


def test_k_larger_than_the_library_and_empty_library():
    lib = library(random_cases(3, np.random.default_rng(0)))
    r = KNNRetriever(SPEC, k=10).fit(lib.store())
    assert len(r.query({"score": 1, "pigs": []}).case_ids) == 3
    empty = CaseLibrary(":memory:", "toy")
    empty.reencode(SPEC)
    for cls in (AdaptiveRetriever, KNNRetriever, RandomRetriever):
        with pytest.raises(EmptyLibraryError):
            cls(SPEC).fit(empty.store()).query({"score": 1, "pigs": []})


def test_cases_added_after_fit_are_retrieved_at_once():
    lib = library(random_cases(30, np.random.default_rng(6)))
    r = AdaptiveRetriever(SPEC, k=1).fit(lib.store())
    cid = lib.add_case(toy_state(77, [(8.5, 8.5), (0.1, 0.1)]), toy_touch(12))
    assert r.query({"score": 77, "pigs": [(8.5, 8.5), (0.1, 0.1)]}).case_ids == (cid,)


def test_agreement_of_the_retrieved_solutions():
    same = library([(10, [(1, 1)], 30.0), (11, [(1, 1)], 30.0), (90, [(8, 8)], -60.0)])
    knn = KNNRetriever(SPEC, k=2).fit(same.store())
    assert knn.query({"score": 10, "pigs": [(1, 1)]}).agreement == 1.0      # both say 30 degrees
    apart = library([(10, [(1, 1)], 90.0), (11, [(1, 1)], -90.0)])
    knn = KNNRetriever(SPEC, k=2).fit(apart.store())
    assert knn.query({"score": 10, "pigs": [(1, 1)]}).agreement == 0.0      # opposite directions
    assert knn.query({"score": 10, "pigs": [(1, 1)]}, 1).agreement == 1.0


def test_make_retriever_by_name():
    assert isinstance(make_retriever(SPEC), AdaptiveRetriever)  # the spec's strategy
    assert isinstance(make_retriever(SPEC, "random"), RandomRetriever)
    with pytest.raises(ValueError, match="unknown retrieval strategy"):
        make_retriever(SPEC, "psychic")
    with pytest.raises(RuntimeError, match="not fitted"):
        KNNRetriever(SPEC).query({"score": 1, "pigs": []})


def test_all_pairs_distances_of_a_fit_equal_the_per_pair_metric():
    """The weight fit's pair tensors (all-pairs forms: broadcast numbers, a table of strings, the
    point sets' outer loops grouped by count) equal the metric applied pair by pair, empty sets too."""
    rng = np.random.default_rng(7)
    text = SMALL_SPEC.replace('<feature name="pigs"', '<feature name="tag" type="string"><extract>'
                              'string(/state/@tag)</extract><metric name="edit"/></feature><feature name="pigs"')
    spec = parse_spec(text)
    lib = CaseLibrary(":memory:", "toy")
    lib.reencode(spec)
    packets = []
    for s, pigs, a in random_cases(120, rng):
        state = toy_state(s, pigs).replace("<state ", f'<state tag="{rng.choice(["a", "ab", "abc", "b"])}" ')
        packets.append((state, toy_touch(a), None, None))
    lib.add_cases(packets)
    store = lib.store()
    r = AdaptiveRetriever(spec, seed=0)
    from learner.retrieval import FeatureSpace
    space = FeatureSpace(spec, store)
    anchors, cands, D, Y = r.pairs(space, store, len(store))
    I, J = np.repeat(anchors, len(cands)), np.tile(cands, len(anchors))
    per_pair = space.pair_feature_distances(store, I, store, J)
    for k, d in enumerate(per_pair):
        np.testing.assert_allclose(D[k], d.reshape(len(anchors), len(cands)), atol=1e-6)
    np.testing.assert_allclose(Y, space.solution_distances(store, I, J).reshape(len(anchors), len(cands)),
                               atol=1e-6)
    assert {int(n) for n in store.problem["pigs"].data(slice(0, len(store))).counts} >= {0, 1, 2, 3}
