"""The package's layering stays true (the layers below, lowest first): no import cycle between its modules,
function-level imports included, and no module importing from a layer above its own."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Lowest first. A module may import from its own layer and the ones below.
LAYERS = [
    ["aliasing", "aliasing.errors", "aliasing.atomic", "aliasing.limits", "aliasing.sources", "aliasing.jit", "aliasing.components"],
    ["aliasing.camera", "aliasing.texture", "aliasing.geometry", "aliasing.footprint", "aliasing.pixel_sets", "aliasing.alignment"],
    ["aliasing.raster"],
    ["aliasing.filters"],
    ["aliasing.reference", "aliasing.frame"],
    ["aliasing.metrics", "aliasing.scene", "aliasing.plan", "aliasing.render", "aliasing.methods", "aliasing.peers", "aliasing.interchange", "aliasing.distortion",
     "aliasing.pixel_footprints", "aliasing.plugins", "aliasing.fingerprint", "aliasing.file_reference"],
    ["aliasing.study"],
    ["aliasing.report"],
    ["aliasing.cli", "aliasing.__main__"],
]


def _modules() -> dict:
    out = {}
    for p in (ROOT / "aliasing").rglob("*.py"):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _node(name: str) -> str:
    """The module an imported dotted name lives in (a package's __init__ for its attributes)."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def _graph() -> dict:
    """Module -> the project modules it imports anywhere in its body (function level included)."""
    edges = {}
    for mod, path in MODULES.items():
        pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                deps.update(_node(a.name) for a in node.names if a.name.split(".")[0] == "aliasing")
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                if base.split(".")[0] != "aliasing":
                    continue
                for a in node.names:
                    full = f"{base}.{a.name}"
                    deps.add(full if full in MODULES else _node(base))
        deps.discard(mod)
        edges[mod] = deps
    return edges


EDGES = _graph()


def _layer(mod: str):
    best = None
    for i, names in enumerate(LAYERS):
        for p in names:
            if (mod == p or mod.startswith(p + ".")) and (best is None or len(p) > len(best[1])):
                best = (i, p)
    return None if best is None else best[0]


def _cycles(edges) -> list:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_function_level_imports():
    assert "aliasing.plan" in EDGES["aliasing.render"]  # imported inside render()
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [["a", "b", "c"]]


def test_no_import_cycle():
    assert _cycles(EDGES) == []


def test_every_module_has_a_layer():
    assert [m for m in MODULES if _layer(m) is None] == [], "a new module: add it to LAYERS"


def test_no_module_imports_from_a_layer_above():
    up = [f"{m} -> {w}" for m, deps in sorted(EDGES.items()) for w in sorted(deps) if _layer(w) > _layer(m)]
    assert up == []
