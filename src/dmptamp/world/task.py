"""A rearrangement task: where the cells are, how big the blocks are, and the initial and goal arrangements.

A `Task` is what a user describes (a TOML file, a PDDL problem of the grid domain, or code) and
what the planner, the grounding and the simulator take: its `layout` fixes the geometry (grid,
pitch v_X × v_Y, block size L̂ × Ĥ; thesis §3, Table 3.2), `initial` is a whole configuration (every
cell → the cube on it, or None).  `goal` is one too where it places every cube (the thesis' tasks), or a
partial goal: the cells it names and what they must hold, every other cell and cube free (`partial`).
"""

from __future__ import annotations

import operator
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.world.grid import (
    AIR,
    PITCH,
    CubeSize,
    GridSpec,
    Layout,
    State,
    check_grid_size,
    check_state,
    cube_cells,
    cube_order,
)

_NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")   # a cube's name must also be a PDDL name


@dataclass(frozen=True)
class Task:
    """A rearrangement of cubes on a grid (see the module docstring); checked on construction."""

    layout: Layout
    initial: State
    goal: State
    name: str = "task"

    def __post_init__(self) -> None:
        grid = self.layout.grid
        for part, state in (("initial", self.initial), ("goal", self.goal)):
            try:
                check_state(grid, state) if part == "initial" or not self.partial else _check_partial(grid, state)
            except InputError as exc:
                raise InputError(f"the {part} arrangement: {exc}") from None
            bad = sorted(c for c in cube_cells(state) if not _NAME.match(c))
            if bad:
                raise InputError(f"cube name '{bad[0]}' in the {part} arrangement: use lower-case letters, "
                                 f"digits, '-' and '_', starting with a letter (e.g. cube1)")
        here, there = set(cube_cells(self.initial)), set(cube_cells(self.goal))
        if here != there and not (self.partial and there <= here):
            extra = sorted((there - here) if self.partial else (here ^ there), key=cube_order)[0]
            where = "initial" if extra in here else "goal"
            raise InputError(f"{extra} is in the {where} arrangement only; both must hold the same cubes")
        if AIR in here:
            raise InputError(f"'{AIR}' is the name of an empty cell, not of a cube")

    @classmethod
    def on_grid(cls, rows: int, cols: int, *, initial: Mapping[str, str], goal: Mapping[str, str],
                pitch: tuple[float, float] = PITCH, cube: tuple[float, float] = (0.04, 0.04),
                name: str = "task") -> Task:
        """A task on a rows × cols grid from the occupied cells (cell → cube) of both arrangements.

        A goal that leaves cubes out is partial (those cubes and the cells it does not name are free).

        Args:
            rows: the grid's rows, at least 1.
            cols: the grid's columns, at least 1.
            initial: the initial arrangement's occupied cells, cell → cube (e.g. ``{"cell11": "cube1"}``); the
                other cells hold air.
            goal: the goal's occupied cells, cell → cube; where it places every cube, the other cells hold air.
            pitch: the cell spacing (v_X, v_Y), in metres (default: Table 3.2's 0.10 × 0.15 m).
            cube: the block size (L̂, Ĥ), in metres (default: Table 3.2's 0.04 × 0.04 m).
            name: the task's name.

        Returns:
            The task, checked.

        Raises:
            InputError: an unknown cell, a cube on two cells, a goal cube not in the initial arrangement (or,
                for a whole goal, the other way round), a bad cube name, a pitch or block size out of range, or
                blocks that do not fit their cells (exit code 2).
        """
        rows, cols = _check_kinds(rows, cols, pitch, cube, (initial, goal))
        grid = GridSpec(rows=rows, cols=cols, v_x=float(pitch[0]), v_y=float(pitch[1]))
        layout = Layout(grid=grid, cube=CubeSize(L=float(cube[0]), H=float(cube[1])))
        start = arrangement(grid, initial, "initial")
        whole = arrangement(grid, goal, "goal")
        if set(cube_cells(start)) - set(cube_cells(whole)):   # partial: only what it names
            whole = {cell: cube for cell, cube in whole.items() if cell in goal}
        return cls(layout, start, whole, name)

    @property
    def partial(self) -> bool:
        """Whether the goal names only some cells (the others, and the cubes it leaves out, are free)."""
        return set(self.goal) != set(self.layout.grid.cells)

    @property
    def grid(self) -> GridSpec:
        """The task's grid (`layout.grid`)."""
        return self.layout.grid

    @property
    def cubes(self) -> list[str]:
        """The cubes of the initial arrangement, in order."""
        return sorted(cube_cells(self.initial), key=cube_order)

    def block_positions(self) -> dict[str, FloatArray]:
        """Where each cube stands in the initial arrangement: cube → (x, y) of its cell's centre."""
        return {cube: self.layout.xy(cell) for cube, cell in cube_cells(self.initial).items()}


def arrangement(grid: GridSpec, occupied: Mapping[str, str], what: str) -> State:
    """A whole configuration from its occupied cells (cell → cube; the other cells hold air)."""
    state: State = {cell: None for cell in grid.cells}
    for cell, cube in occupied.items():
        grid.index(cell)   # an unknown cell is an InputError naming the grid's cells
        if not isinstance(cube, str) or not cube:
            raise InputError(f"the {what} arrangement puts {cube!r} on {cell}; give a cube's name")
        state[cell] = None if cube == AIR else cube
    cubes = [c for c in state.values() if c is not None]
    if len(cubes) != len(set(cubes)):
        twice = sorted({c for c in cubes if cubes.count(c) > 1}, key=cube_order)[0]
        raise InputError(f"the {what} arrangement puts {twice} on two cells")
    return state


def _check_partial(grid: GridSpec, goal: State) -> None:
    """A partial goal names cells of the grid (at least one) and puts each cube on one of them at most.

    A cell it names without a cube must hold air.
    """
    for cell in goal:
        grid.index(cell)
    cubes = [c for c in goal.values() if c is not None]
    if len(cubes) != len(set(cubes)):
        twice = sorted({c for c in cubes if cubes.count(c) > 1}, key=cube_order)[0]
        raise InputError(f"cubes placed in two cells at once: {twice}")
    if not goal:
        raise InputError("the goal names no cell; name at least one cell and its cube (or air)")


def _check_kinds(rows: object, cols: object, pitch: object, cube: object,
                 arrangements: tuple[object, object]) -> tuple[int, int]:
    """`Task.on_grid`'s arguments of the right kinds, the grid's size before its cells are made: InputError."""
    # (a grid of a million rows once took every byte of memory)
    sizes = []
    for size, what in ((rows, "rows"), (cols, "cols")):
        try:   # any integer (numpy's too), not a bool, a float or a string
            sizes.append(operator.index(size) if not isinstance(size, bool) else 0)   # type: ignore[arg-type]
        except TypeError:
            sizes.append(0)
        if sizes[-1] < 1:
            raise InputError(f"{what} is a whole number ≥ 1, got {size!r:.40}")
    check_grid_size(*sizes)
    if not all(not isinstance(v, (str, bytes)) and np.shape(v) == (2,) for v in (pitch, cube)):  # type: ignore[call-overload]
        raise InputError(f"pitch and cube are two lengths in metres each, got {pitch!r:.40} and {cube!r:.40}")
    if not all(isinstance(a, Mapping) for a in arrangements):
        raise InputError("initial and goal map cells to cubes, e.g. {'cell11': 'cube1'}")
    return sizes[0], sizes[1]

