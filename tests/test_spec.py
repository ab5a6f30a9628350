"""The feature spec: parsing, round trip, and every error class with its FILE:LINE:COL."""
from __future__ import annotations

from pathlib import Path

import pytest

from learner.spec import SpecError, check_spec, load_spec, parse_spec
from learner_specs import SMALL_SPEC

REPO = Path(__file__).resolve().parent.parent
DEFAULT_SPEC = REPO / "web_tablet" / "default_spec.xml"


def pos(text: str, needle: str, nth: int = 0) -> str:
    """`LINE:COL` (1-based) of the nth occurrence of needle in text."""
    i = -1
    for _ in range(nth + 1):
        i = text.index(needle, i + 1)
    line = text.count("\n", 0, i) + 1
    return f"{line}:{i - (text.rfind(chr(10), 0, i) + 1) + 1}"


def errors_of(text: str, source: str = "s.xml") -> list[str]:
    with pytest.raises(SpecError) as info:
        parse_spec(text, source)
    assert str(info.value) == "\n".join(info.value.errors)
    return info.value.errors


def test_small_spec_parses_with_everything_in_it():
    spec = parse_spec(SMALL_SPEC)
    assert spec.name == "toy"
    assert spec.problem_packet == "state" and spec.solution_packet == "touch"
    assert spec.problem_names == ["score", "pigs"] and spec.solution_names == ["angle"]
    score, pigs = spec.problem
    assert score.type == "int" and score.metric == "range" and score.metric_params == {"min": 0.0, "max": 100.0}
    assert score.learned and pigs.coords == ("number(@x)", "number(@y)")
    assert spec.solution[0].weight == 1.0  # a solution feature's share of the solution distance
    assert (spec.strategy, spec.k, spec.target, spec.reuse) == ("adaptive", 2, "solution-distance", "weighted-mean")
    assert spec.outcome.packet == "shotResult"


def test_to_xml_round_trips():
    for text in (SMALL_SPEC, DEFAULT_SPEC.read_text()):
        spec = parse_spec(text)
        again = parse_spec(spec.to_xml())
        assert again == spec
        assert again.to_xml() == spec.to_xml()


def test_default_slingshot_spec_has_participant_3_features():
    spec = load_spec(DEFAULT_SPEC)
    assert spec.problem_names == ["score", "level", "birdsLeft", "pigsLeft", "pigs"]
    assert spec.solution_names == ["angle", "power", "aim"]
    assert [f.type for f in spec.problem] == ["int", "string", "int", "int", "pointset"]
    aim = spec.solution[2]
    assert (aim.type, aim.follows, aim.weight) == ("pointset", "pigs", 0.0)


def test_follows_names_a_problem_point_set_with_as_many_coordinates():
    base = DEFAULT_SPEC.read_text()
    for follows, why in (("ghost", "is no problem feature"), ("score", "is not a point set")):
        text = base.replace('follows="pigs"', f'follows="{follows}"')
        (err,) = errors_of(text)
        assert err.startswith(f"s.xml:{pos(text, 'follows=')}: ") and why in err
    text = base.replace('<feature name="score" type="int" weight="learn">',
                        '<feature name="score" type="int" weight="learn" follows="pigs">')
    (err,) = errors_of(text)
    assert "'follows' applies to solution point sets only" in err


def test_xml_syntax_error_has_line_and_column():
    text = SMALL_SPEC.replace('<feature name="pigs" type="pointset">', '<feature name="pigs" type="pointset"')
    (err,) = errors_of(text)
    # the parser notices at the next tag, the <extract> of that feature
    assert err.startswith(f"s.xml:{pos(text, '<extract>/state/pigs')}: ")
    assert "error parsing attribute name" in err


def test_xsd_violation_points_at_the_attribute():
    text = SMALL_SPEC.replace('<feature name="score" type="int">', '<feature name="score" type="integer">')
    (err,) = errors_of(text)
    assert err.startswith(f"s.xml:{pos(text, 'type=')}: ")
    assert "'integer'" in err and "type" in err


def test_unknown_element_and_missing_metric_are_xsd_errors():
    text = SMALL_SPEC.replace('<metric name="range" min="0" max="100"/>', "<metrik/>")
    errs = errors_of(text)
    assert errs[0].startswith(f"s.xml:{pos(text, '<metrik/>')}: ") and "metrik" in errs[0]


def test_unknown_metric_points_at_its_name():
    text = SMALL_SPEC.replace('<metric name="range" min="0" max="100"/>', '<metric name="cosine"/>')
    (err,) = errors_of(text)
    assert err.startswith(f"s.xml:{pos(text, 'name=', 2)}: ")
    assert "unknown metric 'cosine'" in err and "known:" in err


def test_metric_that_does_not_fit_the_type():
    text = SMALL_SPEC.replace('<metric name="pointset" scale="3"/>', '<metric name="edit"/>')
    (err,) = errors_of(text)
    assert err.startswith(f"s.xml:{pos(text, 'name=', 4)}: ") and "does not apply to type 'pointset'" in err


def test_unknown_and_missing_metric_parameters():
    text = SMALL_SPEC.replace('<metric name="pointset" scale="3"/>', '<metric name="pointset" sclae="3"/>')
    errs = errors_of(text)
    assert errs[0].startswith(f"s.xml:{pos(text, 'sclae')}: ") and "no parameter 'sclae'" in errs[0]
    assert errs[1].startswith(f"s.xml:{pos(text, '<metric name=', 1)}: ") and "needs parameter 'scale'" in errs[1]


def test_non_numeric_metric_parameter():
    text = SMALL_SPEC.replace('max="100"', 'max="lots"')
    (err,) = errors_of(text)
    assert err.startswith(f"s.xml:{pos(text, 'max=')}: ") and "max='lots' is not a finite number" in err


