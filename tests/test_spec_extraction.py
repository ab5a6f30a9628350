"""Feature extraction: each type from XPath results (attributes, numbers, strings, booleans, node-sets),
and the errors that name the feature and the packet."""
from __future__ import annotations

import pytest

from learner.extraction import Encoder, ExtractionError
from learner.spec import parse_spec

PACKET = """<p level="02-tower" n="3" f="-2.5e-1" flag="true" s1="a" s2="b">
  <v>1.5</v><v>2</v><v>-3</v>
  <bits>1 0 1 1</bits>
  <pt x="1" y="2" z="3"/><pt x="4" y="5" z="6"/>
</p>"""


def encoder(features: str) -> Encoder:
    spec = parse_spec(f'<taskSpec name="x"><problem packet="p">{features}</problem>'
                      '<solution packet="s"><feature name="y" type="float"><extract>/s/@y</extract>'
                      '<metric name="range"/></feature></solution>'
                      '<retrieval strategy="knn"/><reuse method="weighted-mean"/></taskSpec>')
    return Encoder(spec)


def feature(name, type_, extract, metric="equality", extra="", body=""):
    return (f'<feature name="{name}" type="{type_}" {extra}><extract>{extract}</extract>{body}'
            f'<metric name="{metric}"/></feature>')


def test_every_type_extracts():
    enc = encoder(
        feature("level", "string", "/p/@level")
        + feature("n", "int", "/p/@n", "range")
        + feature("twice", "int", "2 * /p/@n", "range")
        + feature("f", "float", "/p/@f", "range")
        + feature("flag", "bool", "/p/@flag")
        + feature("isTower", "bool", "contains(/p/@level, 'tower')")
        + feature("count", "int", "count(/p/v)", "range")
        + feature("biggest", "float", "math:max(/p/v)", "range")
        + feature("v", "vector", "/p/v", "euclidean", 'of="float" length="3"').replace('<metric name="euclidean"/>', '<metric name="euclidean" scale="1"/>')
        + feature("bits", "vector", "string(/p/bits)", "hamming", 'of="bool" length="4"')
        + feature("names", "vector", "/p/@s1 | /p/@s2", "hamming", 'of="string" length="2"')
        + '<feature name="pts" type="pointset"><extract>/p/pt</extract><coord>@x</coord><coord>@y</coord>'
          '<coord>number(@z) * 10</coord><metric name="pointset" scale="1"/></feature>')
    got = enc.problem(PACKET)
    assert got == {"level": "02-tower", "n": 3.0, "twice": 6.0, "f": -0.25, "flag": True, "isTower": True,
                   "count": 3.0, "biggest": 2.0, "v": (1.5, 2.0, -3.0), "bits": (True, False, True, True),
                   "names": ("a", "b"), "pts": [(1.0, 2.0, 30.0), (4.0, 5.0, 60.0)]}


@pytest.mark.parametrize("features, message", [
    (feature("n", "int", "/p/@missing", "range"), "extracts nothing (an empty node-set)"),
    (feature("n", "int", "/p/@f", "range"), "-0.25, not an int"),
    (feature("n", "int", "/p/@level", "range"), "'02-tower', not an int"),
    (feature("b", "bool", "/p/@level"), "'02-tower' is not a bool"),
    (feature("b", "float", "/p/v", "range"), "extracts 3 nodes, not one float"),
    (feature("b", "float", "number(/p/@level)", "range"), "extracts NaN"),
    (feature("s", "string", "string(/p/@nothing)"), "extracts nothing (an empty string)"),
    (feature("v", "vector", "/p/v", "hamming", 'of="float" length="2"'), "extracts 3 values, not a vector of 2"),
    (feature("v", "float", "/p/@flag = 'true'", "range"), "extracts a boolean (true), not float"),
])
def test_extraction_errors_name_feature_and_packet(features, message):
    enc = encoder(features)
    with pytest.raises(ExtractionError) as info:
        enc.problem(PACKET, "state packet 7")
    assert message in str(info.value) and "state packet 7" in str(info.value)
    assert str(info.value).startswith("feature ")


def test_point_set_needs_elements_and_single_coordinates():
    enc = encoder('<feature name="pts" type="pointset"><extract>/p/@n</extract><coord>@x</coord><coord>@y</coord>'
                  '<metric name="pointset" scale="1"/></feature>')
    with pytest.raises(ExtractionError, match="must select elements"):
        enc.problem(PACKET)
    enc = encoder('<feature name="pts" type="pointset"><extract>/p</extract><coord>pt/@x</coord><coord>@n</coord>'
                  '<metric name="pointset" scale="1"/></feature>')
    with pytest.raises(ExtractionError, match="coordinate 1 extracts 2 nodes"):
        enc.problem(PACKET)
    empty = encoder('<feature name="pts" type="pointset"><extract>/p/none</extract><coord>@x</coord><coord>@y</coord>'
                    '<metric name="pointset" scale="1"/></feature>')
    assert empty.problem(PACKET) == {"pts": []}


def test_wrong_packet_kind_and_hostile_packets():
    enc = encoder(feature("n", "int", "/p/@n", "range"))
    with pytest.raises(ExtractionError, match="expected a <p> packet, got <q>"):
        enc.problem("<q/>")
    with pytest.raises(ValueError, match="DOCTYPE"):
        enc.problem('<!DOCTYPE p [<!ENTITY e "3">]><p n="&e;"/>')
    with pytest.raises(ValueError, match=r"packet:1:"):
        enc.problem("<p n='1'", "packet")
