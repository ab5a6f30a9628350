"""A spec's XPaths evaluated on many packets under a time budget per packet, in a child process that
can be stopped: one costly expression (`count(//*[count(//*[count(//*) > 0]) > 0])` grows with the
cube of a packet's size) must not hold the learner for minutes, and an XPath evaluation inside lxml
cannot be interrupted, so it runs where it can be killed.

`encode_within_budget(spec_text, source, samples)` starts `python -m learner.budget`, sends it the spec
and the packets, and reads one message per feature evaluated. A packet whose features cost more than
`budget_s` of CPU time (the child's own thread time, so a loaded machine does not make a cheap spec
look costly), or that is still running after `WALL_FACTOR` times that in wall time, ends the child; the
spec is refused at the <extract> (or <coord>) of the feature that was running, as `spec:LINE:COL`.
A feature that cannot be extracted from a packet is reported there too. What comes back for a spec
that passed is every packet's encoding, as `Encoder` would give it in-process.
"""
from __future__ import annotations

import os
import pickle
import select
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from learner import xmlsafe
from learner.xmlsafe import XmlProblem

PACKET_BUDGET_S = 0.02       # CPU seconds a packet's features may cost (the bundled spec: ~0.25 ms)
WALL_FACTOR = 50             # a packet still running after budget x this (wall time) is stopped: 1 s
START_S = 30.0               # the child's start (a Python, lxml) may take this long on a loaded machine
MAX_PROBLEMS = 12            # problems reported at most (the first ones)
_LEN = 4                     # bytes of a message's length prefix


@dataclass(frozen=True)
class Sample:
    """Packets to evaluate: a case's problem and solution packets, or a lone state packet."""
    name: str                # as problems name it: "case 12", "the current state packet"
    problem: str | None = None
    solution: str | None = None


@dataclass
class Evaluation:
    problems: list[XmlProblem] = field(default_factory=list)
    encoded: list[tuple[dict | None, dict | None]] = field(default_factory=list)   # one per sample, in order
    cpu_s: list[float] = field(default_factory=list)                                # per sample
    costly: bool = False     # refused for its cost (the evaluation stopped there)

    @property
    def ok(self) -> bool:
        return not self.problems


def encode_within_budget(spec_text: str, source: str, samples: list[Sample], spec=None,
                         budget_s: float = PACKET_BUDGET_S, max_problems: int = MAX_PROBLEMS) -> Evaluation:
    """Evaluate a (parsed, valid) spec's features on every sample in a child process; see the module
    doc. `spec`: the parsed spec, to name problems at their features (parsed from `spec_text` if not
    given)."""
    from learner.spec import parse_spec

    spec = spec or parse_spec(spec_text, source=source)
    place = _Places(spec_text, source)
    out = Evaluation()
    here = str(Path(__file__).resolve().parent.parent)   # the child imports this very `learner`
    path = os.pathsep.join(filter(None, [here, os.environ.get("PYTHONPATH")]))
    child = subprocess.Popen([sys.executable, "-m", "learner.budget"], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, bufsize=0,
                             env={**os.environ, "PYTHONPATH": path})
    try:
        _send(child.stdin, (spec_text, source, samples, budget_s))
        child.stdin.close()
        deadline = time.monotonic() + START_S
        at = None
        while True:
            message = _receive(child.stdout.fileno(), deadline)
            if message is None:   # still running past the wall deadline, or the child died
                out.costly = at is not None
                out.problems.append(place.costly(samples, *at, None, budget_s) if at is not None else
                                    XmlProblem(source, 1, 1, "the spec could not be evaluated (its checker stopped)"))
                return out
            kind = message[0]
            if kind == "at":                     # ("at", sample, section, feature): evaluating it now
                at = message[1:]
                deadline = time.monotonic() + wall_limit(budget_s)
            elif kind == "costly":               # ("costly", sample, section, feature, cpu_s)
                out.costly = True
                out.problems.append(place.costly(samples, *message[1:], budget_s))
                return out
            elif kind == "sample":               # ("sample", i, problem, solution, errors, cpu_s)
                _, i, problem, solution, errors, cpu = message
                out.encoded.append((problem, solution))
                out.cpu_s.append(cpu)
                for section, feature, text in errors:
                    if len(out.problems) < max_problems:
                        out.problems.append(place.feature(section, feature, f"{section} {text}"))
                at = None
            elif kind == "bad packet":           # ("bad packet", i, message)
                out.encoded.append((None, None))
                out.cpu_s.append(0.0)
                if len(out.problems) < max_problems:
                    out.problems.append(XmlProblem(source, 1, 1, message[2]))
            elif kind == "done":
                return out
    finally:
        if child.poll() is None:
            child.kill()
        child.wait()
        child.stdout.close()


