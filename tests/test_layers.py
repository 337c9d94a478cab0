"""The package's layers, checked from the source (rotdisp.points explains them): no import cycle
between sub-packages, every import goes down (or stays within its own sub-package), and no module
imports another module's private (underscore) names."""

import ast
from pathlib import Path

import pytest

from rotdisp.kernelcache import MODULE_ROLES

ROOT = Path(__file__).resolve().parents[1] / "rotdisp"
#: each unit of the package (a sub-package, or a module at the top) and its layer, lowest first
LAYERS = {
    "paper": 0,
    "validation": 0,
    "io": 0,
    "geometry": 0,
    "kernelcache": 0,
    "points": 0,
    "__init__": 0,
    "montecarlo": 1,
    "dem": 1,
    "sweep": 2,
    "cube": 3,
    "cli": 4,
    "__main__": 4,
}
#: the layer of the models: neither imports the other
MODELS = LAYERS["montecarlo"]


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def unit_of(module: str) -> str:
    """``rotdisp.dem.forces`` -> ``dem``; ``rotdisp.geometry`` -> ``geometry``; ``rotdisp`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def is_module(name: str) -> bool:
    path = ROOT.parent.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imports(path: Path):
    """(line, imported module, imported names) for every import of ``rotdisp`` in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, ()) for a in node.names if a.name.split(".")[0] == "rotdisp"]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "rotdisp":
            names = tuple(a.name for a in node.names)
            # ``from rotdisp.dem import plots`` imports the module rotdisp.dem.plots
            subs = [f"{node.module}.{n}" for n in names if is_module(f"{node.module}.{n}")]
            out.append((node.lineno, node.module, tuple(n for n in names if f"{node.module}.{n}" not in subs)))
            out += [(node.lineno, s, ()) for s in subs]
    return out


def private_attributes(path: Path):
    """(line, module, name) for every private name read as an attribute of an imported ``rotdisp``
    module (``from rotdisp.dem import plots`` ... ``plots._x``; ``import rotdisp.dem.plots as p`` ... ``p._x``)."""
    tree = ast.parse(path.read_text(), str(path))
    bound = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            bound |= {a.asname: a.name for a in node.names if a.asname and a.name.split(".")[0] == "rotdisp"}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "rotdisp":
            subs = {a.asname or a.name: f"{node.module}.{a.name}" for a in node.names}
            bound |= {k: m for k, m in subs.items() if is_module(m)}
    return [
        (node.lineno, bound[node.value.id], node.attr)
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id in bound
        and node.attr.startswith("_")
        and not node.attr.startswith("__")
    ]


SOURCES = sorted(ROOT.rglob("*.py"))
EDGES = [(module_name(f), line, target, names) for f in SOURCES for line, target, names in imports(f)]


def test_every_unit_of_the_package_has_a_layer():
    assert {unit_of(module_name(f)) for f in SOURCES} == set(LAYERS)


def test_no_import_cycle_between_sub_packages():
    graph = {}
    for source, _, target, _ in EDGES:
        a, b = unit_of(source), unit_of(target)
        if a != b:
            graph.setdefault(a, set()).add(b)
    state, cycle = {}, []

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycle.append(path[path.index(nxt) :] + [nxt] if nxt in path else path + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for unit in sorted(graph):
        if unit not in state:
            visit(unit, [unit])
    assert cycle == []


def test_every_import_goes_down_a_layer_and_the_models_do_not_import_each_other():
    up = [
        f"{s}:{line} imports {t}"
        for s, line, t, _ in EDGES
        if unit_of(s) != unit_of(t) and LAYERS[unit_of(t)] > LAYERS[unit_of(s)]
    ]
    sideways = [
        f"{s}:{line} imports {t}"
        for s, line, t, _ in EDGES
        if unit_of(s) != unit_of(t) and LAYERS[unit_of(t)] == LAYERS[unit_of(s)] == MODELS
    ]
    assert up == [] and sideways == []


def test_no_private_name_is_imported_from_another_module():
    private = [
        f"{s}:{line} imports {n} from {t}"
        for s, line, t, names in EDGES
        for n in names
        if n.startswith("_") and not n.startswith("__") and t != s
    ]
    assert private == []


def test_no_private_name_of_another_module_is_read_as_its_attribute():
    private = [
        f"{module_name(f)}:{line} reads {n} of {t}"
        for f in SOURCES
        for line, t, n in private_attributes(f)
        if t != module_name(f)
    ]
    assert private == []


def test_the_checks_find_what_they_look_for(tmp_path):
    """The helpers above see a function-level import, a private name and a sub-module import."""
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from rotdisp.dem.rmsd import _x, y\n    from rotdisp.dem import plots\n")
    assert imports(src) == [(2, "rotdisp.dem.rmsd", ("_x", "y")), (3, "rotdisp.dem", ()), (3, "rotdisp.dem.plots", ())]
    assert unit_of("rotdisp.dem.plots") == "dem" and unit_of("rotdisp") == "__init__"
    src.write_text("import rotdisp.dem.rmsd as r\nfrom rotdisp.dem import plots\nplots._c(r._x, r.y, plots.__doc__)\n")
    assert private_attributes(src) == [(3, "rotdisp.dem.plots", "_c"), (3, "rotdisp.dem.rmsd", "_x")]


@pytest.mark.parametrize("package", sorted(MODULE_ROLES))
def test_every_module_named_in_a_role_exists(package):
    for role, modules in MODULE_ROLES[package].items():
        for m in modules:
            assert (ROOT / package / f"{m}.py").is_file(), (package, role, m)
