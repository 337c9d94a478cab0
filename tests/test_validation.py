"""Parameter metadata (rotdisp.validation): the number parser, field checks, argparse options and the
JSON Schema all come from one declaration and agree with one another."""

import argparse
import dataclasses
import math
import sys

import jsonschema
import numpy as np
import pytest

from rotdisp.dem.analysis import AnalysisParams
from rotdisp.dem.params import DEMParams
from rotdisp.montecarlo.params import MonteCarloParams
from rotdisp.validation import (
    INT64_MAX,
    add_options,
    check_at_most,
    check_fields,
    json_schema,
    param,
    parse_integer,
    parse_number,
    specs,
)


@pytest.mark.parametrize(
    "text, value",
    [
        ("1/12", 1 / 12),
        ("0.26", 0.26),
        (" 2.5e-3 ", 2.5e-3),
        ("-3", -3.0),
        (".5", 0.5),
        ("5.", 5.0),
        ("1e5", 1e5),
        ("0e99999", 0.0),
        ("1e400/1e399", 10.0),
        ("-1/3", -1 / 3),
        ("2.5/0.5", 5.0),
        ("1.7976931348623157e308", sys.float_info.max),
        ("5e-324", 5e-324),
    ],
)
def test_parse_number_accepts_decimals_and_fractions(text, value):
    assert parse_number(text) == value  # nearest float, exactly (1/12 as the float division gives it)


@pytest.mark.parametrize(
    "text, words",
    [
        ("1e400", "outside the float range"),
        ("-1e400", "outside the float range"),
        ("1e999999999", "float range"),
        ("1" + "0" * 190 + "/1e-200", "float range"),
        ("1e-400", "too small"),
        ("inf", "not a number"),
        ("nan", "not a number"),
        ("-Infinity", "not a number"),
        ("1/0", "divides by zero"),
        ("abc", "not a number"),
        ("", "not a number"),
        ("1_000", "not a number"),
        ("1/3/4", "not a number"),
        ("0x10", "not a number"),
        ("1" * 300, "too long"),
    ],
)
def test_parse_number_refuses_naming_the_text(text, words):
    with pytest.raises(ValueError) as err:
        parse_number(text)
    assert words in str(err.value) and (repr(text)[:10] in str(err.value) or len(text) > 200)


def test_parse_integer():
    assert parse_integer("100000") == parse_integer("1e5") == 100000
    assert parse_integer(str(INT64_MAX)) == INT64_MAX  # exact, no float in between
    for bad in ("2.5", "1/3", "x"):
        with pytest.raises(ValueError, match=repr(bad)):
            parse_integer(bad)


@dataclasses.dataclass(frozen=True)
class Toy:
    """Every kind of declaration once."""

    x: float = param(help="a length", unit="m", lo=0.0, lo_open=True, hi=2.0)
    k: int = param(3, help="a count", kind=int, lo=1, hi=10, hi_open=True)
    mode: str = param("a", help="a mode", kind=str, choices=("a", "b"))
    w: float | None = param(None, help="a width", unit="m", lo=0.0, nullable=True, none_text="from x")
    phase: float = param(0.0, help="an angle", unit="rad", default_text="zero")

    def __post_init__(self):
        check_fields(self)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(x=0.0), "x = 0.0 is out of range: allowed (0, 2] [m]"),
        (dict(x=2.0000001), "x = 2.0000001 is out of range: allowed (0, 2] [m]"),
        (dict(x=math.nan), "x = nan is not finite: allowed (0, 2] [m]"),
        (dict(x=math.inf), "x = inf is not finite"),
        (dict(x="1"), "x = '1' is not a number"),
        (dict(x=True), "x = True is not a number"),
        (dict(k=10), "k = 10 is out of range: allowed an integer in [1, 10) [1]"),
        (dict(k=2.5), "k = 2.5 is not an integer"),
        (dict(mode="c"), "mode = 'c' is not a choice: allowed one of a, b"),
        (dict(w=-1.0), "w = -1.0 is out of range: allowed None (from x) or [0, inf) [m]"),
    ],
)
def test_fields_are_checked_from_their_declaration(kwargs, message):
    with pytest.raises(ValueError) as err:
        Toy(**{"x": 1.0, **kwargs})
    assert str(err.value).startswith(message), str(err.value)


