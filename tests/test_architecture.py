"""The house rules of DESIGN.md, checked on the source and on real imports: who may import whom,
where zenoh is, no import cycle, and what each process loads."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "tankguard"

_LIBRARIES = frozenset(
    {
        "protocol",
        "sim_robot",
        "control",
        "recording",
        "backends",
        "services",
        "analysis",
        "workflows",
    }
)
# package -> the tankguard packages it may import (DESIGN.md, "Who may import whom").
ALLOWED: dict[str, frozenset[str]] = {
    "protocol": frozenset(),
    "sim_robot": frozenset({"protocol"}),
    "control": frozenset({"protocol"}),
    "recording": frozenset({"protocol"}),
    "backends": frozenset({"protocol", "sim_robot"}),
    # sim_robot: the robot-server hosts the emulated robot and takes its configuration.
    "services": frozenset({"protocol", "recording", "backends", "control", "sim_robot"}),
    "analysis": frozenset({"protocol", "recording", "control"}),
    "workflows": _LIBRARIES - {"workflows"},
    # cli is the edge and reaches everything, bench everything but cli; nothing imports either.
    "cli": _LIBRARIES | {"bench"},
    "bench": _LIBRARIES,
}
ZENOH_ALLOWED = ("protocol/transport.py", "services/", "bench/")
# What a process must never load, by the module it starts from (cryptography: only `tankguard
# certs` makes certificates; a service only names their files).
PROCESS_NEVER_LOADS = {
    "tankguard.services.recorder": {"mujoco", "pinocchio", "casadi", "matplotlib", "cryptography"},
    "tankguard.services.replay": {"mujoco", "pinocchio", "casadi", "matplotlib", "cryptography"},
    "tankguard.services.controller": {"mujoco", "casadi", "matplotlib", "cryptography"},
    "tankguard.services.robot_server": {"pinocchio", "casadi", "matplotlib", "cryptography"},
    # The batch mode runs without transport.
    "tankguard.workflows.batch": {"zenoh"},
}


# Packages with heavy modules: their __init__ imports nothing, so a light module of theirs (its
# errors, say) does not load MuJoCo or pinocchio.
EMPTY_INITS = ("control", "sim_robot")


def test_every_package_has_a_row() -> None:
    packages = {p.name for p in SRC.iterdir() if (p / "__init__.py").exists()}
    assert packages == set(ALLOWED)


@pytest.mark.parametrize("package", EMPTY_INITS)
def test_a_heavy_packages_init_imports_nothing(package: str) -> None:
    tree = ast.parse((SRC / package / "__init__.py").read_text(encoding="utf-8"))
    assert not [node for node in tree.body if isinstance(node, ast.Import | ast.ImportFrom)]


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_imports(path: Path) -> Iterator[tuple[str, list[str]]]:
    """(module, names) of every import that runs (anywhere, functions included), not those
    under `if TYPE_CHECKING:`."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped.update(id(child) for stmt in node.body for child in ast.walk(stmt))
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, []
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, [alias.name for alias in node.names]


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _graph() -> dict[str, set[str]]:
    """Our module -> our modules it imports (a `from pkg import module` names the module)."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges: set[str] = set()
        for module, names in _runtime_imports(path):
            if not module.startswith("tankguard"):
                continue
            targets = [f"{module}.{n}" for n in names if f"{module}.{n}" in modules]
            edges.update(targets or ([module] if module in modules else []))
        edges.discard(name)
        graph[name] = edges
    return graph


def _package(module: str) -> str:
    return module.split(".")[1]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def _package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    packages: dict[str, set[str]] = {}
    for module, targets in graph.items():
        if module.count(".") < 1 or module == "tankguard":
            continue
        edges = packages.setdefault(_package(module), set())
        edges.update(_package(t) for t in targets if t.count(".") >= 1)
        edges.discard(_package(module))
    return packages


def _printed(graph: dict[str, set[str]]) -> str:
    return "\n".join(
        f"{name} -> {', '.join(sorted(edges)) or '-'}" for name, edges in graph.items()
    )


def test_each_package_imports_only_what_the_design_allows() -> None:
    graph = _graph()
    wrong = [
        f"{module} imports {target}"
        for module, targets in graph.items()
        if module != "tankguard"
        for target in sorted(targets)
        if target != "tankguard" and _package(target) != _package(module)
        if _package(target) not in ALLOWED[_package(module)]
    ]
    assert not wrong, (
        "\n".join(wrong) + "\n\nthe packages' imports:\n" + _printed(_package_graph(graph))
    )


def test_no_import_cycle_between_modules_or_packages() -> None:
    graph = _graph()
    packages = _package_graph(graph)
    cycles = _cycles(graph) + _cycles(packages)
    assert not cycles, f"cycles: {cycles}\n\nthe packages' imports:\n{_printed(packages)}"


def test_zenoh_is_imported_only_by_transport_services_and_bench() -> None:
    for name, path in _modules().items():
        relative = path.relative_to(SRC).as_posix()
        if relative.startswith(ZENOH_ALLOWED):
            continue
        zenoh = [m for m, _ in _runtime_imports(path) if m.split(".")[0] == "zenoh"]
        assert not zenoh, name


def test_the_controller_never_reads_the_sims_ground_truth() -> None:
    sources = [*sorted((SRC / "control").rglob("*.py")), SRC / "services" / "controller.py"]
    for path in sources:
        text = path.read_text(encoding="utf-8")
        for marker in ("sim_ground_truth", "sim_prefix", "SimGroundTruth", "sim_robot"):
            assert marker not in text, f"{path} mentions {marker}"


@pytest.mark.parametrize("start", sorted(PROCESS_NEVER_LOADS))
def test_a_process_loads_only_what_it_needs(start: str) -> None:
    script = f"import json, sys\nimport {start}\nprint(json.dumps(sorted(sys.modules)))"
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    )
    loaded = {name.split(".")[0] for name in json.loads(result.stdout)}
    assert not PROCESS_NEVER_LOADS[start] & loaded, f"{start} loads {PROCESS_NEVER_LOADS[start]}"


def _top_level_names(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
    return names


def test_every_module_declares_all_of_names_it_defines() -> None:
    for path in _modules().values():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names = _top_level_names(tree)
        assert "__all__" in names, f"{path} has no __all__"
        declared = next(
            node.value
            for node in tree.body
            if isinstance(node, ast.Assign | ast.AnnAssign)
            and any(
                isinstance(t, ast.Name) and t.id == "__all__"
                for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
            )
        )
        assert isinstance(declared, ast.List), f"{path}: __all__ is not a list literal"
        exported = {e.value for e in declared.elts if isinstance(e, ast.Constant)}
        assert exported <= names, f"{path}: __all__ names {sorted(exported - names)}"
