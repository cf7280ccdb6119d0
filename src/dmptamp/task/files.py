"""Reading a user's task (`--task FILE`): a TOML description, or a PDDL problem of the grid domain.

`read_any_task` reads stacking tasks too: a TOML file with ``[[places]]`` or ``[[blocks]]``
(`task.stack_files`) and a problem of the competitions' blocks world (`task.blocksworld`).

TOML (``examples/swap.toml`` is a complete example)::

    [grid]
    rows = 2
    cols = 3
    pitch = [0.10, 0.15]     # optional: cell spacing v_X, v_Y in m (Table 3.2)

    [cube]                   # optional: block size in m (Table 3.2: 0.04 × 0.04)
    L = 0.04
    H = 0.04

    [initial]                # occupied cells: cell = "cube"; every other cell holds air
    cell11 = "cube1"

    [goal]                   # the goal: every cube placed, or some (a partial goal: the rest free)
    cell16 = "cube1"

PDDL: a problem of the domain of Table 3.1 (``dmptamp plan --random --write-pddl`` writes one).
PDDL has no geometry: the grid's rows and columns come from the problem's name (``grid3x3``,
``random-3x3-8cubes-seed0``, as dmptamp names its problems) or from the caller, and the pitch and
block size are Table 3.2's.  A goal that leaves cubes out is partial: the other cubes and cells are free.

Every problem is an `InputError` (exit code 2) naming the file: unknown sections or keys, wrong
types, cells off the grid, a cube on two cells, blocks that do not fit their cells.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from pathlib import Path

from dmptamp.errors import InputError
from dmptamp.io import UNPARSABLE, why_unparsable
from dmptamp.task.blocksworld import is_blocksworld, task_from_blocksworld
from dmptamp.task.grid_domain import domain
from dmptamp.task.pddl import Problem, parse_problem, read_text
from dmptamp.task.rearrangement import check_problem
from dmptamp.task.sexpr import SList, read_sexpr
from dmptamp.task.stack_files import is_stack_file, problem_layout, stack_task_from_toml
from dmptamp.world.grid import AIR, PITCH, cell_name, check_grid_size
from dmptamp.world.stacks import StackTask
from dmptamp.world.task import Task

_SECTIONS = {"grid": {"rows", "cols", "pitch"}, "cube": {"L", "H"}, "initial": None, "goal": None}
_GRID_SIZE = re.compile(r"(\d+)x(\d+)")


def read_task(path: str | Path, *, rows: int | None = None, cols: int | None = None) -> Task:
    """The task in `path`: TOML if it ends in ``.toml``, else PDDL.

    `rows` and `cols` give a PDDL problem's grid when its name does not.
    """
    path = Path(path)
    text = read_text(path)
    if path.suffix.lower() == ".toml":
        try:
            return task_from_toml(text, str(path))
        except InputError as exc:
            message = str(exc)
            raise InputError(message if message.startswith(str(path)) else f"{path}: {message}") from None
    return task_from_pddl(text, str(path), rows=rows, cols=cols)


def read_any_task(path: str | Path, *, rows: int | None = None, cols: int | None = None) -> Task | StackTask:
    """The task in `path`: a grid `Task` as `read_task` reads it, or a `StackTask` (module docstring).

    Args:
        path: the task file: TOML if it ends in ``.toml`` (a grid, or places and blocks), else a PDDL problem of
            the grid domain (Table 3.1) or of the competitions' blocks world.
        rows: with `cols`, the grid of a PDDL problem of the grid domain (None: from the problem's name, e.g.
            ``grid3x3``).
        cols: with `rows`, the grid's columns (None: from the problem's name).

    Returns:
        A grid `Task`, or a `StackTask` for a TOML file with ``[[places]]`` or ``[[blocks]]``, for a problem of
            the blocks world, and for a TOML file with ``problem = "FILE.pddl"`` that lays out such a
            problem's table (`stack_files`).

    Raises:
        InputError: the file cannot be read or parsed, or describes no valid task: unknown sections or keys,
            wrong types, cells off the grid, a cube on two cells, blocks that do not fit their cells (exit
            code 2; the message names the file).
    """
    if not isinstance(path, (str, Path)):
        raise InputError(f"read_task takes the task file's path (str or pathlib.Path), got {path!r:.60}")
    path = Path(path)
    text = read_text(path)
    try:
        if path.suffix.lower() == ".toml":
            data = _toml(text, str(path))
            if "problem" in data:
                return _laid_out(data, path)
            if is_stack_file(data):
                return stack_task_from_toml(data, _task_name(path))
            return _grid_task(data, str(path))
        if is_blocksworld(text, str(path)):
            return task_from_blocksworld(text, str(path))
    except InputError as exc:
        message = str(exc)
        raise InputError(message if message.startswith(str(path)) else f"{path}: {message}") from None
    return task_from_pddl(text, str(path), rows=rows, cols=cols)


def _laid_out(data: dict[str, object], path: Path) -> StackTask:
    """The blocks-world problem a TOML file names, on the file's places (`stack_files.problem_layout`)."""
    problem, places, block = problem_layout(data)
    where = path.parent / problem
    text = read_text(where)
    if not is_blocksworld(text, str(where)):
        raise InputError(f"problem = {problem!r} is no problem of the competitions' blocks world")
    return task_from_blocksworld(text, str(where), places=places, block=block)


def _task_name(path: Path) -> str:
    stem = path.stem.lower()
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in stem) or "stacks"