def test_values_are_stored_as_plain_python_numbers():
    t = Toy(x=np.float32(0.5), k=np.int64(4), w=None)
    assert type(t.x) is float and t.x == 0.5 and type(t.k) is int and t.k == 4
    assert Toy(x=2, k=7.0).k == 7 and type(Toy(x=2).x) is float  # the closed end is allowed, 7.0 is 7


def test_options_are_generated_with_unit_range_and_default():
    parser = argparse.ArgumentParser()
    assert add_options(parser, Toy, defaults={"phase": 0.5}) == ["x", "k", "mode", "w", "phase"]
    args = parser.parse_args(["--x", "1/4", "--k", "1e0", "--mode", "b"])
    assert (args.x, args.k, args.mode, args.w, args.phase) == (0.25, 1, "b", None, 0.5)
    text = " ".join(parser.format_help().split())
    assert "--x X a length [m]; allowed (0, 2] (required)" in text
    assert "--k N a count [1]; allowed an integer in [1, 10); default 3" in text
    assert "--w X a width [m]; allowed [0, inf); default from x" in text
    assert "--phase X an angle [rad]; allowed (-inf, inf); default 0.5" in text  # default_text only for the field's own
    with pytest.raises(SystemExit):
        parser.parse_args(["--x", "1e400"])


def test_json_schema_fragment():
    schema = json_schema(Toy)
    assert schema["type"] == "object"
    assert schema["properties"]["x"] == {
        "type": "number",
        "exclusiveMinimum": 0.0,
        "maximum": 2.0,
        "description": "a length [m]",
    }
    assert schema["properties"]["k"] == {
        "type": "integer",
        "minimum": 1,
        "exclusiveMaximum": 10,
        "description": "a count [1]",
        "default": 3,
    }
    assert schema["properties"]["mode"]["enum"] == ["a", "b"]
    assert schema["properties"]["w"]["type"] == ["number", "null"]
    assert list(json_schema(Toy, {"width": "w"})["properties"]) == ["width"]
    with pytest.raises(KeyError, match="nope"):
        json_schema(Toy, ["nope"])


def _probes(spec):
    """Values on and beside every end of a spec's range, and inside it."""
    if spec.choices:
        return list(spec.choices) + ["other"]
    values = [0.5, -1.0, 1e300]
    for end in (spec.lo, spec.hi):
        if end is not None:
            step = 1 if spec.kind is int else max(abs(end), 1.0) * 1e-9
            values += [end, end - step, end + step]
    return [int(v) if spec.kind is int and float(v).is_integer() else v for v in values]


@pytest.mark.parametrize("cls", [MonteCarloParams, DEMParams, AnalysisParams, Toy])
def test_schema_and_checks_agree_on_every_end_of_every_range(cls):
    """For each declared field, a value passes the JSON Schema exactly when the field check passes
    (the workflow's config schema cannot disagree with the models' own checks)."""
    validator = jsonschema.Draft202012Validator(json_schema(cls))
    for name, (_, spec) in specs(cls).items():
        for v in _probes(spec) + ([None] if spec.nullable else []):
            try:
                spec.check(name, v)
                ok = True
            except ValueError:
                ok = False
            assert validator.is_valid({name: v}) == ok, (cls.__name__, name, v)


def test_every_field_of_the_three_parameter_classes_is_declared():
    for cls in (MonteCarloParams, DEMParams, AnalysisParams):
        assert list(specs(cls)) == [f.name for f in dataclasses.fields(cls)], cls
        for name, (_, spec) in specs(cls).items():
            assert spec.help and (spec.unit or spec.kind is str), (cls, name)


def test_a_bound_by_another_parameter_names_both_and_keeps_the_bound_itself():
    check_at_most("dt_out", 1.0, "t_end", 1.0, "s")  # the bound is allowed
    with pytest.raises(ValueError) as err:
        check_at_most("dt_out", 1.5, "t_end", 1.0, "s")
    assert str(err.value) == "dt_out = 1.5 s is out of range: allowed (0, t_end] = (0, 1] [s]"
