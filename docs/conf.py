"""Sphinx configuration of the rotdisp documentation (``make docs``; ``make test`` builds it with -W)."""

import sys
from importlib.metadata import version as _version
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "rotdisp"
author = "The rotdisp developers"
copyright = "2026, The rotdisp developers"
release = version = _version("rotdisp")  # pyproject.toml is the version's one home

extensions = [
    "sphinx.ext.autodoc",
    "sphinxarg.ext",  # the command-line page, from rotdisp.cli.build_parser
    "myst_parser",  # the pages are Markdown
    "docstring_check",  # docs/_ext: docstrings required; napoleon (not on #: comments); re-exports resolved
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
myst_heading_anchors = 3

# the API reference: one page per module of rotdisp, found by walking the package (api_pages below),
# each with all its members, documented or not, so that docstring_check sees an undocumented one
autodoc_default_options = {
    "members": True,
    "undoc-members": True,
    "show-inheritance": True,
    "ignore-module-all": True,
}  # re-exports stay in their defining module
autodoc_member_order = "bysource"
# public objects let off the docstring check for now, each with its reason (the goal: none)
docstring_check_exempt: dict[str, str] = {}
autodoc_typehints = "signature"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True  # "Attributes" sections as fields: the dataclass fields are documented as members too

# every cross-reference must resolve
nitpicky = True
# The build is offline (no intersphinx), so types of Python's standard library and of the
# dependencies that appear in signatures cannot be linked; they are ignored, nothing of rotdisp's.
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(numpy|np|numpy\.typing|xarray|xr|matplotlib|numba|argparse|pathlib|os|collections\.abc"
        r"|typing|dataclasses|enum|io|types|fractions|concurrent\.futures)(\..*)?",
    ),
    (
        r"py:class",
        r"(Path|PathLike|Sequence|Mapping|Iterable|Iterator|Callable|Any|ArrayLike|NDArray"
        r"|Dataset|DataArray|Figure|Axes|Namespace|ArgumentParser|Self)",
    ),
    # Sphinx 9 cuts the annotation ``tuple[str, ...] | None`` of a dataclass's signature at the comma
    # (rotdisp.validation.Spec.choices): a parsing artefact, not a reference
    ("py:class", r"tuple\[str"),
]

html_theme = "alabaster"
html_title = f"rotdisp {release}"
html_static_path = []


def api_pages(app) -> None:
    """Write ``_api/<module>.rst`` (an ``automodule``) for every public module of rotdisp.

    The modules are found by walking the package, so a new one is documented (and its docstrings
    checked) without editing the docs. autosummary's recursion is not used: it takes
    ``rotdisp.cube.gather`` for the function that ``rotdisp.cube`` re-exports under that name.
    """
    import pkgutil

    import rotdisp

    names = ["rotdisp"] + [
        m.name
        for m in pkgutil.walk_packages(rotdisp.__path__, "rotdisp.")
        if not any(part.startswith("_") for part in m.name.split("."))
    ]
    out = Path(app.srcdir) / "_api"
    out.mkdir(exist_ok=True)
    for stale in set(out.glob("*.rst")) - {out / f"{n}.rst" for n in names}:
        stale.unlink()
    for name in names:
        text = f"{name}\n{'=' * len(name)}\n\n.. automodule:: {name}\n"
        page = out / f"{name}.rst"
        if not page.exists() or page.read_text() != text:
            page.write_text(text)


def setup(app):
    """The API pages are written before Sphinx reads the sources."""
    app.connect("builder-inited", api_pages)
