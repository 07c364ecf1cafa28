"""The package's shape: no import cycles, narrow signatures, no borrowed private names.

Read from the source alone (nothing is imported): every ``import`` anywhere in a
file counts, also those inside functions.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "ctograph"
MAX_PARAMETERS = 12
#: The simulation core: what it may not import (the views and the layers above it).
CORE = ("config", "constraints", "graph", "targets", "observers", "schedule", "metric", "rng",
        "world", "simulation", "step", "result", "prediction", "bound", "runconfig", "_kernels",
        "controllers")  # fmt: skip
ABOVE_CORE = ("ctograph.viz", "ctograph.cli", "ctograph.experiments", "matplotlib", "typer", "rich")


def _modules():
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(name, path):
    """(imported module, imported names) of every import statement in the file."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            yield mod, tuple(a.name for a in node.names)


def _resolve(mod, names):
    """The package modules an import statement depends on."""
    out = set()
    for candidate in [f"{mod}.{n}" for n in names] + [mod]:
        while candidate and candidate not in MODULES:
            candidate = candidate.rpartition(".")[0]
        if candidate:
            out.add(candidate)
    return out


def _graph():
    edges = {m: set() for m in MODULES}
    for name, path in MODULES.items():
        for mod, names in _imports(name, path):
            for dep in _resolve(mod, names):
                # a package's __init__ re-exporting its own submodules is not a dependency edge
                if dep != name and not MODULES[dep].name == "__init__.py":
                    edges[name].add(dep)
    return edges


def _cycles(edges):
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


def test_no_import_cycles_anywhere_in_the_package():
    assert _cycles(_graph()) == []


def test_the_cycle_check_can_fail():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [["a", "b", "c"]]


def _functions():
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                a = node.args
                n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                n -= bool(a.args) and a.args[0].arg in ("self", "cls")
                yield f"{name}.{node.name}", n


def test_no_function_takes_more_than_twelve_parameters():
    wide = sorted((n, f) for f, n in _functions() if n > MAX_PARAMETERS)
    assert wide == []


def test_no_module_imports_another_modules_private_names():
    borrowed = []
    for name, path in MODULES.items():
        for mod, names in _imports(name, path):
            if not mod.startswith("ctograph") or mod == name:
                continue
            for n in names:
                if n.startswith("_") and not n.startswith("__"):
                    borrowed.append(f"{name}: from {mod} import {n}")
    assert borrowed == []


@pytest.mark.parametrize("core", CORE)
def test_the_core_never_imports_views_the_cli_or_the_experiments(core):
    for name, path in MODULES.items():
        if name != f"ctograph.{core}" and not name.startswith(f"ctograph.{core}."):
            continue
        for mod, _ in _imports(name, path):
            assert not mod.startswith(ABOVE_CORE), f"{name} imports {mod}"
