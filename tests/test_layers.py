"""The folders are layers: only `sim/` imports MuJoCo, and the planning and grounding layers import
nothing of the simulator, so that a user can plan and ground for a real arm without MuJoCo."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "dmptamp"
SIMULATOR = ("mujoco", "mink", "dmptamp.sim")
# Modules that must not import the simulator at all, not even inside a function.
BELOW_SIM = ("world", "motion", "task", "baselines", "grounding.py", "tamp.py", "config.py", "errors.py", "io.py",
             "thesis.py", "threads.py")


def modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def imported(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import statement in the file, wherever it stands."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
    return found


def mujoco_outside_sim(package: Path) -> list[str]:
    return [f"{p.relative_to(package)}:{line} imports {name}" for p in sorted(package.rglob("*.py"))
            if p.relative_to(package).parts[0] != "sim"
            for line, name in imported(p) if name.split(".")[0] in ("mujoco", "mink")]


def simulator_below_sim(package: Path) -> list[str]:
    return [f"{p.relative_to(package)}:{line} imports {name}" for p in sorted(package.rglob("*.py"))
            if p.relative_to(package).parts[0] in BELOW_SIM
            for line, name in imported(p) if name.startswith(SIMULATOR)]


def test_only_sim_imports_mujoco():
    assert mujoco_outside_sim(PACKAGE) == []


def test_planning_and_grounding_import_nothing_of_the_simulator():
    assert simulator_below_sim(PACKAGE) == []


def test_the_public_api_imports_the_simulator_only_inside_the_calls_that_simulate():
    for name in ("__init__.py", "api.py"):
        tree = ast.parse((PACKAGE / name).read_text(encoding="utf-8"))
        top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
        assert not [n.module for n in top if isinstance(n, ast.ImportFrom) and (n.module or "").startswith(SIMULATOR)]


@pytest.mark.parametrize("where, line", [("world/grid.py", "    import mujoco"),
                                         ("grounding.py", "    from dmptamp.sim.hand import GRASP_HEIGHT"),
                                         ("experiments/faults.py", "    import mink")])
def test_the_checks_see_an_offending_import(tmp_path, where, line):
    """A copy of the package with one import added where it must not be: the checks above fail on it."""
    package = tmp_path / "dmptamp"
    for p in modules():
        target = package / p.relative_to(PACKAGE)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(p.read_text(encoding="utf-8"), encoding="utf-8")
    bad = package / where
    bad.write_text(bad.read_text(encoding="utf-8") + f"\n\ndef late():\n{line}\n", encoding="utf-8")
    assert mujoco_outside_sim(package) + simulator_below_sim(package) != []


@pytest.mark.parametrize("module", ["dmptamp", "dmptamp.grounding", "dmptamp.tamp", "dmptamp.world.hands",
                                    "dmptamp.world.observation", "dmptamp.task.files", "dmptamp.baselines.idtmp"])
def test_importing_a_lower_layer_loads_no_mujoco(module):
    code = f"import sys, {module}; bad = [m for m in sys.modules if m.split('.')[0] in ('mujoco', 'mink')]; print(bad)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