def test_metric_parameters_that_cannot_work():
    text = SMALL_SPEC.replace('min="0" max="100"', 'min="100" max="0"')
    (err,) = errors_of(text)
    assert err.startswith(f"s.xml:{pos(text, '<metric name=')}: ") and "max (0) must be greater than min (100)" in err
    text = SMALL_SPEC.replace('scale="3"', 'scale="0"')
    assert "scale must be > 0" in errors_of(text)[0]


MULTI_LINE_METRIC = SMALL_SPEC.replace('      <metric name="range" min="0" max="100"/>\n',
                                       '      <metric name="range"\n'
                                       '              min="0"\n'
                                       '              max="lots"/>\n')


def test_an_attribute_on_a_later_line_of_its_tag_is_reported_there():
    """The metric tag spans lines 5-7; `max` starts line 7 at column 15 (after 14 spaces)."""
    assert MULTI_LINE_METRIC.splitlines()[6] == '              max="lots"/>'
    (err,) = errors_of(MULTI_LINE_METRIC)
    assert err.startswith("s.xml:7:15: ") and "max='lots' is not a finite number" in err
    text = MULTI_LINE_METRIC.replace('max="lots"', 'max="100"').replace('min="0"', 'mni="0"')
    errs = errors_of(text)
    assert errs[0].startswith("s.xml:6:15: ") and "no parameter 'mni'" in errs[0]
    # an XSD error on the second line of a tag: `type` at line 4, column 14
    text = SMALL_SPEC.replace('<feature name="score" type="int">', '<feature name="score"\n             type="integer">')
    (err,) = errors_of(text)
    assert err.startswith("s.xml:4:14: ") and "'integer'" in err


def test_xpath_that_does_not_compile_points_at_extract():
    text = SMALL_SPEC.replace("number(/state/@score)", "number(/state/@score")
    (err,) = errors_of(text)
    assert err.startswith(f"s.xml:{pos(text, '<extract>')}: ") and "does not compile" in err


def test_xpath_with_unknown_function_or_prefix():
    text = SMALL_SPEC.replace("number(/state/@score)", "frobnicate(/state/@score)")
    assert "Unregistered function" in errors_of(text)[0]
    text = SMALL_SPEC.replace("number(/state/@score)", "zz:max(/state/pigs/pig/@x)")
    assert "namespace prefix" in errors_of(text)[0]


def test_exslt_math_is_allowed():
    text = SMALL_SPEC.replace("number(/state/@score)", "math:max(/state/pigs/pig/@x)")
    spec = parse_spec(text)
    assert spec.problem[0].extract == "math:max(/state/pigs/pig/@x)"


def test_vector_and_pointset_shape_rules():
    text = SMALL_SPEC.replace('type="int">', 'type="vector">', 1)
    assert "a vector needs 'of' and 'length'" in errors_of(text)[0]
    text = SMALL_SPEC.replace("<coord>number(@y)</coord>", "")
    assert "needs 2 or 3 <coord>" in errors_of(text)[0]


def test_several_errors_are_all_reported():
    text = (SMALL_SPEC.replace('<metric name="range" min="0" max="100"/>', '<metric name="cosine"/>')
            .replace("number(/touch/launch/@angle)", "number(("))
    errs = errors_of(text)
    assert len(errs) == 2
    assert errs[0].startswith(f"s.xml:{pos(text, 'name=', 2)}: ")
    assert errs[1].startswith(f"s.xml:{pos(text, '<extract>number((')}: ")


def test_sample_packet_extracts_cleanly():
    state = '<state score="12"><pigs><pig x="1" y="2"/></pigs></state>'
    touch = '<touch><launch accepted="true" angle="30.5"/></touch>'
    result = '<shotResult scoreGained="500" pigsKilled="1" won="false"/>'
    assert check_spec(SMALL_SPEC, "s.xml", [state, touch, result]) == []


def test_sample_packet_that_lacks_a_feature():
    state = '<state><pigs><pig x="1" y="2"/></pigs></state>'
    (err,) = check_spec(SMALL_SPEC, "s.xml", [("st.xml", state)])
    assert err.startswith(f"s.xml:{pos(SMALL_SPEC, '<extract>')}: ") and "'score'" in err and "extracts NaN" in err and "st.xml" in err


def test_sample_packet_with_the_wrong_type():
    state = '<state score="12.5"><pigs><pig x="1" y="up"/></pigs></state>'
    errs = check_spec(SMALL_SPEC, "s.xml", state)
    assert errs[0].startswith(f"s.xml:{pos(SMALL_SPEC, '<extract>')}: ") and "12.5, not an int" in errs[0]
    assert errs[1].startswith(f"s.xml:{pos(SMALL_SPEC, '<extract>', 1)}: ") and "'pigs'" in errs[1]
    assert "extracts NaN" in errs[1]


def test_sample_packet_of_no_known_kind():
    (err,) = check_spec(SMALL_SPEC, "s.xml", "<hello/>")
    assert err.startswith("s.xml:1:1: ") and "<hello>" in err and "<state>" in err


def test_bad_sample_packet_is_reported_at_the_packet():
    (err,) = check_spec(SMALL_SPEC, "s.xml", [("p.xml", "<state score='1'>")])
    assert err.startswith("p.xml:1:")


def test_load_spec_names_the_file(tmp_path):
    path = tmp_path / "bad.xml"
    text = SMALL_SPEC.replace('k="2"', 'k="0"')
    path.write_text(text)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert info.value.errors[0].startswith(f"{path}:{pos(text, 'k=')}: ")
