"""Parsing of outside XML (feature specs and packets) that cannot be turned against the machine: no
entity is resolved, no DTD is loaded, the network is never touched, huge trees are refused, a document
over the size limit is refused before parsing, and a document that carries a DTD at all is refused (the
packets and specs have none, so a DOCTYPE can only be an XXE or entity-expansion attempt).

Also maps elements to their line and column: lxml knows only an element's line, so a second pass with
expat (on a document already accepted above) records where each start tag begins."""
from __future__ import annotations

import re

from dataclasses import dataclass
from xml.parsers import expat

from lxml import etree

MAX_BYTES = 1_000_000  # the limit on any spec or packet, in bytes of UTF-8


@dataclass(frozen=True)
class XmlProblem:
    """One thing wrong with an XML document, at a 1-based line and column."""
    source: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        return f"{self.source}:{self.line}:{self.col}: {self.message}"


class UnsafeXmlError(ValueError):
    """The document was refused (too big, malformed, or carrying a DTD)."""

    def __init__(self, problem: XmlProblem):
        super().__init__(str(problem))
        self.problem = problem


def _parser() -> etree.XMLParser:
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False,
                           dtd_validation=False, remove_blank_text=False)


def as_bytes(text: str | bytes) -> bytes:
    return text.encode("utf-8") if isinstance(text, str) else bytes(text)


def parse(text: str | bytes, source: str = "<xml>", limit: int = MAX_BYTES) -> etree._Element:
    """Parse one document safely; raise `UnsafeXmlError` naming source:line:col otherwise."""
    data = as_bytes(text)
    if len(data) > limit:
        raise UnsafeXmlError(XmlProblem(source, 1, 1, f"document is {len(data)} bytes, over the limit of {limit}"))
    try:
        root = etree.fromstring(data, _parser())
    except etree.XMLSyntaxError as e:
        line, col = e.position if e.position else (1, 1)
        raise UnsafeXmlError(XmlProblem(source, max(line, 1), max(col, 1), _bare(e.msg))) from None
    if root is None:
        raise UnsafeXmlError(XmlProblem(source, 1, 1, "empty document"))
    docinfo = root.getroottree().docinfo
    if docinfo.internalDTD is not None or docinfo.doctype:
        raise UnsafeXmlError(XmlProblem(source, 1, 1, "a DOCTYPE is not allowed (no DTD, no entities)"))
    return root


def _bare(message: str) -> str:
    """libxml2's message without its own trailing ", line N, column M": the place is given once, in front."""
    return re.sub(r"(,? line \d+)?, line \d+, column \d+$", "", message)


def element_positions(data: bytes) -> list[tuple[int, int, int]]:
    """(line, col, byte offset) of every start tag in document order, 1-based line and column. Call only
    on a document `parse` accepted (so it has no DTD and expat resolves nothing)."""
    p = expat.ParserCreate()
    p.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    out: list[tuple[int, int, int]] = []

    def start(_name, _attrs):
        out.append((p.CurrentLineNumber, p.CurrentColumnNumber + 1, p.CurrentByteIndex))

    p.StartElementHandler = start
    p.Parse(data, True)
    return out


class Locator:
    """Maps the elements of a parsed tree to line:col (and attributes to the column of their name)."""

    def __init__(self, root: etree._Element, data: bytes, source: str):
        self.source = source
        self._data = data
        elements = [e for e in root.iter() if isinstance(e.tag, str)]
        self._pos = dict(zip(elements, element_positions(data)))

    def at(self, element, attribute: str | None = None) -> tuple[int, int]:
        line, col, offset = self._pos.get(element, (getattr(element, "sourceline", 1) or 1, 1, -1))
        if attribute is None or offset < 0:
            return line, col
        end = self._data.find(b">", offset)
        tag = self._data[offset:end if end >= 0 else len(self._data)]
        i = _find_attribute(tag, attribute.encode())
        if i < 0:
            return line, col
        before = tag[:i]
        newlines = before.count(b"\n")
        if newlines:
            return line + newlines, len(before) - before.rfind(b"\n")
        return line, col + len(before.decode("utf-8", "replace"))

    def problem(self, element, message: str, attribute: str | None = None) -> XmlProblem:
        line, col = self.at(element, attribute)
        return XmlProblem(self.source, line, col, message)


def _find_attribute(tag: bytes, name: bytes) -> int:
    """Offset of `name=` as a whole attribute name inside a start tag, or -1."""
    start = 0
    while True:
        i = tag.find(name, start)
        if i < 0:
            return -1
        after = tag[i + len(name):].lstrip()
        if i > 0 and tag[i - 1:i].isspace() and after.startswith(b"="):
            return i
        start = i + 1
