"""The documentation's own checks (docs/_ext/docstring_check.py), tested without building the site.

``make docs`` (run by ``make test``) builds the site with warnings as errors; these tests show that
the checks it relies on can fail: an undocumented public object is a warning, a private, imported
or exempted one is not, and the ``|`` of plain-text mathematics is escaped outside literals.
"""

from __future__ import annotations

import importlib.util
import logging
from pathlib import Path
from types import SimpleNamespace

import pytest

EXT = Path(__file__).resolve().parents[1] / "docs" / "_ext" / "docstring_check.py"


@pytest.fixture(scope="module")
def ext():
    spec = importlib.util.spec_from_file_location("docstring_check", EXT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _app(exempt=None):
    return SimpleNamespace(config=SimpleNamespace(docstring_check_exempt=exempt or {}))


def undocumented(x):
    return x


undocumented.__module__ = "rotdisp.fake"


def _warnings(ext, caplog, name, obj, lines, what="function", exempt=None):
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        ext.check_docstring(_app(exempt), what, name, obj, {}, lines)
    return [r.getMessage() for r in caplog.records]


def test_a_public_function_without_a_docstring_is_a_warning(ext, caplog):
    assert _warnings(ext, caplog, "rotdisp.fake.undocumented", undocumented, []) == [
        "public function rotdisp.fake.undocumented has no docstring"
    ]
    assert _warnings(ext, caplog, "rotdisp.fake.undocumented", undocumented, ["", "  "]) != []
    assert _warnings(ext, caplog, "rotdisp.fake", None, [], what="module") != []


def test_documented_private_imported_and_exempt_objects_pass(ext, caplog):
    assert _warnings(ext, caplog, "rotdisp.fake.undocumented", undocumented, ["Does a thing."]) == []
    assert _warnings(ext, caplog, "rotdisp.fake._private", undocumented, []) == []
    assert _warnings(ext, caplog, "rotdisp.fake.Class._method", undocumented, [], what="method") == []
    assert _warnings(ext, caplog, "rotdisp.other.undocumented", undocumented, []) == []  # imported there
    assert (
        _warnings(
            ext, caplog, "rotdisp.fake.undocumented", undocumented, [], exempt={"rotdisp.fake.undocumented": "why"}
        )
        == []
    )
    assert _warnings(ext, caplog, "rotdisp.fake.LIMIT", 3, [], what="data") == []  # data is not checked


def test_bars_of_plain_text_mathematics_are_escaped_outside_literals(ext):
    lines = [
        "overlap r_i + r_j - |x_j - x_i| > 0, ``a|b`` and :func:`f|g` stay",
        "",
        "the kinetic energy::",
        "",
        "    E = |v|^2 / 2",
        "",
        "after |v|",
    ]
    ext.escape_bars(None, "module", "rotdisp.fake", None, {}, lines)
    assert lines[0] == r"overlap r_i + r_j - \|x_j - x_i\| > 0, ``a|b`` and :func:`f|g` stay"
    assert lines[4] == "    E = |v|^2 / 2"  # in the literal block
    assert lines[6] == r"after \|v\|"
    other = ["|x|"]
    ext.escape_bars(None, "function", "numpy.abs", None, {}, other)
    assert other == ["|x|"]  # only rotdisp's docstrings
