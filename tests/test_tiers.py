"""The test tiers (tests/conftest.py): every entry of the measured slow table names a test that exists,
and the table's tests are the ones marked slow."""

import ast
from pathlib import Path

import conftest

ROOT = Path(__file__).resolve().parents[1]


def test_every_slow_entry_names_an_existing_test_file_or_function():
    for key, seconds in conftest.SLOW.items():
        path, _, name = key.partition("::")
        assert (ROOT / path).is_file(), key
        assert seconds > conftest.SLOW_S, key
        if name:
            tree = ast.parse((ROOT / path).read_text())
            assert name in {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}, key


def test_the_table_marks_every_parameter_of_a_function_and_every_test_of_a_file(monkeypatch):
    class Item:
        def __init__(self, nodeid):
            self.nodeid, self.marks = nodeid, []

        def add_marker(self, mark):
            self.marks.append(mark.name)

    monkeypatch.setattr(conftest, "SLOW", {"tests/a.py::f": 9.0, "tests/b.py": 9.0})
    items = [
        Item(n) for n in ("tests/a.py::f[1-x]", "tests/a.py::f", "tests/a.py::fg", "tests/b.py::h", "tests/c.py::f")
    ]
    conftest.pytest_collection_modifyitems(None, items)
    assert [i.marks for i in items] == [["slow"], ["slow"], [], ["slow"], []]


def test_no_test_file_imports_another():
    """What test files share lives in tests/helpers.py (or tests/synthetic.py), not in a test file."""
    imported = [
        f"{path.name}:{node.lineno} imports {name}"
        for path in sorted((ROOT / "tests").glob("*.py"))
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, (ast.Import, ast.ImportFrom))
        for name in ([a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""])
        if name.split(".")[0].startswith("test_")
    ]
    assert imported == []
