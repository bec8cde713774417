"""The package's import graph: no module imports itself back through others (at module level or
inside a function, and through a package's ``__init__``), and each stage imports only its own
or the stages before it in the pipeline."""

from __future__ import annotations

import ast
from pathlib import Path

import aas_plan

PACKAGE = Path(aas_plan.__file__).parent

#: The pipeline, stage by stage: a package may import its own stage's or earlier ones'.
#: Shared helpers (errors, files, LIBERO's paths, provenance) come first.
STAGES: tuple[frozenset[str], ...] = tuple(
    frozenset(s.split())
    for s in (
        "errors _files libero_paths provenance workers",
        "bddl",
        "schema",
        "domain",
        "htn",
        "planning",
        "segments",
        "sim",
        "options datasets",
        "cli __main__ <root>",
    )
)


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = ("aas_plan", *path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _runtime_imports(tree: ast.Module) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement except those under ``if TYPE_CHECKING:`` (annotations only)."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module → the package modules it imports (a ``from pkg import sub`` counts as ``pkg.sub``).
    Importing ``a.b.c`` runs ``a.b``'s ``__init__`` too, so it counts as importing ``a.b``, unless
    ``a.b`` encloses the importer (then it is already being imported)."""
    modules = _modules()
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in _runtime_imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, *([node.module] if node.module else [])])
                subs = [f"{base}.{a.name}" for a in node.names]
                targets = [s for s in subs if s in modules]
                if len(targets) < len(subs):
                    targets.append(base)
            for target in targets:
                if target in modules and target != name:
                    graph[name].add(target)
                parts = target.split(".")
                for i in range(2, len(parts)):
                    enclosing = ".".join(parts[:i])
                    if enclosing in modules and enclosing != name and not name.startswith(enclosing + "."):
                        graph[name].add(enclosing)
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle, as the modules along it, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def _stage(module: str) -> int:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "<root>"
    for rank, members in enumerate(STAGES):
        if top in members:
            return rank
    raise AssertionError(f"{module}: its package {top!r} is in no stage of STAGES")


def test_no_import_cycles() -> None:
    cycle = _cycle(import_graph())
    assert cycle is None, "import cycle: " + " → ".join(cycle or ())


def test_the_cycle_check_finds_a_cycle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_stages_import_only_earlier_stages() -> None:
    backwards = sorted(
        f"{a} imports {b}" for a, targets in import_graph().items() for b in targets if _stage(b) > _stage(a)
    )
    assert not backwards, "a stage imports a later one:\n" + "\n".join(backwards)
