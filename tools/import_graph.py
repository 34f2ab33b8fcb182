"""The package's import graph, read from the source (every import, those
inside functions too), and the rules it keeps.

    python tools/import_graph.py            the rules' verdict (exit 1 if broken)
    python tools/import_graph.py --dot      the graph of modules, Graphviz
    python tools/import_graph.py --packages the graph of top-level rooms, Graphviz
    python tools/import_graph.py --stats    imports at module level and inside functions

The rules (tests/test_import_graph.py):

- the core (everything but ``ballbot_drake.training`` and ``ballbot_drake.cli``)
  imports neither of them;
- no circle: no module reaches itself through imports.

Nothing of the package is imported or run: the modules are parsed with ``ast``.
"""

import argparse
import ast
import sys
from pathlib import Path

PACKAGE = "ballbot_drake"
OUTER = ("ballbot_drake.training", "ballbot_drake.cli", "ballbot_drake.__main__")
# the core: every other module; it imports none of OUTER


def module_files(root: Path) -> dict[str, Path]:
    """Module name -> file, for every .py under root/PACKAGE."""
    out = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(root: Path) -> list[tuple[str, str, int, bool]]:
    """(importer, imported module, line, inside a function) for each import of
    a package module by a package module.  ``from a import b`` counts as an
    import of ``a.b`` when that is a module, else of ``a``; an import of
    ``a.b.c`` is also one of the package ``a.b`` (its ``__init__`` runs first)."""
    files = module_files(root)
    edges = []
    for name, path in files.items():
        tree = ast.parse(path.read_text(), str(path))
        is_package = path.name == "__init__.py"
        parents = {}
        for node in ast.walk(tree):
            for child in ast.iter_child_nodes(node):
                parents[child] = node

        def in_function(node, parents=parents) -> bool:
            while node in parents:
                node = parents[node]
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                    return True
            return False

        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(name, is_package, node)
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    targets.append(sub if sub in files else base)
            for target in targets:
                # the deepest package module that the name lies in
                while target and target not in files:
                    target = target.rpartition(".")[0]
                # Importing a.b.c runs the packages a and a.b first: the
                # importer depends on their __init__ too (but for its own).
                parts = target.split(".")
                chain = [".".join(parts[:k]) for k in range(2, len(parts))] + [target]
                for module in chain:
                    own = name == module or name.startswith(module + ".")
                    edge = (name, module, node.lineno, in_function(node))
                    if module in files and module.split(".")[0] == PACKAGE and not own \
                            and edge not in edges:
                        edges.append(edge)
    return edges


def _is_outer(module: str) -> bool:
    return any(module == o or module.startswith(o + ".") for o in OUTER)


def cycles(edges) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    graph: dict[str, set[str]] = {}
    for a, b, *_ in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def violations(root: Path) -> list[str]:
    """Every broken rule, one line each."""
    edges = imports(root)
    problems = [f"{a} imports {b} (line {line}): the core imports neither training nor the CLI"
                for a, b, line, _ in edges if not _is_outer(a) and _is_outer(b)]
    problems += [f"a circle: {' <-> '.join(c)}" for c in cycles(edges)]
    return problems


def _room(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else module


def dot(edges, rooms: bool) -> str:
    lines = ["digraph imports {", "  rankdir=LR; node [shape=box, fontsize=10];"]
    seen = set()
    for a, b, *_ in edges:
        if rooms:
            a, b = _room(a), _room(b)
        if a != b and (a, b) not in seen:
            seen.add((a, b))
            lines.append(f'  "{a.removeprefix(PACKAGE + ".")}" -> '
                         f'"{b.removeprefix(PACKAGE + ".")}";')
    lines.append("}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--dot", action="store_true", help="the module graph, Graphviz")
    group.add_argument("--packages", action="store_true", help="the graph of rooms, Graphviz")
    group.add_argument("--stats", action="store_true", help="imports by place")
    args = parser.parse_args(argv)
    edges = imports(args.root)
    if args.dot or args.packages:
        print(dot(edges, rooms=args.packages))
        return 0
    if args.stats:
        inside = sum(1 for *_, f in edges if f)
        print(f"{len(edges)} imports of package modules (one per module named in a "
              f"statement), {inside} inside functions "
              f"({100 * inside / max(len(edges), 1):.0f} %)")
        return 0
    problems = violations(args.root)
    for p in problems:
        print(p)
    print(f"{len(problems)} broken rule(s)" if problems else "the import graph keeps its rules")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
