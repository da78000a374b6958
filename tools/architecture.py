"""granfric's architecture, measured: the import graph, its layers, module and function sizes.

Run:  python tools/architecture.py [--json] [--graph]

Every ``import`` of a granfric module is an edge, at module level or inside a
function.  The layers, bottom to top::

    _io  <  model  <  analysis  <  simulation  <  cycles  <  fit  <  scenes  <  scan  <  report  <  cli

A module may import its own subpackage and the layers below it.  The script
prints the edges that break this rule, the import cycles between modules
(strongly connected components of more than one module; an import under
``if TYPE_CHECKING:`` is an annotation that never runs, so it counts for the
layers but not for the cycles), the largest modules
and the longest functions, and exits with status 1 on a violation or a cycle.
``tests/test_architecture.py`` runs it.
"""
from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "granfric"

#: subpackages (and top-level modules), bottom to top
LAYERS = ("_io", "model", "analysis", "simulation", "cycles", "fitting", "scenes", "scan", "report", "cli")
#: modules of the package root that may import anything (the lazy public API and ``python -m``)
ROOT_MODULES = ("granfric", "granfric.__main__")


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _resolve(mod: str, node: ast.ImportFrom, is_pkg: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


#: calls whose string arguments name a module that is imported, and assignments listing such modules
DYNAMIC_CALLS = ("import_module", "_optional")
DYNAMIC_LISTS = ("SUBCOMMAND_MODULES",)


def _dynamic_names(tree: ast.AST) -> set[int]:
    """ids of the string constants that name a dynamically imported module."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            fn = node.func
            name = fn.attr if isinstance(fn, ast.Attribute) else getattr(fn, "id", "")
            if name in DYNAMIC_CALLS:
                out |= {id(a) for a in node.args if isinstance(a, ast.Constant)}
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            tgts = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(x, ast.Name) and x.id in DYNAMIC_LISTS for x in tgts) and node.value is not None:
                out |= {id(c) for c in ast.walk(node.value) if isinstance(c, ast.Constant)}
    return out


def _type_only(tree: ast.AST) -> set[int]:
    """ids of the nodes inside an ``if TYPE_CHECKING:`` block."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def imports(mod: str, path: Path, known: set[str], run_time: bool = False) -> set[str]:
    """granfric modules imported anywhere in ``path`` (dynamic ``importlib`` strings included); ``run_time``:
    leave out the imports under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    dynamic = _dynamic_names(tree)
    skip = _type_only(tree) if run_time else set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(mod, node, is_pkg)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        elif isinstance(node, ast.Constant) and id(node) in dynamic and node.value in known:
            targets = [node.value]
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != mod and t.startswith("granfric"):
                out.add(t)
    return out


def layer(mod: str) -> int | None:
    parts = mod.split(".")
    if len(parts) < 2:
        return None
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else None


def violations(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    bad = []
    for a, targets in graph.items():
        if a in ROOT_MODULES:
            continue
        la = layer(a)
        for b in targets:
            lb = layer(b)
            if b in ROOT_MODULES or la is None or lb is None or lb > la:
                bad.append((a, b))
    return sorted(bad)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def sizes(mods: dict[str, Path]) -> tuple[list[tuple[int, str]], list[tuple[int, str]]]:
    """(lines, module) and (lines, module:function) sorted by size, largest first."""
    mod_sizes, fn_sizes = [], []
    for name, path in mods.items():
        text = path.read_text(encoding="utf-8")
        mod_sizes.append((text.count("\n"), name))
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                fn_sizes.append((node.end_lineno - node.lineno + 1, f"{name}:{node.name}"))
    return sorted(mod_sizes, reverse=True), sorted(fn_sizes, reverse=True)


def measure() -> dict:
    mods = modules()
    known = set(mods)
    graph = {m: imports(m, p, known) for m, p in mods.items()}
    run_time = {m: imports(m, p, known, run_time=True) for m, p in mods.items()}
    mod_sizes, fn_sizes = sizes(mods)
    return {"graph": {m: sorted(t) for m, t in sorted(graph.items())},
            "violations": violations(graph), "cycles": cycles(run_time),
            "largest_modules": mod_sizes[:10], "longest_functions": fn_sizes[:15]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true", help="print everything as one JSON object")
    ap.add_argument("--graph", action="store_true", help="print every module's imports")
    args = ap.parse_args(argv)
    r = measure()
    if args.json:
        print(json.dumps(r, indent=1))
    else:
        if args.graph:
            for m, t in r["graph"].items():
                print(f"{m} -> {', '.join(t) or '(none)'}")
        print(f"{len(r['graph'])} modules, {sum(map(len, r['graph'].values()))} import edges")
        print(f"layer violations: {len(r['violations'])}")
        for a, b in r["violations"]:
            print(f"  {a} imports {b}")
        print(f"import cycles: {len(r['cycles'])}")
        for c in r["cycles"]:
            print("  " + " <-> ".join(c))
        print("largest modules (lines): " + ", ".join(f"{m} {n}" for n, m in r["largest_modules"][:5]))
        print("longest functions (lines): " + ", ".join(f"{m} {n}" for n, m in r["longest_functions"][:8]))
    return 1 if r["violations"] or r["cycles"] else 0


if __name__ == "__main__":
    sys.exit(main())
