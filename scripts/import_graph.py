"""Print coopid's import graph, layer by layer, and fail on a cycle or an oversized module.

Every ``import`` in ``src/coopid`` counts, including those inside functions and under
``if TYPE_CHECKING:`` (a lazy import still ties two modules together). A module's layer is one
more than the highest layer it imports, so layer 0 imports nothing of coopid and every arrow
points down. Exit status 1 when there is a cycle or a module over ``--max-lines`` lines.

    python scripts/import_graph.py            # the layers; about a second
    python scripts/import_graph.py --edges    # and every module's coopid imports
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "src" / "coopid"


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file under ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _resolve(name: str, level: int, current: str, is_package: bool) -> str:
    if level == 0:
        return name
    base = current.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the coopid modules it imports (``from pkg import sub`` counts as ``pkg.sub``)."""
    files = module_files(root)
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node.module or "", node.level, mod, is_package)
                subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in files]
                targets = subs if len(subs) == len(node.names) else [base, *subs]
            for t in targets:
                while t and t not in files:  # `import a.b.c` of a non-module attribute
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    graph[mod].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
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

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def layers(graph: dict[str, set[str]]) -> dict[str, int]:
    """Layer of every module of an acyclic graph (0: imports nothing of coopid)."""
    memo: dict[str, int] = {}

    def layer(v: str) -> int:
        if v not in memo:
            memo[v] = 1 + max((layer(w) for w in graph[v]), default=-1)
        return memo[v]

    return {v: layer(v) for v in graph}


def long_modules(root: Path = ROOT, max_lines: int = 400) -> dict[str, int]:
    """Modules with more than ``max_lines`` lines, and their length."""
    sizes = {m: len(p.read_text().splitlines()) for m, p in module_files(root).items()}
    return {m: n for m, n in sizes.items() if n > max_lines}


def main(argv: list[str] | None = None) -> int:
    """Print the layers; 1 if there is a cycle or a module over ``--max-lines``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edges", action="store_true", help="list each module's coopid imports")
    parser.add_argument("--max-lines", type=int, default=400)
    args = parser.parse_args(argv)
    graph = import_graph()
    found = cycles(graph)
    big = long_modules(max_lines=args.max_lines)
    if not found:
        by_layer: dict[int, list[str]] = {}
        for mod, k in layers(graph).items():
            by_layer.setdefault(k, []).append(mod)
        for k in sorted(by_layer):
            print(f"layer {k}: " + ", ".join(sorted(by_layer[k])))
            if args.edges:
                for mod in sorted(by_layer[k]):
                    print(f"    {mod} -> {', '.join(sorted(graph[mod])) or '-'}")
    for comp in found:
        print("cycle: " + " <-> ".join(comp))
    for mod, n in sorted(big.items()):
        print(f"too long: {mod} ({n} lines > {args.max_lines})")
    print(f"{len(graph)} modules, {sum(map(len, graph.values()))} imports, {len(found)} cycles, "
          f"{len(big)} modules over {args.max_lines} lines")
    return 1 if found or big else 0


if __name__ == "__main__":
    sys.exit(main())
