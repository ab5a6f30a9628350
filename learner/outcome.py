"""The outcome of a shot (or of any attempt at a task): what revise records on a case or trial.
Read from a result packet with the XPaths of the spec's <outcome> section, so the learner needs to
know nothing of the packet's meaning."""
from __future__ import annotations

import math
from dataclasses import dataclass

from learner import xmlsafe
from learner.extraction import compile_xpath, convert_scalar


class OutcomeError(ValueError):
    pass


@dataclass(frozen=True)
class Outcome:
    score: float               # score gained by the attempt
    killed: int = 0            # targets destroyed (pigs killed)
    success: bool = False      # the task (level) was completed

    @property
    def log_score(self) -> float:
        """log10(1 + score): the paper's performance scale."""
        return math.log10(1.0 + max(self.score, 0.0))


class OutcomeReader:
    """Reads an `Outcome` from a result packet with a spec's `OutcomeSpec`."""

    def __init__(self, outcome_spec):
        self.spec = outcome_spec
        self._xp = {name: compile_xpath(getattr(outcome_spec, name))
                    for name in ("score", "killed", "success") if getattr(outcome_spec, name) is not None}

    def read(self, packet, packet_name: str = "result packet") -> Outcome:
        root = packet if not isinstance(packet, (str, bytes)) else xmlsafe.parse(packet, packet_name)
        if root.tag != self.spec.packet:
            raise OutcomeError(f"outcome: {packet_name} is <{root.tag}>, not <{self.spec.packet}>")
        values = {}
        for name, xp in self._xp.items():
            result = xp(root)
            if isinstance(result, list):
                if len(result) != 1:
                    raise OutcomeError(f"outcome {name}: extracts {len(result)} nodes from {packet_name}, not one")
                result = result[0]
            try:
                values[name] = convert_scalar(result, "bool" if name == "success" else "float")
            except ValueError as e:
                raise OutcomeError(f"outcome {name}: {e} from {packet_name}") from None
        return Outcome(float(values["score"]), int(values.get("killed", 0)), bool(values.get("success", False)))
