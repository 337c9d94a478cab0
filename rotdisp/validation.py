"""Input checks that fail early with the parameter's name, its value and the allowed range.

Parameter dataclasses declare every field once with :func:`param`: its unit, allowed range
(open or closed ends, integer or float, choices, ``None`` allowed or not) and help text.
:func:`positive`, :func:`non_negative` and :func:`count` are its common kinds. From that one
declaration

- :func:`check_fields` validates every field (called first in ``__post_init__``; the
  cross-field rules stay explicit code in each class),
- :func:`add_options` builds the ``argparse`` options (``--help`` shows unit, range, default),
  :func:`add_command` a subcommand of them with its ``-o/--output``, and :func:`from_args`
  the dataclass back from the parsed options,
- :func:`json_schema` writes the JSON-Schema fragment of a workflow config block,

so the range in ``--help``, the error message and the config schema cannot disagree.
Command-line numbers go through :func:`parse_number` (decimals and fractions such as
``1/12``) and :func:`parse_integer`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import numbers
import re
import sys
from collections.abc import Collection, Iterable, Mapping
from fractions import Fraction
from typing import Any

#: key of the field metadata entry that holds a field's :class:`Spec`
META_KEY = "rotdisp"
#: longest number text accepted (keeps the exact parse cheap)
MAX_NUMBER_TEXT = 200
#: decimal exponents beyond this are out of float range whatever the (<= 200) digits say
MAX_EXPONENT = 1000
#: largest int64 (numba integers, NetCDF integer attributes)
INT64_MAX = 2**63 - 1

_DECIMAL = re.compile(r"([+-]?)(\d+\.?\d*|\.\d+)(?:[eE]([+-]?\d+))?")
_NUMBER_FORMS = "a decimal such as 0.26 or 2.5e-3, or a fraction such as 1/12"


#: longest quoted text a message repeats whole (a path fits; 5000 characters of a bad option do not)
MAX_QUOTED = 200


def shown(value: Any) -> str:
    """``repr(value)`` for a message, an integer of more than 20 digits in e-notation (``1.000e+400``):
    the message stays one short line whatever number was given."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool) and abs(int(value)) >= 10**20:
        digits = str(abs(int(value)))
        return f"{'-' if value < 0 else ''}{digits[0]}.{digits[1:4]}e+{len(digits) - 1}"
    return repr(value)


def clip_quoted(message: str) -> str:
    """``message`` with every quoted text longer than :data:`MAX_QUOTED` characters cut to its first 20
    and its length (argparse repeats a bad choice whole, a selection its value)."""
    long_quoted = re.compile(r"'([^'\n]{" + str(MAX_QUOTED + 1) + r",})'")
    return long_quoted.sub(lambda m: f"'{m[1][:20]}'... ({len(m[1])} characters)", message)


# ---------------------------------------------------------------- numbers from text
def _decimal(text: str) -> Fraction:
    m = _DECIMAL.fullmatch(text)
    if m is None:
        raise ValueError
    sign, digits, exp = m.groups()
    e = int(exp or 0)
    mantissa = Fraction(digits)
    if mantissa and abs(e) > MAX_EXPONENT:  # decided without building a huge integer
        e = MAX_EXPONENT if e > 0 else -MAX_EXPONENT
    q = mantissa * Fraction(10) ** e
    return -q if sign == "-" else q


def parse_fraction(text: str) -> Fraction:
    """The exact value of ``text``: a decimal (``0.26``, ``-2.5e-3``) or a fraction of two
    decimals (``1/12``). ``ValueError`` naming the text otherwise (``inf``, ``nan``, ``1/0``, ...)."""
    s = str(text).strip()
    if len(s) > MAX_NUMBER_TEXT:
        raise ValueError(f"{s[:20]!r}... ({len(s)} characters) is too long for a number")
    num, slash, den = s.partition("/")
    try:
        q = _decimal(num.strip())
        if slash:
            d = _decimal(den.strip())
            if d == 0:
                raise ValueError(f"{text!r} divides by zero")
            q /= d
    except ValueError as err:
        raise ValueError(str(err) if str(err) else f"{text!r} is not a number ({_NUMBER_FORMS})") from None
    return q


def parse_number(text: str) -> float:
    """A finite float from ``text``: a decimal or a fraction such as ``1/12`` (nearest float).

    ``ValueError`` naming the text for anything else, for infinities and NaN, and for values
    outside the float range: too large (``1e400``, ``1e400/3``) or nonzero but below the
    smallest subnormal (``1e-400``)."""
    q = parse_fraction(text)
    try:
        x = float(q)
    except OverflowError:
        x = math.inf
    if math.isinf(x):
        raise ValueError(f"{text!r} is outside the float range (magnitude above {sys.float_info.max:.6g})")
    if x == 0.0 and q != 0:
        raise ValueError(f"{text!r} is too small for a float (it would be 0)")
    return x


