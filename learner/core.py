"""The `Learner`: the case-based reasoner the workstation and the bench call. It ties a spec, a case
library and a retrieval strategy into the CBR cycle: acquire (retain a demonstration), retrieve, reuse
(propose a solution), revise (record an outcome), and keeps the robot's own attempts as trials.

`fit()` may run in a worker thread: it builds a new model and swaps it in, while `retrieve` and
`propose` keep using the previous one; cases acquired meanwhile are retrieved at once, with the
weights of the last finished fit.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

from learner.library import CaseLibrary, Provenance
from learner.outcome import Outcome, OutcomeError, OutcomeReader
from learner.retrieval import FitSummary, Retrieval, make_retriever
from learner.spec import Spec, parse_spec


@dataclass(frozen=True)
class Proposal:
    solution: dict          # solution feature name -> value, to perform
    retrieval: Retrieval    # what it was adapted from (case ids, distances, weights, confidence)
    method: str             # the reuse method


class Learner:
    def __init__(self, spec: Spec | str, library: CaseLibrary, strategy: str | None = None,
                 k: int | None = None, seed: int = 0, auto_fit: bool = True):
        self.spec = _as_spec(spec)
        self.library = library
        self.seed = seed
        self.auto_fit = auto_fit
        self._fit_lock = threading.Lock()
        if library.spec is None or library.spec != self.spec:
            library.reencode(self.spec)
        self._strategy, self._k = strategy or self.spec.strategy, k or self.spec.k
        self._outcomes = OutcomeReader(self.spec.outcome) if self.spec.outcome else None
        self.retriever = make_retriever(self.spec, self._strategy, self._k, seed)
        self.fit()

    # ------------------------------------------------------------ configuration

    @property
    def strategy(self) -> str:
        return self._strategy

    @property
    def k(self) -> int:
        return self._k

    def use_strategy(self, strategy: str, k: int | None = None) -> None:
        """Switch the retrieval strategy (adaptive, knn, random) and optionally k; refits."""
        with self._fit_lock:
            retriever = make_retriever(self.spec, strategy, k or self._k, self.seed)
            retriever.fit(self.library.store("demonstration"), self.library.store("trial"))
            self.retriever, self._strategy, self._k = retriever, strategy, k or self._k

    def apply_spec(self, spec: Spec | str, text: str | None = None, encoded: dict | None = None) -> None:
        """Use a new spec: re-encode every case from its raw packets and refit; the library keeps
        `text` (the spec as written; default: the spec's own XML) as its active spec; `encoded`: the
        cases already encoded with it (`CaseLibrary.reencode`). A spec that does not parse, or cannot
        encode a stored case, raises and leaves the learner as it was."""
        text = spec if isinstance(spec, str) and text is None else text
        spec = _as_spec(spec)
        outcomes = OutcomeReader(spec.outcome) if spec.outcome else None
        retriever = make_retriever(spec, self._strategy, self._k, self.seed)
        with self._fit_lock:
            self.library.reencode(spec, text=text, encoded=encoded)
            retriever.fit(self.library.store("demonstration"), self.library.store("trial"))
            self.spec, self._outcomes, self.retriever = spec, outcomes, retriever

    def fit(self, n_cases: int | None = None, n_trials: int | None = None) -> FitSummary:
        """Refit the retrieval weights on the library (warm-started from the last fit), or on its first
        `n_cases` demonstrations and `n_trials` trials; returns what the fit saw and gave."""
        with self._fit_lock:
            self.retriever.fit(self.library.store("demonstration"), self.library.store("trial"), n_cases, n_trials)
            return self.retriever.last_fit

    @property
    def weights(self) -> dict:
        return self.retriever.weights_

    # ------------------------------------------------------------ the cycle

    def acquire(self, state_xml, touch_xml, provenance=None) -> int:
        """Retain a demonstration: the problem from the state packet, the solution from the touch."""
        case_id = self.library.add_case(state_xml, touch_xml, None, provenance)
        if self.auto_fit:
            self.fit()
        return case_id

    def record_trial(self, state_xml, touch_xml, outcome=None, reused: int | None = None,
                     provenance=None) -> int:
        """Keep a robot attempt as a trial (not retrieved as a demonstration), with the id of the case
        it reused and its outcome (an `Outcome` or a result packet)."""
        outcome = None if outcome is None else self.outcome(outcome)
        prov = Provenance.of(provenance or {"source": "robot"})
        return self.library.add_trial(state_xml, touch_xml, outcome, prov, reused)

    def revise(self, case_id: int, outcome) -> None:
        """Record the outcome (an `Outcome` or a result packet) of a case or trial."""
        self.library.revise(case_id, self.outcome(outcome))

    def outcome(self, outcome) -> Outcome:
        """An `Outcome` as given, or read from a result packet with the spec's <outcome> section."""
        if isinstance(outcome, Outcome):
            return outcome
        if self._outcomes is None:
            raise OutcomeError("the spec has no <outcome> section, so a result packet cannot be read")
        return self._outcomes.read(outcome)

    def encode_problem(self, state_xml) -> dict:
        return self.library.encode_problem(state_xml)

    def retrieve(self, state_xml, k: int | None = None, seed: int | None = None) -> Retrieval:
        """The k demonstrations nearest the state, with their distances, the weights and g-hat; `seed`
        breaks ties (see `Retriever.query`)."""
        return self.retriever.query(self.library.encode_problem(state_xml), k, seed)

    def propose(self, state_xml, k: int | None = None, seed: int | None = None) -> Proposal:
        """Retrieve and reuse: the solution to perform in this state."""
        retriever = self.retriever
        problem = self.library.encode_problem(state_xml)
        retrieval = retriever.query(problem, k, seed)
        return Proposal(retriever.solution(problem, retrieval), retrieval, retriever.spec.reuse)


def _as_spec(spec) -> Spec:
    if isinstance(spec, Spec):
        return spec
    if isinstance(spec, (str, bytes)):
        return parse_spec(spec)
    raise TypeError(f"a spec is a Spec or its XML text, not {type(spec).__name__}")


__all__ = ["Learner", "Proposal"]
