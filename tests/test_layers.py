"""The layers of the package: a declared order, every import statement checked against it, no cycle.

`LAYERS` lists the layers from the bottom up; a module may import from its own layer and the layers
below it, never above, and counting every import statement wherever it stands (inside a function, under
``if TYPE_CHECKING:``) there is no cycle between modules.  Only `sim/` imports MuJoCo (and `mink`), so
that a user can plan and ground for a real arm without it; and importing the package or a lower layer
loads neither MuJoCo, Gymnasium, Ray nor Fast Downward, and registers no exit hook.  The layer
table in docs/development.md lists the packages in this order
(`test_the_development_page_lists_the_layers_in_their_order`).
"""

from __future__ import annotations

import ast
import functools
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "dmptamp"
DEVELOPMENT = Path(__file__).resolve().parents[1] / "docs" / "development.md"

# bottom up: (layer, its top-level modules and packages of dmptamp)
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", ("errors", "arrays", "io", "config", "thesis", "threads", "children")),
    ("motion", ("motion",)),
    ("world", ("world",)),
    ("task", ("task",)),
    ("control", ("control",)),
    ("grounding", ("grounding",)),
    ("tamp", ("tamp",)),
    ("baselines", ("baselines",)),
    ("sim", ("sim",)),
    ("experiments", ("experiments",)),
    ("api", ("api_checks", "api", "results")),
    ("envs", ("envs",)),
    ("package", ("__init__", "registration")),
    ("cli", ("cli",)),
)
HEAVY = ("mujoco", "mink", "gymnasium", "ray", "fast_downward", "up_fast_downward")


def level_of(part: str) -> int:
    for level, (_, members) in enumerate(LAYERS):
        if part in members:
            return level
    raise KeyError(part)


def module_name(package: Path, path: Path) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(package: Path) -> dict[str, Path]:
    return {module_name(package, p): p for p in sorted(package.rglob("*.py"))}


def imports(package: Path, path: Path, known: dict[str, Path]) -> list[tuple[int, str]]:
    """(line, module) of every import statement in the file, wherever it stands; `from a import b` names
    a.b where b is a module of the package (`known`: `modules(package)`)."""
    name = module_name(package, path)
    here = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for line, module, level, names in import_statements(path.read_text(encoding="utf-8")):
        if level is None:   # import a, b
            found += [(line, alias) for alias in names]
            continue
        base = module or ""
        if level:
            parts = here.split(".")[: len(here.split(".")) - level + 1]
            base = ".".join(parts + ([module] if module else []))
        found += [(line, f"{base}.{a}" if f"{base}.{a}" in known else base) for a in names]
    return found


@functools.cache   # the checks read the same ~150 files again and again (a copy of the package differs in one)
def import_statements(text: str) -> tuple[tuple[int, str | None, int | None, tuple[str, ...]], ...]:
    """(line, module, level, names) of every import statement of a source text, wherever it stands; level None
    for `import a, b` (names a, b), else `from module import names` at that relative level."""
    found = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            found.append((node.lineno, None, None, tuple(alias.name for alias in node.names)))
        elif isinstance(node, ast.ImportFrom):
            found.append((node.lineno, node.module, node.level, tuple(a.name for a in node.names)))
    return tuple(found)