def parse_integer(text: str) -> int:
    """An integer from ``text`` (``100000``, ``1e5``, ``-3``); ``ValueError`` naming the text otherwise."""
    q = parse_fraction(text)
    if q.denominator != 1:
        raise ValueError(f"{text!r} is not an integer")
    return int(q)


# ---------------------------------------------------------------- scalar checks
def _fmt(x: float) -> str:
    if isinstance(x, int) and not isinstance(x, bool):
        k = (x + 1).bit_length() - 1
        return f"2^{k} - 1" if k >= 16 and x + 1 == 2**k else str(x)
    return f"{x:g}"


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool, lo_text: str = "", hi_text: str = "") -> str:
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    lo_s = lo_text or ("-inf" if lo == -math.inf else _fmt(lo))
    hi_s = hi_text or ("inf" if hi == math.inf else _fmt(hi))
    return f"{left}{lo_s}, {hi_s}{right}"


def check_range(
    name: str,
    value: float,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``float(value)`` if it is finite and inside the interval, else raise ``ValueError``.

    The interval is ``[lo, hi]``, with either end open when ``lo_open``/``hi_open``.
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    below = x <= lo if lo_open else x < lo
    above = x >= hi if hi_open else x > hi
    if not math.isfinite(x) or below or above:
        interval = _interval(lo, hi, lo_open, hi_open)
        suffix = f" {unit}" if unit else ""
        raise ValueError(f"{name} = {value!r}{suffix} is outside the allowed range {interval}{suffix}")
    return x


def check_int(name: str, value: int, lo: int = 0, hi: int | None = None) -> int:
    """Return ``int(value)`` if it is an integer in ``[lo, hi]``, else raise ``ValueError``."""
    if isinstance(value, bool) or not float(value).is_integer():
        raise ValueError(f"{name} = {shown(value)} must be an integer")
    x = int(value)
    if x < lo or (hi is not None and x > hi):
        upper = "inf)" if hi is None else f"{hi}]"
        raise ValueError(f"{name} = {shown(value)} is outside the allowed range [{lo}, {upper}")
    return x


def check_choice(name: str, value: str, choices: Collection[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError`` listing them."""
    if value not in choices:
        raise ValueError(f"{name} = {value!r} is not one of {sorted(choices)}")
    return value


def check_at_most(name: str, value: float, bound_name: str, bound: float, unit: str) -> None:
    """Raise ``ValueError`` unless ``value`` <= ``bound``, the value of the parameter ``bound_name``
    (the range (0, bound_name] of a field already known positive, e.g. dt_out <= t_end)."""
    if value > bound:
        raise ValueError(
            f"{name} = {value!r} {unit} is out of range: allowed (0, {bound_name}] = (0, {bound:g}] [{unit}]"
        )


# ---------------------------------------------------------------- field metadata
@dataclasses.dataclass(frozen=True)
class Spec:
    """What a parameter may be: its unit, kind (float, int or str), range and help text.

    ``lo``/``hi`` are the ends of the range (``None``: unbounded), open where
    ``lo_open``/``hi_open``; ``choices`` the allowed strings; ``nullable``: ``None`` is
    allowed too (it means ``none_text``). ``lo_text``/``hi_text`` show an end symbolically
    (``1/sqrt(2)``), ``default_text`` the default (``1/12``).
    """

    help: str
    unit: str = "1"
    kind: type = float
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    nullable: bool = False
    none_text: str = ""
    default_text: str = ""
    lo_text: str = ""
    hi_text: str = ""

    def __post_init__(self) -> None:
        if self.kind not in (float, int, str):
            raise TypeError(f"Spec kind must be float, int or str, not {self.kind!r}")

    def range_text(self, unit: bool = True) -> str:
        """The allowed values in words: ``(0, 0.5] [1]``, ``an integer in [1, 2^63 - 1] [1]``,
        ``one of perfect, none``; without the unit if not ``unit``."""
        if self.kind is str:
            text = "one of " + ", ".join(self.choices) if self.choices else "a string"
        else:
            lo = -math.inf if self.lo is None else self.lo
            hi = math.inf if self.hi is None else self.hi
            text = _interval(lo, hi, self.lo_open, self.hi_open, self.lo_text, self.hi_text)
            if self.kind is int:
                text = f"an integer in {text}"
            if self.unit and unit:
                text += f" [{self.unit}]"
        if self.nullable:
            text = f"None ({self.none_text or 'unset'}) or {text}"
        return text

    def _inside(self, x: float) -> bool:
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        return not (self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi))

    def check(self, name: str, value: Any) -> Any:
        """``value`` as a plain float, int or str if allowed, else ``ValueError``: name, value, allowed range."""
        if value is None and self.nullable:
            return None
        bad = f"{name} = {shown(value)} is {{}}: allowed {self.range_text()}"
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ValueError(bad.format("not a choice"))
            return str(value)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(bad.format("not a number"))
        if self.kind is int:
            if not (isinstance(value, numbers.Integral) or (math.isfinite(value) and float(value).is_integer())):
                raise ValueError(bad.format("not an integer"))
            x = int(value)
        else:
            x = float(value)
            if not math.isfinite(x):
                raise ValueError(bad.format("not finite"))
        if not self._inside(x):
            raise ValueError(bad.format("out of range"))
        return x


def param(
    default: Any = dataclasses.MISSING,
    *,
    help: str,
    unit: str = "1",
    kind: type = float,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: Iterable[str] | None = None,
    nullable: bool = False,
    none_text: str = "",
    default_text: str = "",
    lo_text: str = "",
    hi_text: str = "",
) -> Any:
    """A dataclass field with its :class:`Spec` in the metadata (see the module docstring).

    ``param(0.05, unit="m", lo=0, lo_open=True, help="cylinder radius R")`` is a float field
    with default 0.05 m that must be > 0; without ``default`` the field is required.
    """
    spec = Spec(
        help=help,
        unit="" if kind is str else unit,
        kind=kind,
        lo=lo,
        hi=hi,
        lo_open=lo_open,
        hi_open=hi_open,
        choices=None if choices is None else tuple(choices),
        nullable=nullable,
        none_text=none_text,
        default_text=default_text,
        lo_text=lo_text,
        hi_text=hi_text,
    )
    return dataclasses.field(default=default, metadata={META_KEY: spec})


def positive(default: Any = dataclasses.MISSING, help: str = "", unit: str = "1", **spec: Any) -> Any:
    """:func:`param` of a quantity that must be > 0 (``lo=0.0``, open); ``spec``: further :func:`param`
    keywords (``nullable=True, none_text=...`` for an optional one, ``hi``)."""
    return param(default, help=help, unit=unit, lo=0.0, lo_open=True, **spec)


def non_negative(default: Any = dataclasses.MISSING, help: str = "", unit: str = "1", **spec: Any) -> Any:
    """:func:`param` of a quantity that must be >= 0 (``lo=0.0``, closed)."""
    return param(default, help=help, unit=unit, lo=0.0, **spec)


def count(default: Any = dataclasses.MISSING, help: str = "", unit: str = "1", lo: int = 1, **spec: Any) -> Any:
    """:func:`param` of an integer from ``lo`` (default 1) to :data:`INT64_MAX`."""
    return param(default, help=help, unit=unit, kind=int, lo=lo, hi=INT64_MAX, **spec)


def spec_of(field: dataclasses.Field) -> Spec | None:
    """The :class:`Spec` of a dataclass field declared with :func:`param`, else None."""
    return field.metadata.get(META_KEY)


def specs(cls: Any, names: Iterable[str] | None = None) -> dict[str, tuple[dataclasses.Field, Spec]]:
    """Field and spec by name, for the :func:`param` fields of the dataclass ``cls`` (or ``names``)."""
    found = {f.name: (f, spec_of(f)) for f in dataclasses.fields(cls) if spec_of(f) is not None}
    if names is None:
        return found
    missing = [n for n in names if n not in found]
    if missing:
        raise KeyError(f"{cls.__name__} has no declared parameter(s) {missing}")
    return {n: found[n] for n in names}


def check_fields(obj: Any) -> None:
    """Validate every :func:`param` field of the dataclass instance ``obj`` (frozen or not) and store
    it as a plain float, int or str (``numpy.float64`` -> float, ``2000.0`` -> 2000 for an integer)."""
    for name, (_, spec) in specs(type(obj)).items():
        object.__setattr__(obj, name, spec.check(name, getattr(obj, name)))


# ---------------------------------------------------------------- argparse and JSON Schema
def _arg_type(parse, name: str):
    def convert(text: str):
        try:
            return parse(text)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    convert.__name__ = name
    convert.__doc__ = f"argparse ``type``: the {name} that ``text`` writes, or ArgumentTypeError"
    return convert


#: argparse ``type`` of float options (decimals and fractions) and of integer options
NUMBER = _arg_type(parse_number, "number")
INTEGER = _arg_type(parse_integer, "integer")


def _default_text(field: dataclasses.Field, spec: Spec, default: Any) -> str:
    if spec.default_text and default is field.default:
        return spec.default_text
    if default is None:
        return spec.none_text or "None"
    return _fmt(default) if isinstance(default, (int, float)) else str(default)


def add_options(
    parser: argparse.ArgumentParser,
    cls: Any,
    names: Iterable[str] | None = None,
    defaults: Mapping[str, Any] | None = None,
) -> list[str]:
    """Add one ``--option`` per :func:`param` field of ``cls`` (or ``names``, in that order) to ``parser``.

    The option is the field name with ``-`` for ``_`` (dest: the field name); its help is the
    field's help, unit, allowed range and default. ``defaults`` overrides the fields' defaults
    (a field without a default and not in ``defaults`` becomes a required option). Values are
    parsed by :func:`parse_number` / :func:`parse_integer` and validated when ``cls`` is built.
    Returns the field names added.
    """
    defaults = dict(defaults or {})
    added = []
    for name, (field, spec) in specs(cls, names).items():
        default = defaults.get(name, field.default)
        kw: dict[str, Any] = {"dest": name}
        if spec.kind is str:
            kw["choices"] = spec.choices
            allowed = ""
        else:
            kw["type"] = NUMBER if spec.kind is float else INTEGER
            kw["metavar"] = "N" if spec.kind is int else "X"
            allowed = "; allowed " + dataclasses.replace(spec, nullable=False).range_text(unit=False)
        unit = f" [{spec.unit}]" if spec.unit else ""
        text = f"{spec.help}{unit}{allowed}"
        if default is dataclasses.MISSING:
            kw["required"] = True
            text += " (required)"
        else:
            kw["default"] = default
            text += f"; default {_default_text(field, spec, default)}"
        parser.add_argument("--" + name.replace("_", "-"), help=text.replace("%", "%%"), **kw)
        added.append(name)
    return added


def add_command(
    sub,
    name: str,
    cls: Any,
    *,
    help: str,
    description: str,
    output: str,
    defaults: Mapping[str, Any] | None = None,
    output_required: bool = True,
) -> argparse.ArgumentParser:
    """Subcommand ``name`` of the ``sub`` parsers: the :func:`add_options` of ``cls`` (with
    ``defaults``), then ``-o/--output`` (required unless ``output_required`` is False: default
    None) whose help is ``output``; returns its parser."""
    parser = sub.add_parser(name, help=help, description=description)
    add_options(parser, cls, defaults=defaults)
    if output_required:
        parser.add_argument("-o", "--output", required=True, help=output)
    else:
        parser.add_argument("-o", "--output", default=None, help=output)
    return parser


def from_args(cls: Any, args: argparse.Namespace) -> Any:
    """``cls`` built (and so validated) from parsed options: one per field, as :func:`add_options` adds them."""
    return cls(**{f.name: getattr(args, f.name) for f in dataclasses.fields(cls)})


def json_schema(cls: Any, fields: Iterable[str] | Mapping[str, str] | None = None) -> dict[str, Any]:
    """JSON-Schema fragment of the :func:`param` fields of ``cls``: ``{"type": "object", "properties": {...}}``.

    ``fields``: the field names to include (default all), or a mapping from the config key to
    the field name (``{"base_seed": "seed"}``). Each property has its type (``number``,
    ``integer``, ``string`` with ``enum``; ``null`` added where None is allowed), its range as
    ``minimum``/``exclusiveMinimum``/``maximum``/``exclusiveMaximum``, a ``description`` with
    the unit and the ``default``. Cross-field rules (gamma > beta, dt <= t_col / 30, ...) are
    not expressible here; the dataclass checks them.
    """
    if fields is None:
        keys = {n: n for n in specs(cls)}
    elif isinstance(fields, Mapping):
        keys = dict(fields)
    else:
        keys = {n: n for n in fields}
    table = specs(cls, list(keys.values()))
    props: dict[str, Any] = {}
    for key, name in keys.items():
        field, spec = table[name]
        kind = {float: "number", int: "integer", str: "string"}[spec.kind]
        prop: dict[str, Any] = {"type": [kind, "null"] if spec.nullable else kind}
        if spec.choices:
            prop["enum"] = list(spec.choices) + ([None] if spec.nullable else [])
        if spec.lo is not None:
            prop["exclusiveMinimum" if spec.lo_open else "minimum"] = spec.lo
        if spec.hi is not None:
            prop["exclusiveMaximum" if spec.hi_open else "maximum"] = spec.hi
        unit = f" [{spec.unit}]" if spec.unit else ""
        none = f"; null: {spec.none_text}" if spec.nullable and spec.none_text else ""
        prop["description"] = f"{spec.help}{unit}{none}"
        if field.default is not dataclasses.MISSING:
            prop["default"] = field.default
        props[key] = prop
    return {"type": "object", "properties": props}
