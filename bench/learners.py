"""The learners the bench compares, by name, all on the default slingshot spec and the same protocol:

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

The `ask` learner's threshold is the only tuned parameter: the 70th percentile of the predicted error
(g-hat) of the adaptive learner's own proposals, taught by the same kind of teacher on the tuning levels,
so Darwin asks on roughly the 30% of states he is least sure of (the share the learner notes measured).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

import learner.mlkr  # noqa: F401  (registers the "softnn" strategy)
import learner.relief  # noqa: F401  (registers the "rrelieff" strategy)
import web_tablet
from learner.core import Learner
from learner.library import CaseLibrary

DEFAULT_SPEC = Path(web_tablet.__file__).resolve().parent / "default_spec.xml"
STRATEGIES = ("adaptive", "knn", "random", "lwr", "rrelieff", "softnn", "f2", "ask")
RETRIEVER_OF = {"f2": "adaptive", "ask": "adaptive"}
ASK_QUANTILE = 0.7
TUNING_NOTE = ("Tuned on them: the `ask` learner's help threshold, predicted error > {ask_threshold:.3f} "
               "(the {ask_quantile:.0%} quantile of the adaptive learner's predicted error over "
               "{ask_samples} proposals there).")


def spec_text(strategy: str) -> str:
    """The default spec, with F2's regression target for the `f2` learner."""
    text = DEFAULT_SPEC.read_text(encoding="utf-8")
    if strategy == "f2":
        if 'target="solution-distance"' not in text:
            raise ValueError(f"{DEFAULT_SPEC}: no target=\"solution-distance\" to switch to reuse-outcome")
        text = text.replace('target="solution-distance"', 'target="reuse-outcome"')
    return text


def make_learner(strategy: str, library_path: Path, k: int, seed: int) -> Learner:
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown strategy {strategy!r}; known: {', '.join(STRATEGIES)}")
    library = CaseLibrary(library_path, task="slingshot")
    return Learner(spec_text(strategy), library, strategy=RETRIEVER_OF.get(strategy, strategy), k=k, seed=seed)


def tuned_parameters(tuning_levels: list[str], teacher: str, seed: int = 10_000) -> dict:
    """The `ask` threshold from an adaptive learner taught on the tuning levels (never the evaluated ones)."""
    from bench.protocol import run_job
    from bench.results import Job

    if not tuning_levels:
        raise ValueError("the ask learner needs tuning levels to set its threshold (none given)")
    done = run_job(Job(teacher=teacher, strategy="adaptive", seed=seed, levels=tuple(tuning_levels),
                       queries_per_level=1, ks=(4,), reuses=("weighted-mean",)))
    conf = [s["confidence"] for s in done.shots if s["phase"] == "darwin"]
    return {"ask_threshold": float(np.quantile(conf, ASK_QUANTILE)), "ask_quantile": ASK_QUANTILE,
            "ask_samples": len(conf)}