def wall_limit(budget_s: float) -> float:
    return max(budget_s * WALL_FACTOR, 1.0)


class _Places:
    """Where in the spec's text a feature is: its <extract>, as `source:LINE:COL`."""

    def __init__(self, spec_text: str, source: str):
        data = xmlsafe.as_bytes(spec_text)
        self.root = xmlsafe.parse(data, source)
        self.loc = xmlsafe.Locator(self.root, data, source)

    def feature(self, section: str, name: str, message: str) -> XmlProblem:
        element = next((f.find("extract") for f in self.root.find(section).findall("feature")
                        if f.get("name") == name), self.root)
        return self.loc.problem(element, message)

    def costly(self, samples, i: int, section: str, name: str, cpu_s: float | None, budget_s: float) -> XmlProblem:
        cost = f"{cpu_s * 1000:.0f} ms of CPU" if cpu_s is not None else f"still running after {wall_limit(budget_s):g} s"
        return self.feature(section, name, f"{section} feature {name!r}: XPath too costly ({cost} on "
                            f"{samples[i].name}, over the budget of {budget_s * 1000:.0f} ms per packet)")


# ---------------------------------------------------------------- messages (length-prefixed pickles)

def _send(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(len(data).to_bytes(_LEN, "big") + data)
    stream.flush()


def _receive(fd: int, deadline: float):
    """The next message, or None if none arrived by `deadline` (or the child is gone)."""
    head = _read(fd, _LEN, deadline)
    if head is None:
        return None
    body = _read(fd, int.from_bytes(head, "big"), deadline)
    return None if body is None else pickle.loads(body)


def _read(fd: int, n: int, deadline: float) -> bytes | None:
    chunks, left = [], n
    while left:
        wait = deadline - time.monotonic()
        if wait <= 0 or not select.select([fd], [], [], wait)[0]:
            return None
        chunk = os.read(fd, left)
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


# ---------------------------------------------------------------- the child

def _child() -> None:
    from learner.extraction import ExtractionError, FeatureExtractor
    from learner.spec import parse_spec

    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    head = stdin.read(_LEN)
    spec_text, source, samples, budget_s = pickle.loads(stdin.read(int.from_bytes(head, "big")))
    spec = parse_spec(spec_text, source=source)
    sections = {"problem": (spec.problem_packet, [FeatureExtractor(f) for f in spec.problem]),
                "solution": (spec.solution_packet, [FeatureExtractor(f) for f in spec.solution])}
    for i, sample in enumerate(samples):
        encoded, errors, cpu = {"problem": None, "solution": None}, [], 0.0
        for section, packet in (("problem", sample.problem), ("solution", sample.solution)):
            if packet is None:
                continue
            tag, extractors = sections[section]
            name = f"{sample.name} {section} packet"
            try:
                root = xmlsafe.parse(packet, name)
            except xmlsafe.UnsafeXmlError as e:
                _send(stdout, ("bad packet", i, str(e)))
                break
            if root.tag != tag:
                errors.append((section, extractors[0].feature.name if extractors else "*",
                               f"{name} is <{root.tag}>, not <{tag}>"))
                continue
            values = {}
            for x in extractors:
                _send(stdout, ("at", i, section, x.feature.name))
                t0 = time.thread_time()
                try:
                    values[x.feature.name] = x(root, name)
                except ExtractionError as e:
                    errors.append((section, x.feature.name, str(e)))
                cpu += time.thread_time() - t0
                if cpu > budget_s:
                    _send(stdout, ("costly", i, section, x.feature.name, cpu))
                    return
            encoded[section] = values
        else:
            _send(stdout, ("sample", i, encoded["problem"], encoded["solution"], errors, cpu))
    _send(stdout, ("done",))


if __name__ == "__main__":
    _child()
