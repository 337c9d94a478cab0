"""Sphinx extension of the rotdisp documentation: docstrings required, re-exports resolved.

- Every public module, class, function, method and property of ``rotdisp`` needs a docstring:
  autodoc documents undocumented members too (``undoc-members``, set in ``conf.py``) and passes
  each docstring to ``autodoc-process-docstring``, where an empty one becomes a warning, so the
  build with ``-W`` fails and names the object. Names with a part starting with ``_`` are private.
  ``docstring_check_exempt`` in ``conf.py`` names objects let off for now, each with its reason.
- napoleon reads the first line of a data, attribute or property docstring as ``type: description``, and
  the project's ``#:`` comments are prose with colons in them (``[degree], distance: ...``), so
  napoleon is applied to everything except data, attributes and properties.
- The docstrings are plain text with ASCII mathematics, where ``|x_j - x_i|`` is a norm, never
  an RST substitution: a ``|`` outside literal blocks and inline literals or roles is escaped.
- A cross-reference to a name that a package re-exports (``rotdisp.montecarlo.simulate``) or that
  a module imports (``open_trajectory`` in :mod:`rotdisp.dem.analysis`) resolves to where the
  object is defined (``rotdisp.montecarlo.model.simulate``), the one place it is documented.
"""

from __future__ import annotations

import importlib
import re

from sphinx.util import logging

logger = logging.getLogger(__name__)

#: the kinds of object that must have a docstring of their own
CHECKED = ("module", "class", "exception", "function", "method", "property")
#: the kinds napoleon does not touch (their first line is prose, not "type: description")
NAPOLEON_SKIPS = ("data", "attribute", "property")


def _defined_in(obj, name: str) -> bool:
    """Whether ``obj``, documented as ``name``, is defined there (not imported from elsewhere)."""
    subject = getattr(obj, "fget", obj)  # a property: its getter
    module = getattr(subject, "__module__", None)
    return module is None or name == module or name.startswith(module + ".")


def check_docstring(app, what: str, name: str, obj, options, lines: list[str]) -> None:
    """Warn when the public object ``name`` of kind ``what``, defined where it is documented, has no docstring."""
    if what not in CHECKED or any(part.startswith("_") for part in name.split(".")):
        return
    if what != "module" and not _defined_in(obj, name):
        return  # an imported name: autodoc skips it, its own module's page checks it
    if name in app.config.docstring_check_exempt:
        return
    if not any(line.strip() for line in lines):
        logger.warning("public %s %s has no docstring", what, name, type="rotdisp", subtype="docstring")


_CODE = re.compile(r"(``.*?``|`[^`]*`)")  # inline literals, roles and interpreted text


def _escape_bars(line: str) -> str:
    """``line`` with every ``|`` outside inline literals and roles escaped."""
    parts = _CODE.split(line)
    return "".join(part if i % 2 else part.replace("|", "\\|") for i, part in enumerate(parts))


def escape_bars(app, what: str, name: str, obj, options, lines: list[str]) -> None:
    """Escape the ``|`` of plain-text mathematics in a rotdisp docstring (not in literal blocks)."""
    if not name.startswith("rotdisp"):
        return
    literal_indent = None  # the indentation of the paragraph that opened a literal block with ::
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not line.strip() or indent > literal_indent:
                continue
            literal_indent = None
        lines[i] = _escape_bars(line)
        if line.rstrip().endswith("::"):
            literal_indent = indent


def _import(dotted: str):
    """The object named by a dotted path, or None."""
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def resolve_reexport(app, env, node, contnode):
    """Resolve a Python reference to a re-exported or imported rotdisp name at its definition."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    candidates = [target]
    if node.get("py:module"):
        candidates.insert(0, f"{node['py:module']}.{target}")
    for dotted in candidates:
        if not dotted.startswith("rotdisp."):
            continue
        obj = _import(dotted)
        subject = getattr(obj, "py_func", obj)  # a numba dispatcher: the Python function
        module, qualname = getattr(subject, "__module__", None), getattr(subject, "__qualname__", None)
        if not (module and qualname) or not module.startswith("rotdisp"):
            continue
        real = f"{module}.{qualname}"
        if real == dotted:
            continue
        domain = env.domains["py"]
        return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], real, node, contnode)
    return None


def setup(app):
    """Register the checks (a Sphinx extension's entry point); loads napoleon, skipping data and attributes."""
    from sphinx.ext.napoleon import _process_docstring

    app.setup_extension("sphinx.ext.napoleon")
    for listener in list(app.events.listeners["autodoc-process-docstring"]):
        if listener.handler is _process_docstring:
            app.disconnect(listener.id)

    def napoleon(app, what, name, obj, options, lines):
        if what not in NAPOLEON_SKIPS:
            _process_docstring(app, what, name, obj, options, lines)

    app.add_config_value("docstring_check_exempt", {}, "env")
    app.connect("autodoc-process-docstring", escape_bars, priority=400)  # before napoleon
    app.connect("autodoc-process-docstring", napoleon)
    app.connect("autodoc-process-docstring", check_docstring, priority=900)  # after napoleon
    app.connect("missing-reference", resolve_reexport)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
