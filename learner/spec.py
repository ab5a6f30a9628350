"""The feature spec of a tablet task: XML, validated by `taskspec.xsd`, then checked against the metric
registry, the XPath compiler and, optionally, sample packets.

    <taskSpec name="slingshot">
      <problem packet="state">
        <feature name="score" type="int" weight="learn">
          <extract>number(/state/@score)</extract>
          <metric name="range" min="0" max="100000"/>
        </feature>
        <feature name="pigs" type="pointset">
          <extract>/state/pigs/pig</extract>   <!-- selects the points -->
          <coord>number(@x)</coord><coord>number(@y)</coord>
          <metric name="pointset" scale="3"/>
        </feature>
      </problem>
      <solution packet="touch"> ... </solution>
      <outcome packet="shotResult"> <score>..</score> <killed>..</killed> <success>..</success> </outcome>
      <retrieval strategy="adaptive" k="1" target="solution-distance"/>
      <reuse method="weighted-mean"/>
    </taskSpec>

Every error is reported as `FILE:LINE:COL: message`; `SpecError.errors` holds them all.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from lxml import etree

from learner import metrics, xmlsafe
from learner.extraction import ExtractionError, FeatureExtractor, compile_xpath
from learner.outcome import OutcomeError, OutcomeReader
from learner.xmlsafe import XmlProblem

STRATEGIES = ("adaptive", "knn", "random", "lwr")
TARGETS = ("solution-distance", "reuse-outcome")
REUSE_METHODS = ("weighted-mean", "best-outcome")


class SpecError(ValueError):
    """A spec that cannot be used; `errors` lists every problem found, each `FILE:LINE:COL: message`."""

    def __init__(self, problems: list[XmlProblem]):
        self.problems = list(problems)
        self.errors = [str(p) for p in self.problems]
        super().__init__("\n".join(self.errors))


@dataclass(frozen=True)
class Feature:
    name: str
    type: str                  # string, int, bool, float, vector, pointset
    extract: str               # XPath 1.0 on the packet
    metric: str
    params: tuple = ()         # (name, value) pairs of metric parameters, as given in the spec
    weight: float | None = None  # None: learned; a number: fixed
    of: str | None = None      # element type of a vector
    length: int | None = None  # length of a vector
    coords: tuple = ()         # per-point XPaths of a point set (2 or 3)
    follows: str | None = None  # solution point sets: the problem point set their points move with

    @property
    def type_key(self) -> str:
        """The type as the metric registry names it (e.g. `vector:float`)."""
        return f"vector:{self.of}" if self.type == "vector" else self.type

    @property
    def learned(self) -> bool:
        return self.weight is None

    @property
    def metric_params(self) -> dict:
        return dict(self.params)


@dataclass(frozen=True)
class OutcomeSpec:
    packet: str
    score: str
    killed: str | None = None
    success: str | None = None


@dataclass(frozen=True)
class Spec:
    name: str
    problem_packet: str
    problem: tuple
    solution_packet: str
    solution: tuple
    strategy: str = "adaptive"
    k: int = 1
    target: str = "solution-distance"
    reuse: str = "weighted-mean"
    outcome: OutcomeSpec | None = None
    source: str = field(default="<spec>", compare=False)

    @property
    def problem_names(self) -> list[str]:
        return [f.name for f in self.problem]

    @property
    def solution_names(self) -> list[str]:
        return [f.name for f in self.solution]

    def to_xml(self) -> str:
        """The spec as XML; `parse_spec(spec.to_xml()) == spec`."""
        root = etree.Element("taskSpec", name=self.name)
        for tag, packet, features in (("problem", self.problem_packet, self.problem),
                                      ("solution", self.solution_packet, self.solution)):
            section = etree.SubElement(root, tag, packet=packet)
            for f in features:
                _feature_xml(section, f)
        if self.outcome is not None:
            o = etree.SubElement(root, "outcome", packet=self.outcome.packet)
            for tag in ("score", "killed", "success"):
                if getattr(self.outcome, tag) is not None:
                    etree.SubElement(o, tag).text = getattr(self.outcome, tag)
        etree.SubElement(root, "retrieval", strategy=self.strategy, k=str(self.k), target=self.target)
        etree.SubElement(root, "reuse", method=self.reuse)
        etree.indent(root, space="  ")
        return etree.tostring(root, encoding="unicode") + "\n"


def _feature_xml(section, f: Feature) -> None:
    attrs = {"name": f.name, "type": f.type}
    if f.of is not None:
        attrs["of"] = f.of
    if f.length is not None:
        attrs["length"] = str(f.length)
    attrs["weight"] = "learn" if f.weight is None else repr(f.weight)
    if f.follows is not None:
        attrs["follows"] = f.follows
    e = etree.SubElement(section, "feature", attrs)
    etree.SubElement(e, "extract").text = f.extract
    for c in f.coords:
        etree.SubElement(e, "coord").text = c
    etree.SubElement(e, "metric", {"name": f.metric, **{k: repr(v) for k, v in f.params}})


# ---------------------------------------------------------------- parsing

_SCHEMA: etree.XMLSchema | None = None


def schema() -> etree.XMLSchema:
    global _SCHEMA
    if _SCHEMA is None:
        xsd = resources.files("learner").joinpath("taskspec.xsd").read_bytes()
        _SCHEMA = etree.XMLSchema(etree.fromstring(xsd, etree.XMLParser(resolve_entities=False, no_network=True)))
    return _SCHEMA


def load_spec(path) -> Spec:
    """Read and parse a spec file; raises `SpecError` (or OSError if it cannot be read)."""
    path = Path(path)
    data = path.read_bytes()
    if len(data) > xmlsafe.MAX_BYTES:
        raise SpecError([XmlProblem(str(path), 1, 1, f"spec is {len(data)} bytes, over the limit of {xmlsafe.MAX_BYTES}")])
    return parse_spec(data, source=str(path))


def parse_spec(text: str | bytes, source: str = "<spec>") -> Spec:
    """Parse and check a spec; raises `SpecError` listing every problem."""
    spec, problems = _parse(text, source)
    if problems:
        raise SpecError(problems)
    return spec


def check_spec(text: str | bytes, source: str = "<spec>", sample_packet=None) -> list[str]:
    """Every problem of a spec as `FILE:LINE:COL: message` (empty when it is good). `sample_packet` is one
    packet (XML text) or a list of them, or `(source, text)` pairs; each is checked against the section
    whose `packet` names its root element."""
    spec, problems = _parse(text, source)
    if problems:
        return [str(p) for p in problems]
    samples = sample_packet if isinstance(sample_packet, (list, tuple)) else ([sample_packet] if sample_packet else [])
    out = []
    for i, sample in enumerate(samples):
        name, packet = sample if isinstance(sample, tuple) else (f"sample packet {i + 1}", sample)
        out.extend(str(p) for p in check_sample(spec, text, packet, name))
    return out


def _parse(text, source) -> tuple[Spec | None, list[XmlProblem]]:
    data = xmlsafe.as_bytes(text)
    try:
        root = xmlsafe.parse(data, source)
    except xmlsafe.UnsafeXmlError as e:
        return None, [e.problem]
    loc = xmlsafe.Locator(root, data, source)
    sch = schema()
    if not sch.validate(root):
        return None, [_schema_problem(root, loc, e) for e in sch.error_log]
    problems: list[XmlProblem] = []
    sections = {}
    for tag in ("problem", "solution"):
        section = root.find(tag)
        sections[tag] = (section.get("packet"),
                         tuple(f for f in (_feature(e, tag, loc, problems) for e in section.findall("feature")) if f))
    outcome = None
    oe = root.find("outcome")
    if oe is not None:
        for child in oe:
            if isinstance(child.tag, str):
                _check_xpath(child.text or "", child, loc, problems, f"outcome {child.tag}")
        outcome = OutcomeSpec(oe.get("packet"), *(_text(oe.find(t)) for t in ("score", "killed", "success")))
    re_ = root.find("retrieval")
    spec = Spec(name=root.get("name"), problem_packet=sections["problem"][0], problem=sections["problem"][1],
                solution_packet=sections["solution"][0], solution=sections["solution"][1],
                strategy=re_.get("strategy"), k=int(re_.get("k", "1")),
                target=re_.get("target", "solution-distance"), reuse=root.find("reuse").get("method"),
                outcome=outcome, source=source)
    _check_follows(spec, section_elements=root.find("solution").findall("feature"), loc=loc, problems=problems)
    if spec.target == "reuse-outcome" and outcome is None:
        problems.append(loc.problem(re_, "target 'reuse-outcome' needs an <outcome> section", "target"))
    if spec.reuse == "best-outcome" and outcome is None:
        problems.append(loc.problem(root.find("reuse"), "reuse 'best-outcome' needs an <outcome> section", "method"))
    return spec, problems


def _check_follows(spec: Spec, section_elements, loc, problems) -> None:
    """A solution point set follows a problem point set with as many coordinates."""
    problem = {f.name: f for f in spec.problem}
    by_name = {e.get("name"): e for e in section_elements}
    for f in spec.solution:
        if f.follows is None:
            continue
        target = problem.get(f.follows)
        if target is None or target.type != "pointset" or len(target.coords) != len(f.coords):
            why = ("is no problem feature" if target is None else "is not a point set" if target.type != "pointset"
                   else f"has {len(target.coords)} coordinates, not {len(f.coords)}")
            problems.append(loc.problem(by_name[f.name], f"solution feature {f.name!r}: follows {f.follows!r}, which "
                                                         f"{why}", "follows"))


def _text(e):
    return None if e is None else (e.text or "").strip()


def _schema_problem(root, loc: xmlsafe.Locator, entry) -> XmlProblem:
    element, attribute = None, None
    try:
        found = root.getroottree().xpath(entry.path) if entry.path else []
        element = found[0] if found else None
    except etree.XPathError:
        element = None
    message = entry.message
    if "attribute '" in message:
        attribute = message.split("attribute '", 1)[1].split("'", 1)[0]
    if element is not None:
        return loc.problem(element, message, attribute)
    return XmlProblem(loc.source, entry.line or 1, (entry.column or 0) + 1, message)


def _check_xpath(expr, element, loc, problems, what) -> bool:
    try:
        compile_xpath(expr.strip())
    except etree.XPathError as e:
        problems.append(loc.problem(element, f"{what}: XPath {expr.strip()!r} does not compile: {e}"))
        return False
    return True


def _feature(e, section: str, loc, problems) -> Feature | None:
    name, type_ = e.get("name"), e.get("type")
    where = f"{section} feature {name!r}"
    n_before = len(problems)
    of, length = e.get("of"), e.get("length")
    if type_ == "vector" and (of is None or length is None):
        problems.append(loc.problem(e, f"{where}: a vector needs 'of' and 'length'"))
    if type_ != "vector" and (of is not None or length is not None):
        problems.append(loc.problem(e, f"{where}: 'of' and 'length' apply to vectors only", "of" if of else "length"))
    coords = [c for c in e.findall("coord")]
    if type_ == "pointset" and len(coords) not in (2, 3):
        problems.append(loc.problem(e, f"{where}: a point set needs 2 or 3 <coord> expressions, has {len(coords)}"))
    if type_ != "pointset" and coords:
        problems.append(loc.problem(coords[0], f"{where}: <coord> applies to point sets only"))
    extract = e.find("extract")
    _check_xpath(extract.text or "", extract, loc, problems, where)
    for c in coords:
        _check_xpath(c.text or "", c, loc, problems, f"{where} coord")
    # a solution feature's weight is its share of the solution distance: fixed, 1 by default
    weight_text = e.get("weight", "learn" if section == "problem" else "1")
    if weight_text == "learn" and section == "solution":
        problems.append(loc.problem(e, f"{where}: a solution feature's weight is fixed (a number), not learned", "weight"))
        weight_text = "1"
    weight = None if weight_text == "learn" else float(weight_text)
    if weight is not None and not math.isfinite(weight):
        problems.append(loc.problem(e, f"{where}: weight must be finite", "weight"))
    me = e.find("metric")
    params = _metric_params(me, type_ if type_ != "vector" else f"vector:{of}", where, loc, problems)
    follows = e.get("follows")
    if follows is not None and (section != "solution" or type_ != "pointset"):
        problems.append(loc.problem(e, f"{where}: 'follows' applies to solution point sets only", "follows"))
    if len(problems) > n_before:
        return None
    return Feature(name=name, type=type_, extract=extract.text.strip(), metric=me.get("name"),
                   params=params, weight=weight, of=of, length=int(length) if length else None,
                   coords=tuple(c.text.strip() for c in coords), follows=follows)


def _metric_params(me, type_key, where, loc, problems) -> tuple:
    name = me.get("name")
    try:
        metric = metrics.get_metric(name)
    except KeyError as err:
        problems.append(loc.problem(me, f"{where}: {err.args[0]}", "name"))
        return ()
    if type_key not in metric.types:
        problems.append(loc.problem(me, f"{where}: metric {name!r} does not apply to type {type_key!r} "
                                        f"(it takes {', '.join(sorted(metric.types))})", "name"))
    params = []
    for attr, value in me.attrib.items():
        if attr == "name":
            continue
        if attr not in metric.params:
            known = ", ".join(metric.params) or "none"
            problems.append(loc.problem(me, f"{where}: metric {name!r} has no parameter {attr!r} (it takes {known})", attr))
            continue
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not math.isfinite(number):
            problems.append(loc.problem(me, f"{where}: metric parameter {attr}={value!r} is not a finite number", attr))
            continue
        params.append((attr, number))
    if metric.check is not None and len(params) == len(me.attrib) - 1:
        message = metric.check(dict(params))
        if message:
            problems.append(loc.problem(me, f"{where}: metric {name!r}: {message}"))
    given = set(me.attrib) - {"name"}  # a bad value is reported once, above, not also as missing
    for p, default in metric.params.items():
        if default is metrics.REQUIRED and p not in given:
            problems.append(loc.problem(me, f"{where}: metric {name!r} needs parameter {p!r}"))
    return tuple(params)


# ---------------------------------------------------------------- sample packets


def check_sample(spec: Spec, spec_text, packet, packet_name: str = "sample packet") -> list[XmlProblem]:
    """Problems of extracting the spec's features from one sample packet, placed at the feature's
    <extract> in the spec (or at the packet, when the packet itself is bad)."""
    try:
        root = xmlsafe.parse(packet, packet_name)
    except xmlsafe.UnsafeXmlError as e:
        return [e.problem]
    data = xmlsafe.as_bytes(spec_text)
    spec_root = xmlsafe.parse(data, spec.source)
    loc = xmlsafe.Locator(spec_root, data, spec.source)
    sections = [("problem", spec.problem_packet, spec.problem), ("solution", spec.solution_packet, spec.solution)]
    readers = [p for _, p, _ in sections] + ([spec.outcome.packet] if spec.outcome else [])
    if root.tag not in readers:
        expected = ", ".join(f"<{p}>" for p in dict.fromkeys(readers))
        return [loc.problem(spec_root, f"{packet_name} is <{root.tag}>, which no section reads (expected {expected})")]
    problems = []
    for tag, packet, features in sections:
        if packet != root.tag:
            continue
        elements = {e.get("name"): e for e in spec_root.find(tag).findall("feature")}
        for f in features:
            try:
                FeatureExtractor(f)(root, packet_name)
            except ExtractionError as err:
                problems.append(loc.problem(elements[f.name].find("extract"), f"{tag} {err}"))
    if spec.outcome and spec.outcome.packet == root.tag:
        try:
            OutcomeReader(spec.outcome).read(root, packet_name)
        except OutcomeError as err:
            problems.append(loc.problem(spec_root.find("outcome"), str(err)))
    return problems
