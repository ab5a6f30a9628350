"""Feature extraction: a feature's XPath 1.0 expression (EXSLT math allowed) evaluated on a packet, its
result converted to the feature's type. A feature that extracts nothing, too much or the wrong type
raises `ExtractionError` naming the feature and the packet."""
from __future__ import annotations

import math
import re

from lxml import etree

from learner import xmlsafe

NAMESPACES = {"math": "http://exslt.org/math"}
_EMPTY = etree.fromstring("<empty/>")
_SPLIT = re.compile(r"[\s,]+")


class ExtractionError(ValueError):
    def __init__(self, feature: str, message: str, packet: str = "packet"):
        super().__init__(f"feature {feature!r}: {message} from {packet}")
        self.feature = feature
        self.detail = message
        self.packet = packet


def compile_xpath(expr: str) -> etree.XPath:
    """Compile `expr`, and evaluate it once on an empty document so that an unknown function or
    namespace prefix (which lxml reports only on evaluation) fails here; raises `etree.XPathError`."""
    xp = etree.XPath(expr, namespaces=NAMESPACES, smart_strings=False)
    xp(_EMPTY)
    return xp


def _node_string(node) -> str:
    if isinstance(node, str):
        return node
    if isinstance(node, etree._Element):
        return "".join(node.itertext())
    return str(node)


def _parse_bool(text: str):
    low = text.strip().lower()
    if low in ("true", "1"):
        return True
    if low in ("false", "0"):
        return False
    raise ValueError(f"{text!r} is not a bool (true, false, 1, 0)")


def convert_scalar(value, type_: str):
    """One XPath result item to a value of `type_` (int and float as float, bool as bool, string as str);
    raises ValueError with the reason."""
    if isinstance(value, bool):
        if type_ == "bool":
            return value
        raise ValueError(f"extracts a boolean ({str(value).lower()}), not {type_}")
    if isinstance(value, float):
        if math.isnan(value):
            raise ValueError("extracts NaN (nothing there, or not a number)")
        if type_ == "float":
            return value
        if type_ == "int":
            if not value.is_integer():
                raise ValueError(f"extracts {value!r}, not an int")
            return value
        if type_ == "bool" and value in (0.0, 1.0):
            return bool(value)
        raise ValueError(f"extracts a number ({value!r}), not {type_}")
    text = _node_string(value)
    if text.strip() == "":
        raise ValueError("extracts nothing (an empty string)")
    if type_ == "string":
        return text
    if type_ == "bool":
        return _parse_bool(text)
    try:
        number = float(text)
    except ValueError:
        raise ValueError(f"extracts {text!r}, not {'an int' if type_ == 'int' else 'a float'}") from None
    return convert_scalar(number, type_)


class FeatureExtractor:
    """Extracts one feature (a `spec.Feature`) from a parsed packet."""

    def __init__(self, feature):
        self.feature = feature
        self._xpath = compile_xpath(feature.extract)
        self._coords = [compile_xpath(c) for c in feature.coords]

    def __call__(self, root: etree._Element, packet: str = "packet"):
        try:
            return self._extract(root)
        except ValueError as e:
            raise ExtractionError(self.feature.name, str(e), packet) from None
        except etree.XPathError as e:
            raise ExtractionError(self.feature.name, f"XPath fails: {e}", packet) from None

    def _extract(self, root):
        f = self.feature
        result = self._xpath(root)
        if f.type == "pointset":
            return self._points(result)
        if f.type == "vector":
            items = _SPLIT.split(result.strip()) if isinstance(result, str) else result
            if not isinstance(items, list):
                raise ValueError(f"extracts a single {type(result).__name__}, not a vector of {f.length}")
            items = [i for i in items if not (isinstance(i, str) and i == "")]
            if len(items) != f.length:
                raise ValueError(f"extracts {len(items)} values, not a vector of {f.length}")
            return tuple(convert_scalar(i, f.of) for i in items)
        if isinstance(result, list):
            if not result:
                raise ValueError("extracts nothing (an empty node-set)")
            if len(result) > 1:
                raise ValueError(f"extracts {len(result)} nodes, not one {f.type}")
            result = result[0]
        return convert_scalar(result, f.type)

    def _points(self, nodes):
        if not isinstance(nodes, list) or any(not isinstance(n, etree._Element) for n in nodes):
            raise ValueError("must select elements (a node-set) for a point set")
        points = []
        for node in nodes:
            point = []
            for i, coord in enumerate(self._coords):
                value = coord(node)
                if isinstance(value, list):
                    if len(value) != 1:
                        raise ValueError(f"coordinate {i + 1} extracts {len(value)} nodes at point {len(points) + 1}")
                    value = value[0]
                point.append(convert_scalar(value, "float"))
            points.append(tuple(point))
        return points


class Encoder:
    """Encodes packets with a spec: the problem features from a problem packet, the solution features
    from a solution packet. A packet of the wrong kind or a feature that fails raises `ExtractionError`."""

    def __init__(self, spec):
        self.spec = spec
        self._problem = [FeatureExtractor(f) for f in spec.problem]
        self._solution = [FeatureExtractor(f) for f in spec.solution]

    def _encode(self, packet, expected: str, extractors, packet_name: str) -> dict:
        root = xmlsafe.parse(packet, packet_name) if isinstance(packet, (str, bytes)) else packet
        if root.tag != expected:
            raise ExtractionError("*", f"expected a <{expected}> packet, got <{root.tag}>", packet_name)
        return {x.feature.name: x(root, packet_name) for x in extractors}

    def problem(self, packet, packet_name: str = "problem packet") -> dict:
        return self._encode(packet, self.spec.problem_packet, self._problem, packet_name)

    def solution(self, packet, packet_name: str = "solution packet") -> dict:
        return self._encode(packet, self.spec.solution_packet, self._solution, packet_name)
