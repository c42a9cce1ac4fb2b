"""The package reads as the pipeline: no import cycles, no private names across modules.

A static check over the source (``ast``), so it also sees imports made inside
functions: a lazy import is still a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROM = Path(__file__).resolve().parents[1] / "rom"
#: one module, one job: past this a module is doing several (the guide's "about 400")
MAX_LINES = 400


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROM.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in ROM.rglob("*.py")}


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node except those under ``if TYPE_CHECKING:`` (annotations only, never run)."""
    out: list[ast.AST] = []
    todo = [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        for child in ast.iter_child_nodes(node):
            if (isinstance(child, ast.If) and isinstance(child.test, ast.Name)
                    and child.test.id == "TYPE_CHECKING"):
                todo.extend(child.orelse)
                continue
            todo.append(child)
    return out


def _imports(path: Path) -> list[tuple[str, list[str], int]]:
    """(module imported, names taken from it, line) for every rom import in ``path``
    that runs (imports for type annotations only are left out)."""
    out = []
    for node in _runtime_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rom"):
            names = [a.name for a in node.names]
            subs = [f"{node.module}.{n}" for n in names if f"{node.module}.{n}" in MODULES]
            for sub in subs:
                out.append((sub, [], node.lineno))
            rest = [n for n in names if f"{node.module}.{n}" not in MODULES]
            if rest or not subs:
                out.append((node.module, rest, node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names if a.name.startswith("rom")]
    return out


def test_every_rom_import_names_a_module_that_exists() -> None:
    missing = [f"{p.relative_to(ROM.parent)}:{line} imports {mod}"
               for name, p in MODULES.items() for mod, _, line in _imports(p)
               if mod not in MODULES]
    assert not missing, "\n".join(missing)


def test_no_module_imports_another_modules_private_names() -> None:
    bad = []
    for name, path in MODULES.items():
        for mod, names, line in _imports(path):
            if mod == name:
                continue
            bad += [f"{path.relative_to(ROM.parent)}:{line} takes {mod}.{n}" for n in names
                    if n.startswith("_") and not n.startswith("__")]
    assert not bad, "\n".join(bad)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, set()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    return cycles


def test_no_import_cycles() -> None:
    graph = {name: {mod for mod, _, _ in _imports(p) if mod in MODULES and mod != name}
             for name, p in MODULES.items()}
    # a package's __init__ re-exporting its submodules is not a cycle with them
    for name in graph:
        graph[name] = {m for m in graph[name] if not name.startswith(m + ".")}
    assert not _cycles(graph)


#: modules every stage may use: not stages of the pipeline themselves
SHARED = {"rom", "rom.atomic", "rom.errors", "rom.resources", "rom.jit"}


def test_no_import_cycles_between_stages() -> None:
    """The stages (``rom.X`` subpackages and top-level modules) form a pipeline: no
    stage imports one that imports it back, so the folder tree reads in one order."""
    edges: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        stage = ".".join(name.split(".")[:2])
        for mod, _, _ in _imports(path):
            other = ".".join(mod.split(".")[:2])
            if other != stage and other not in SHARED and stage not in SHARED:
                edges.setdefault(stage, set()).add(other)
    assert not _cycles(edges)


def test_no_module_does_several_jobs_by_size() -> None:
    big = {name: n for name, p in MODULES.items()
           if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not big, big


HEAVY = ("CoolProp", "numba", "h5py", "foamlib", "matplotlib", "scipy", "meshio", "fluids")


def test_start_up_imports_nothing_heavy() -> None:
    """``import rom``, the CLI and the API load none of the heavy packages: they are
    imported where used, so ``flapper --help`` and ``flapper scenes`` start at once."""
    import subprocess
    import sys

    code = ("import sys, rom, rom.cli, rom.api, rom.scene; rom.load_scene('discharge-60bar'); "
            "rom.cli.build_parser(); "
            f"print([m for m in {HEAVY!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out
