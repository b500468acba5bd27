"""The package's import structure: every module imports, no cycle, run-time code stays light.

The import graph is read statically (``ast``) from every import of each module, deferred ones
inside functions included (only those under ``if TYPE_CHECKING:`` are left out): a cycle through a
deferred import still ties two modules into one, so none is allowed. The layering rules of
DESIGN.md section 1 are checked on the same graph.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import rldwa

PKG = Path(rldwa.__file__).resolve().parent
OPTIONAL = {"rldwa.ros2.node": "rclpy"}  # imported lazily by the node; not installed in CI


def _modules() -> list[str]:
    names = ["rldwa"]
    for info in pkgutil.walk_packages([str(PKG)], prefix="rldwa."):
        if info.name != "rldwa.__main__":  # running it is running the command
            names.append(info.name)
    return sorted(names)


def _path(module: str) -> Path:
    rel = Path(*module.split(".")[1:])
    pkg = PKG / rel / "__init__.py"
    return pkg if pkg.exists() else (PKG / rel).with_suffix(".py")


def _is_module(name: str) -> bool:
    return name == "rldwa" or (name.startswith("rldwa.") and _path(name).exists())


def _import_nodes(node: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement under ``node`` except those in ``if TYPE_CHECKING:`` blocks."""
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return [node]
    found: list[ast.Import | ast.ImportFrom] = []
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
            for other in child.orelse:
                found += _import_nodes(other)
            continue
        found += _import_nodes(child)
    return found


def _imports(module: str) -> set[str]:
    """The rldwa modules that ``module`` imports, anywhere in it."""
    path = _path(module)
    parts = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    out: set[str] = set()
    for node in _import_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("rldwa"))
            continue
        base = node.module or ""
        if node.level:
            up = parts[: len(parts) - node.level + 1]
            base = ".".join([*up, base] if base else up)
        if not base.startswith("rldwa"):
            continue
        for a in node.names:
            sub = f"{base}.{a.name}"
            out.add(sub if _is_module(sub) else base)
    return out - {module}


MODULES = _modules()


@pytest.mark.parametrize("module", MODULES)
def test_every_module_imports(module: str) -> None:
    try:
        importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if OPTIONAL.get(module) == (exc.name or "").split(".")[0]:
            pytest.skip(f"{module} needs {exc.name}")
        raise


def test_no_import_cycle() -> None:
    graph = {m: _imports(m) for m in MODULES}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                cycle = [*stack[stack.index(n):], n]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if n in graph and n not in state:
                dfs(n)
        stack.pop()
        state[m] = 2

    for m in MODULES:
        if m not in state:
            dfs(m)


RUNTIME = ("rldwa.control", "rldwa.planning", "rldwa.perception")
FORBIDDEN = ("rldwa.sim", "rldwa.rl", "rldwa.eval", "rldwa.ros2", "rldwa.bench", "rldwa.cli")


@pytest.mark.parametrize("module", [m for m in MODULES if m.startswith(RUNTIME)])
def test_runtime_code_imports_no_training_evaluation_or_simulator(module: str) -> None:
    bad = sorted(n for n in _imports(module)
                 if n.startswith(FORBIDDEN))
    assert not bad, f"{module} imports {bad}"


def test_follower_and_registry_import_no_gymnasium_torch_or_matplotlib() -> None:
    code = (
        "import sys; import rldwa.control.follower, rldwa.control.controllers; "
        "print(sorted(m for m in ('gymnasium', 'torch', 'matplotlib', 'stable_baselines3') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
