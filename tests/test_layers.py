"""The direction of the house: the library never imports its front doors, and its modules import no cycle.

The front doors are `vidcolor.cli` (the commands) and `vidcolor.app` (the web page); everything else under
``src/vidcolor`` is the library they stand on. Imports are read from the source (``ast``: module level, inside
functions and under ``TYPE_CHECKING`` alike), so an arrow that only runs when a function is called counts too.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "vidcolor"
FRONT_DOORS = ("vidcolor.cli", "vidcolor.app")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_package(name: str) -> bool:
    return (SRC.joinpath(*name.split(".")) / "__init__.py").is_file()


def is_module(name: str) -> bool:
    return is_package(name) or SRC.joinpath(*name.split(".")).with_suffix(".py").is_file()


def imports_of(path: Path) -> set[str]:
    """The vidcolor modules `path` imports: ``import a.b``, ``from a import b`` (b a module: a.b, else a)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package, up level - 1
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if is_module(f"{base}.{alias.name}") else base)
    return {m for m in found if m == "vidcolor" or m.startswith("vidcolor.")}


def import_graph() -> dict[str, set[str]]:
    return {module_name(p): imports_of(p) - {module_name(p)} for p in sorted(PACKAGE.rglob("*.py"))}


def in_front_door(name: str) -> bool:
    return any(name == door or name.startswith(door + ".") for door in FRONT_DOORS)


def upward_arrows(graph: dict[str, set[str]]) -> list[str]:
    """Library -> a front door, and app -> cli (the page stands beside the commands, not on them)."""
    bad = []
    for name, targets in graph.items():
        for target in sorted(targets):
            upward = not in_front_door(name) and in_front_door(target)
            if upward or (name.startswith("vidcolor.app") and target.startswith("vidcolor.cli")):
                bad.append(f"{name} -> {target}")
    return bad


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one library module (Tarjan), each sorted."""
    nodes = [n for n in graph if not in_front_door(n)]
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph or in_front_door(w):
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for node in nodes:
        if node not in index:
            visit(node)
    return groups


def test_the_import_walk_sees_the_package():
    graph = import_graph()
    assert len(graph) > 80 and "vidcolor.api" in graph and "vidcolor.cli.track" in graph
    assert "vidcolor.config" in graph["vidcolor.api"]  # a function-local import is seen
    assert "vidcolor.app.page" in graph["vidcolor.cli.app"]  # a door may use the one beside it


def test_no_library_module_imports_cli_or_app():
    bad = upward_arrows(import_graph())
    print(f"{len(bad)} upward arrows" + "".join(f"\n  {arrow}" for arrow in bad))
    assert not bad, f"imports from the library into the front doors: {bad}"


def test_library_modules_import_no_cycle():
    found = cycles(import_graph())
    print(f"{len(found)} cycles" + "".join(f"\n  {' <-> '.join(group)}" for group in found))
    assert not found, f"import cycles among library modules: {found}"


def test_load_works_in_a_fresh_interpreter_without_the_cli():
    code = (
        "import sys, vidcolor\n"
        "model = vidcolor.load(device='cpu')\n"
        "doors = sorted(m for m in sys.modules if m.split('.')[:2] in (['vidcolor', 'cli'], ['vidcolor', 'app']))\n"
        "print(type(model).__name__, model.preset, doors)\n"
        "assert not doors, doors\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=str(SRC.parent)
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith("Model cpu_track") and done.stdout.rstrip().endswith("[]")


def definitions(name: str) -> list[str]:
    """Where a function or class `name` is defined in src/vidcolor (module:line)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == name:
                found.append(f"{module_name(path)}:{node.lineno}")
    return found


def constructions(name: str) -> set[str]:
    """The modules of src/vidcolor that call `name(...)` (a class built)."""
    found = set()
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            func = getattr(node, "func", None)
            called = getattr(func, "id", None) or getattr(func, "attr", None)
            if isinstance(node, ast.Call) and called == name:
                found.add(module_name(path))
    return found


def test_one_compose_one_tracker_factory_one_preset_module():
    """One config composition (vidcolor.config), trackers built in one factory (vidcolor.tasks.trackers; the
    segments module builds its own step trackers inside the batch loop), the preset's schema, stored form and
    choice in one module (vidcolor.presets)."""
    assert [d.split(":")[0] for d in definitions("compose")] == ["vidcolor.config"], definitions("compose")
    assert constructions("PointerSegmentTracker") == {"vidcolor.tasks.trackers"}
    assert constructions("PointerKeypointTracker") == {"vidcolor.tasks.trackers"}
    assert constructions("StepTracker") == {"vidcolor.tasks.trackers", "vidcolor.tasks.segments"}
    for name in (
        "check_preset",
        "make_preset",
        "stored_preset",
        "compose_preset",
        "propagator_config",
        "adapt_config",
        "choose",
        "Preset",
        "Chosen",
    ):
        assert [d.split(":")[0] for d in definitions(name)] == ["vidcolor.presets"], (name, definitions(name))
