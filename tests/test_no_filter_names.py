"""Nothing outside aliasing/filters names a particular filter (one place for each concept): studies, the report, the views, the planner and the renderer read filters through
their descriptors, so a filter added or plugged in needs no edit elsewhere."""

import ast
from pathlib import Path

from aliasing.filters import descriptors
from aliasing.filters.descriptor import READS

ROOT = Path(__file__).resolve().parents[1]
#: Built-in names that are also the names of what a filter reads (the "mip" pyramid, the "rip"
#: pyramid, the "sat" table): those strings mean the structure, not the filter.
STRUCTURES = set(READS)
#: A peer says which of our filters each of its modes implements (its ``closest``: the report's
#: agreement table pairs them): that mapping is the peer's own knowledge and lives with it.
PEERS = ("aliasing", "peers")


def _string_constants(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                  if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and n.body
                  and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
            yield node.lineno, node.value


def test_no_module_outside_filters_names_a_filter():
    names = {d.name for d in descriptors().values() if d.module.startswith("aliasing.filters")} - STRUCTURES
    found = []
    for path in sorted((ROOT / "aliasing").rglob("*.py")):
        rel = path.relative_to(ROOT)
        if rel.parts[:2] in (("aliasing", "filters"), PEERS):
            continue
        for line, text in _string_constants(path):
            if text in names:
                found.append(f"{rel}:{line}: {text!r}")
    assert not found, "filter names outside aliasing/filters (read them from the descriptors):\n" + "\n".join(found)