def _toml(text: str, path: str) -> dict[str, object]:
    try:
        return tomllib.loads(text)
    except UNPARSABLE as exc:
        raise InputError(f"{path} is not valid TOML: {why_unparsable(exc)}") from None


def task_from_toml(text: str, path: str = "<task>") -> Task:
    """A grid task from TOML text (the module docstring's format); `path` names it in messages and gives its name."""
    return _grid_task(_toml(text, path), path)


def _grid_task(data: Mapping[str, object], path: str) -> Task:
    tables: dict[str, dict[str, object]] = {}
    for section, values in data.items():
        if section not in _SECTIONS:
            raise InputError(f"unknown section [{section}]; a task has {', '.join(f'[{s}]' for s in _SECTIONS)}")
        if not isinstance(values, dict):
            raise InputError(f"[{section}] must be a table of keys")
        allowed = _SECTIONS[section]
        if allowed is not None and set(values) - allowed:
            key = sorted(set(values) - allowed)[0]
            raise InputError(f"unknown key '{key}' in [{section}]; known: {', '.join(sorted(allowed))}")
        tables[section] = values
    for section in ("grid", "initial", "goal"):
        if section not in tables:
            raise InputError(f"the task has no [{section}] section")
    grid, cube = tables["grid"], tables.get("cube", {})
    check_grid_size(_count(grid, "rows"), _count(grid, "cols"))   # before a cell table is made
    return Task.on_grid(_count(grid, "rows"), _count(grid, "cols"), initial=_cells(tables["initial"], "initial"),
                        goal=_cells(tables["goal"], "goal"),
                        pitch=_pair(grid.get("pitch", list(PITCH)), "[grid] pitch"),
                        cube=(_length(cube, "L", 0.04), _length(cube, "H", 0.04)), name=Path(path).stem)


def _count(section: Mapping[str, object], key: str) -> int:
    value = section.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"[grid] {key} must be a whole number of at least 1, got {value!r}")
    return value


def _length(section: Mapping[str, object], key: str, default: float) -> float:
    value = section.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 1:
        raise InputError(f"[cube] {key} must be a length in metres between 0 and 1, got {value!r}")
    return float(value)


def _pair(value: object, what: str) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < 10 for v in value)):
        raise InputError(f"{what} must be two positive lengths in metres, [v_X, v_Y], got {value!r}")
    return float(value[0]), float(value[1])


def _cells(section: Mapping[str, object], what: str) -> dict[str, str]:
    cells = {}
    for cell, cube in section.items():
        if not isinstance(cube, str):
            raise InputError(f"[{what}] {cell} must name a cube in quotes (e.g. {cell} = \"cube1\"), got {cube!r}")
        cells[cell] = cube
    return cells


def _declared_domain(text: str, path: str) -> str | None:
    """The name a problem's ``(:domain NAME)`` gives (None: no such section, or not one name)."""
    for section in read_sexpr(text, path):
        if isinstance(section, SList) and len(section) == 2 and section[0] == ":domain":
            return str(section[1])
    return None


def task_from_pddl(text: str, path: str = "<problem>", *, rows: int | None = None, cols: int | None = None) -> Task:
    """A grid-domain problem as a `Task` (see the module docstring for its geometry)."""
    declared = _declared_domain(text, path)
    if declared is not None and declared != domain().name:
        raise InputError(f"{path}: a problem of domain '{declared}'; a task file is a problem of the grid domain "
                         f"('{domain().name}', Table 3.1) or of the competitions' blocks world (`dmptamp plan "
                         "DOMAIN PROBLEM` plans a problem of any domain)")
    problem = parse_problem(text, domain(), path)
    check_problem(domain(), problem)
    cells = sorted((o for o, t in problem.objects.items() if t == "cell"), key=lambda c: (len(c), c))
    rows, cols = _grid_size(problem, len(cells), rows, cols)
    check_grid_size(rows, cols)   # before a cell table is made
    expected = [cell_name(k) for k in range(1, rows * cols + 1)]
    if cells != expected:
        raise InputError(f"{path}: a {rows}×{cols} grid has the cells {expected[0]} … {expected[-1]}, "
                         f"the problem declares {', '.join(cells[:3])}{' …' if len(cells) > 3 else ''}")
    others = sorted(o for o, t in problem.objects.items() if t not in ("cell", "cube") and o != AIR)
    if others:
        raise InputError(f"{path}: '{others[0]}' is a {problem.objects[others[0]]}, not a cube: a grid task's "
                         "cells hold cubes or air (plan it as DOMAIN PROBLEM files for Fast Downward's translator)")
    initial = {cell: content for _, cell, content in (a for a in problem.init if a[0] == "on") if content != AIR}
    goal = {cell: content for _, cell, content in (a for a in problem.goal if a[0] == "on")}   # air: must be empty
    try:
        return Task.on_grid(rows, cols, initial=initial, goal=goal, name=problem.name)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def _grid_size(problem: Problem, n_cells: int, rows: int | None, cols: int | None) -> tuple[int, int]:
    if rows is not None and cols is not None:
        size = (rows, cols)
    else:
        found = _GRID_SIZE.search(problem.name)
        if found is None:
            raise InputError(f"{problem.path}: PDDL has no grid geometry and the problem's name "
                             f"'{problem.name}' has no RxC in it; give --rows and --cols")
        size = (int(found.group(1)), int(found.group(2)))
    if size[0] * size[1] != n_cells:
        raise InputError(f"{problem.path}: a {size[0]}×{size[1]} grid has {size[0] * size[1]} cells, "
                         f"the problem declares {n_cells}")
    return size
