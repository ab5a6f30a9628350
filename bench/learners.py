"""The learners the bench compares, by name, on the same protocol and the default slingshot spec (or
the specs given with `--spec`):

| name | what retrieves | source |
|---|---|---|
| adaptive | F1 learned weights (the paper's Robot A), shrunk towards equal weights by CV | `learner.retrieval.AdaptiveRetriever` |
| lwr | the paper's Robot A: plain LWR in the feature-distance space (no shrinkage, no cross-validation) | `learner.retrieval.LWRRetriever` |
| knn | equal weights (Robot B) | `learner.retrieval.KNNRetriever` |
| random | k random cases (Robot C) | `learner.retrieval.RandomRetriever` |
| rrelieff | RReliefF weights on the solution distance | `learner.relief` |
| softnn | diagonal MLKR / soft-nearest-neighbour weights | `learner.mlkr` |
| f2 | adaptive, regressing the outcome of reuse from Darwin's own trials too | spec target `reuse-outcome` |
| ask | adaptive, and Darwin asks for a demonstration when his predicted error is high | threshold tuned |
| adaptive-copy | ablation: adaptive's learned weights, the retrieved solutions copied (no adaptive reuse) | |
| knn-adapt | ablation: equal weights, with adaptive's reuse (adapted to the query where it pays) | |

Only `adaptive` (and `f2`, `ask`, `knn-adapt`, built on it) adapt the solutions they reuse; the paper's
robots (`knn`, `random`, `lwr`) and the other weightings copy them.

The `ask` learner's threshold is the only tuned parameter: the 70th percentile of the predicted error
(g-hat) of the adaptive learner's own proposals, taught by the same kind of teacher on the tuning levels,
so Darwin asks on roughly the 30% of states he is least sure of (the share the learner notes measured);
`bench.tuning.tuned_parameters` sets it.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import learner.mlkr  # noqa: F401  (registers the "softnn" strategy)
import learner.relief  # noqa: F401  (registers the "rrelieff" strategy)
import web_tablet
from learner.core import Learner
from learner.library import CaseLibrary
from learner.spec import Spec, parse_spec

DEFAULT_SPEC = web_tablet.DEFAULT_SPEC_PATH
DEFAULT_STRATEGIES = ("adaptive", "knn", "random", "lwr", "rrelieff", "softnn", "f2", "ask")
STRATEGIES = DEFAULT_STRATEGIES + ("adaptive-copy", "knn-adapt")  # the ablations only when asked for
RETRIEVER_OF = {"f2": "adaptive", "ask": "adaptive", "adaptive-copy": "adaptive", "knn-adapt": "knn"}
ADAPTS = {"adaptive-copy": False, "knn-adapt": True}  # the ablations: reuse switched off or on


def learner_spec(strategy: str, spec_xml: str = "") -> Spec:
    """The spec a learner uses: the given one (default: the slingshot's default spec), with F2's
    regression target for the `f2` learner."""
    spec = parse_spec(spec_xml) if spec_xml else parse_spec(DEFAULT_SPEC.read_bytes(), str(DEFAULT_SPEC))
    return replace(spec, target="reuse-outcome") if strategy == "f2" else spec


def make_learner(strategy: str, library_path: Path, k: int, seed: int, spec_xml: str = "") -> Learner:
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown strategy {strategy!r}; known: {', '.join(STRATEGIES)}")
    library = CaseLibrary(library_path, task="slingshot")
    darwin = Learner(learner_spec(strategy, spec_xml), library, strategy=RETRIEVER_OF.get(strategy, strategy),
                     k=k, seed=seed)
    if strategy in ADAPTS:
        darwin.retriever.adapts = ADAPTS[strategy]
        darwin.fit()
    return darwin

