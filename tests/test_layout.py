"""The package layout: imports run one way, with no cycle, and no module grows past its budget.

Layers, lowest first (a module may import its own package and any lower layer, never a
higher one): files, resources, gl, api, protocol, geometry, nn, sensing, world, control, harness, dataset, evaluation,
runtime, bench, cli. Detectors sit beside the stack: they import only api, geometry, nn,
other detectors and the dataset's on-disk format (``simbench.dataset.storage``, which their
training reads), and nothing outside ``cli`` imports them except through the registry.
Imports inside functions count: a lazy import is still a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "simbench"
LAYERS = ["files", "resources", "gl", "api", "protocol", "geometry", "nn", "sensing", "world", "control", "harness", "dataset",
          "evaluation", "runtime", "bench", "cli"]
DETECTOR_DEPS = {"api", "geometry", "nn", "detectors", "files"}
DETECTOR_DATA = "simbench.dataset.storage"
MAX_LINES = 400
# Modules allowed past MAX_LINES, each with its reason.
OVERSIZE: dict[str, str] = {}


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, name: str) -> set[str]:
    """Every ``simbench.*`` module ``path`` imports (relative imports resolved)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [module] + [f"{module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        out.update(t for t in targets if t.startswith("simbench."))
    return out


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        # keep only edges to real modules ("from pkg import name" names a module or an attribute)
        graph[name] = {t for t in _imports(path, name) if t in modules and t != name}
    return graph


def _layer(module: str) -> str:
    return module.split(".")[1] if module.count(".") >= 1 else ""


def test_no_upward_import() -> None:
    bad = []
    for module, deps in _graph().items():
        mine = _layer(module)
        if mine in ("", "__main__"):
            continue
        for dep in deps:
            theirs = _layer(dep)
            if theirs == mine:
                continue
            if mine == "detectors":
                if theirs not in DETECTOR_DEPS and dep != DETECTOR_DATA:
                    bad.append(f"{module} -> {dep} (detectors may use api, geometry, nn only)")
            elif theirs == "detectors":
                if mine != "cli":
                    bad.append(f"{module} -> {dep} (only the registry reaches detectors)")
            elif theirs not in LAYERS or mine not in LAYERS:
                bad.append(f"{module} -> {dep} (package not in the layer list)")
            elif LAYERS.index(theirs) > LAYERS.index(mine):
                bad.append(f"{module} -> {dep} (upward: {mine} below {theirs})")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycle() -> None:
    graph = _graph()
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if dep.startswith(node + "."):
                continue  # a package importing its own submodules is not a cycle
            if state.get(dep) == 1:
                return stack[stack.index(dep):] + [dep]
            if dep not in state and (cycle := visit(dep)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_module_sizes() -> None:
    big = {}
    for path in ROOT.rglob("*.py"):
        n = len(path.read_text().splitlines())
        name = _module_name(path)
        if n > MAX_LINES and name not in OVERSIZE:
            big[name] = n
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def test_api_imports_no_heavy_library() -> None:
    """The contract is numpy and the standard library only."""
    heavy = {"mujoco", "torch", "dm_control", "mink", "trimesh", "cv2", "pandas", "scipy"}
    for path in (ROOT / "api").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for n in names:
                assert n.split(".")[0] not in heavy, f"{path.name} imports {n}"


def test_protocol_wire_is_one_copyable_file() -> None:
    """The detector side of the protocol runs where simbench is not installed: numpy and the
    standard library only."""
    import sys

    path = ROOT / "protocol" / "wire.py"
    allowed = set(sys.stdlib_module_names) | {"numpy", "__future__"}
    for node in ast.walk(ast.parse(path.read_text())):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
        for n in names:
            assert n.split(".")[0] in allowed, f"wire.py imports {n}"
