"""The house rules of DESIGN.md, checked on the source: who may import whom, and where zenoh is."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "tankguard"
PACKAGES = ("protocol", "sim_robot", "control", "services", "analysis", "recording", "bench")

# package -> the tankguard packages it must never import
FORBIDDEN = {
    "protocol": {"sim_robot", "control", "services", "analysis", "recording", "bench"},
    "sim_robot": {"control", "services", "analysis", "recording", "bench"},
    "control": {"sim_robot", "services", "analysis", "recording", "bench"},
    "recording": {"sim_robot", "control", "services", "analysis", "bench"},
    "analysis": {"sim_robot", "services", "bench"},
    # services: the CLI is the edge and may reach every package.
}
ZENOH_ALLOWED = ("protocol/transport.py", "services/", "bench/")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def _modules(package: str) -> list[Path]:
    return sorted((SRC / package).rglob("*.py"))


@pytest.mark.parametrize("package", PACKAGES)
def test_each_package_imports_only_what_the_design_allows(package: str) -> None:
    for path in _modules(package):
        for name in _imports(path):
            parts = name.split(".")
            if parts[0] == "tankguard" and len(parts) > 1:
                assert parts[1] not in FORBIDDEN.get(package, set()), f"{path}: imports {name}"


@pytest.mark.parametrize("package", PACKAGES)
def test_zenoh_is_imported_only_by_transport_services_and_bench(package: str) -> None:
    for path in _modules(package):
        relative = path.relative_to(SRC).as_posix()
        if relative.startswith(ZENOH_ALLOWED):
            continue
        assert not any(n.split(".")[0] == "zenoh" for n in _imports(path)), relative


def test_the_controller_never_reads_the_sims_ground_truth() -> None:
    sources = [*_modules("control"), SRC / "services" / "controller.py"]
    for path in sources:
        text = path.read_text(encoding="utf-8")
        for marker in ("sim_ground_truth", "sim_prefix", "SimGroundTruth", "sim_robot"):
            assert marker not in text, f"{path} mentions {marker}"


def test_every_module_declares_all() -> None:
    for package in PACKAGES:
        for path in _modules(package):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            names = {
                t.id
                for node in tree.body
                if isinstance(node, ast.Assign | ast.AnnAssign)
                for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
                if isinstance(t, ast.Name)
            }
            assert "__all__" in names, f"{path} has no __all__"