def layer_part(module: str) -> str:
    """The top-level part of dmptamp a module belongs to ("task" for dmptamp.task.sas, "__init__" for dmptamp)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def graph(package: Path) -> dict[str, set[str]]:
    known = modules(package)
    return {name: {m for _, m in imports(package, path, known) if m in known and m != name}
            for name, path in known.items()}


def layer_violations(package: Path) -> list[str]:
    found, known = [], modules(package)
    for name, path in known.items():
        own = level_of(layer_part(name))
        for line, target in imports(package, path, known):
            if target.split(".")[0] == "dmptamp" and level_of(layer_part(target)) > own:
                found.append(f"{path.relative_to(package)}:{line} imports {target}, a layer above "
                             f"{LAYERS[own][0]}")
    return found


def cycles(package: Path) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each a cycle of imports."""
    edges, index, low, stack, on, found = graph(package), {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def mujoco_outside_sim(package: Path) -> list[str]:
    known = modules(package)
    return [f"{path.relative_to(package)}:{line} imports {target}" for name, path in known.items()
            if layer_part(name) != "sim"
            for line, target in imports(package, path, known) if target.split(".")[0] in ("mujoco", "mink")]


def copy_of_package(tmp_path: Path) -> Path:
    package = tmp_path / "dmptamp"
    for p in PACKAGE.rglob("*.py"):
        target = package / p.relative_to(PACKAGE)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(p.read_text(encoding="utf-8"), encoding="utf-8")
    return package


def test_every_module_belongs_to_a_layer():
    parts = {layer_part(name) for name in modules(PACKAGE)}
    declared = {m for _, members in LAYERS for m in members}
    assert parts == declared


def test_every_import_follows_the_layer_order():
    assert layer_violations(PACKAGE) == []


def test_no_module_imports_itself_back_through_others():
    assert cycles(PACKAGE) == []


def test_only_sim_imports_mujoco():
    assert mujoco_outside_sim(PACKAGE) == []


@pytest.mark.parametrize("where, line, check", [
    ("world/grid.py", "    from dmptamp.sim.hand import GRASP_HEIGHT", layer_violations),
    ("task/sas.py", "    from dmptamp.grounding import Grounder", layer_violations),
    ("world/grid.py", "    import mujoco", mujoco_outside_sim),
    ("experiments/sweep.py", "    import mink", mujoco_outside_sim),
    ("world/grid.py", "    from dmptamp.world.task import Task", cycles),
    ("task/strips.py", "    if TYPE_CHECKING:\n        from dmptamp.task.planner import PlanResult", cycles),
])
def test_the_checks_see_an_offending_import(tmp_path, where, line, check):
    """A copy of the package with one import added where it must not be: the check fails on it."""
    package = copy_of_package(tmp_path)
    assert check(package) == []
    bad = package / where
    bad.write_text(bad.read_text(encoding="utf-8") + f"\n\ndef late():\n{line}\n", encoding="utf-8")
    assert check(package) != []


@pytest.mark.parametrize("module", ["dmptamp", "dmptamp.world.grid", "dmptamp.task", "dmptamp.motion.dmp",
                                    "dmptamp.control.phase", "dmptamp.grounding", "dmptamp.tamp",
                                    "dmptamp.world.observation", "dmptamp.task.files"])
def test_importing_a_lower_layer_loads_nothing_heavy_and_registers_no_exit_hook(module):
    code = (f"import atexit, logging, sys; before = atexit._ncallbacks(); import {module}; "   # logging: its own hook
            f"print([m for m in sys.modules if m.split('.')[0] in {HEAVY!r}], atexit._ncallbacks() - before)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[] 0"


def test_the_baselines_load_no_simulator():
    """The IDTMP-style baseline brings its own Z3 and OMPL (and their exit hooks), but no simulator."""
    code = f"import sys, dmptamp.baselines.idtmp; print([m for m in sys.modules if m.split('.')[0] in {HEAVY!r}])"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("code", [
    "import dmptamp, gymnasium; gymnasium.make('dmptamp/Shape-v0')",
    "import gymnasium, dmptamp; gymnasium.make('dmptamp/Shape-v0')",
    "import gymnasium; gymnasium.make('dmptamp:dmptamp/Shape-v0')",
])
def test_gymnasium_finds_the_environments_whichever_is_imported_first(code):
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_the_development_page_lists_the_layers_in_their_order():
    """docs/development.md's layer table names each layer's folders and modules in the first column of its rows."""
    section = DEVELOPMENT.read_text(encoding="utf-8").split("## Layers", 1)[1].split("\n#", 1)[0]
    rows = re.findall(r"^\| ([^|]*`[^|]*)\|", section, flags=re.M)
    listed = [re.findall(r"`([a-z_]+)/?`", row) for row in rows]
    order = [[m for m in members if m != "__init__"] for _, members in LAYERS]
    assert listed == order
