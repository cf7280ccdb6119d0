"""Cells, cubes and symbolic states of the grid benchmark (thesis §3, Fig. 3.1, Table 3.4).

One model, used by the planner (names), the obstacle description (geometry) and the simulator
(scene building), so that the three can never disagree.

Naming follows the thesis' appendix: cells are ``cell11`` … ``cell19`` on the 3×3 grid, i.e. the
prefix ``cell1`` followed by the 1-based row-major index (``cell125`` is the last cell of a 5×5
grid); cubes are ``cube1`` … ``cubeN``.  Cell k sits at row (k−1)//cols, column (k−1)%cols; X grows
with the column (spacing v_X), Y with the row (spacing v_Y), Z is up, the table top is Z = 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError

AIR = "air"  # the PDDL constant for an empty cell (thesis §3)
PITCH = (0.10, 0.15)   # m, the cell spacing v_X × v_Y of Table 3.2: the default everywhere
MAX_CELLS = 100  # 10 × 10: Fast Downward's grounding of a larger grid task outgrows these machines' memory
MAX_PITCH = 1.0  # m: cells farther apart than a hand can reach across a table are no task of a gripper or arm
MIN_BLOCK, MAX_BLOCK = 0.005, 0.5   # m: blocks a parallel gripper can hold (5 mm to 0.5 m; MuJoCo fails below)

# A symbolic state: every cell maps to the cube on it, or None when it holds air.
State = dict[str, str | None]


def cell_name(k: int) -> str:
    """Name of the k-th cell, 1-based row-major."""
    return f"cell1{k}"


def cube_name(i: int) -> str:
    """Name of the i-th cube, 1-based."""
    return f"cube{i}"


def cube_order(cube: str) -> tuple[int, str]:
    """Sort key of cube names in their natural order: cube2 before cube10."""
    return (len(cube), cube)


def check_grid_size(rows: int, cols: int) -> None:
    """InputError for a grid of more than `MAX_CELLS` cells (the command line's, the environments' limit)."""
    if rows * cols > MAX_CELLS:
        raise InputError(f"a {rows}×{cols} grid has {rows * cols} cells; the planners handle at most {MAX_CELLS}")


@dataclass(frozen=True)
class GridSpec:
    """A rows × cols grid of cells, spaced v_x in X and v_y in Y (thesis §3: 0.1 m and 0.15 m)."""

    rows: int = 3
    cols: int = 3
    v_x: float = PITCH[0]
    v_y: float = PITCH[1]
    origin: tuple[float, float] = (0.0, 0.0)  # centre of cell 1

    def __post_init__(self) -> None:
        if self.rows < 1 or self.cols < 1:
            raise InputError(f"a grid needs at least one row and one column, got {self.rows}×{self.cols}")
        if not (0 < self.v_x <= MAX_PITCH and 0 < self.v_y <= MAX_PITCH):   # NaN and inf fail too
            raise InputError(f"cell spacing must be positive and at most {MAX_PITCH:g} m, got v_x={self.v_x}, "
                             f"v_y={self.v_y}")
        if not np.isfinite(self.origin).all():
            raise InputError(f"the grid's origin must be finite, got {self.origin}")

    @property
    def n_cells(self) -> int:
        """The number of cells, rows × cols."""
        return self.rows * self.cols

    @property
    def cells(self) -> list[str]:
        """The cell names, row-major: cell1 … (3 × 3) or cell11 … (larger grids)."""
        return [cell_name(k) for k in range(1, self.n_cells + 1)]

    def nominal_xy(self, cell: str) -> tuple[float, float]:
        """Centre of a cell before any perturbation.

        Args:
            cell: the cell's name, e.g. ``cell11``.

        Returns:
            Its centre (x, y) in m: the origin, plus v_x per column and v_y per row.

        Raises:
            InputError: `cell` is not a cell of this grid (exit code 2).
        """
        k = self.index(cell)
        row, col = divmod(k - 1, self.cols)
        return (self.origin[0] + col * self.v_x, self.origin[1] + row * self.v_y)

    def index(self, cell: str) -> int:
        """The 1-based row-major index k of a cell (``cell1k``).

        Args:
            cell: the cell's name, e.g. ``cell11``.

        Returns:
            k, from 1 to `n_cells`: the cell sits at row (k−1)//cols, column (k−1)%cols.

        Raises:
            InputError: a name not on the grid (exit code 2).
        """
        prefix = "cell1"
        if cell.startswith(prefix) and cell[len(prefix):].isdigit():
            k = int(cell[len(prefix):])
            if 1 <= k <= self.n_cells and cell == cell_name(k):
                return k
        raise InputError(f"unknown cell '{cell}' on a {self.rows}×{self.cols} grid "
                         f"(cells are cell11 … {cell_name(self.n_cells)})")


@dataclass(frozen=True)
class CubeSize:
    """Block dimensions L̂ × L̂ × Ĥ in metres (thesis: 0.04 m cubes; Table 3.4 varies them)."""

    L: float = 0.04
    H: float = 0.04

    def __post_init__(self) -> None:
        if not (MIN_BLOCK <= self.L <= MAX_BLOCK and MIN_BLOCK <= self.H <= MAX_BLOCK):   # NaN and inf fail too
            raise InputError(f"cube sizes must lie in [{MIN_BLOCK:g}, {MAX_BLOCK:g}] m, got L={self.L}, H={self.H}")


@dataclass(frozen=True)
class Layout:
    """Geometry of one task: the grid, the block size and each cell's actual centre."""

    grid: GridSpec = field(default_factory=GridSpec)
    cube: CubeSize = field(default_factory=CubeSize)
    cell_xy: dict[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.cell_xy:
            object.__setattr__(self, "cell_xy", {c: self.grid.nominal_xy(c) for c in self.grid.cells})
        if self.cube.L >= min(self.grid.v_x, self.grid.v_y):
            raise InputError(
                f"blocks of {self.cube.L:.3f} m do not fit cells spaced {self.grid.v_x:.3f} × {self.grid.v_y:.3f} m")

    def xy(self, cell: str) -> FloatArray:
        """The actual centre (x, y) of a cell in metres.

        Args:
            cell: the cell's name, e.g. ``cell11``.

        Returns:
            Its centre (x, y) in m, where the layout puts it (perturbed in a `perturbed_layout`).

        Raises:
            InputError: `cell` is not a cell of the grid (exit code 2).
        """
        self.grid.index(cell)
        return np.asarray(self.cell_xy[cell], dtype=float)


def cell_noise(grid: GridSpec, cube: CubeSize) -> float:
    """e_v = v_X/2 − L̂ − 0.001 (Table 3.4): the largest noise of a cell's centre per axis (m).

    The smaller pitch stands for v_X where v_Y is denser, and there is none where the blocks leave no room (dense
    layouts).
    """
    return max(0.0, min(grid.v_x, grid.v_y) / 2 - cube.L - 0.001)


def perturbed_layout(grid: GridSpec, cube: CubeSize, rng: np.random.Generator) -> Layout:
    """Cell centres moved by uniform noise of at most e_v per axis (`cell_noise`, Table 3.4)."""
    e_v = cell_noise(grid, cube)
    cell_xy = {}
    for c in grid.cells:
        x, y = grid.nominal_xy(c)
        dx, dy = rng.uniform(-e_v, e_v, size=2)
        cell_xy[c] = (x + dx, y + dy)
    return Layout(grid=grid, cube=cube, cell_xy=cell_xy)


def check_state(grid: GridSpec, state: State) -> None:
    """A state names every cell once and every cube at most once."""
    cells = set(grid.cells)
    if set(state) != cells:
        missing, extra = sorted(cells - set(state)), sorted(set(state) - cells)
        raise InputError(f"state does not match the grid: missing cells {missing}, unknown cells {extra}")
    cubes = [c for c in state.values() if c is not None]
    if len(cubes) != len(set(cubes)):
        dup = sorted({c for c in cubes if cubes.count(c) > 1})
        raise InputError(f"cubes placed in two cells at once: {', '.join(dup)}")


def random_task(grid: GridSpec, n_cubes: int, rng: np.random.Generator) -> tuple[State, State]:
    """Random initial and goal configurations of `n_cubes` cubes (thesis §3.4); the two differ."""
    if grid.n_cells < 2:
        raise InputError(f"a random task needs two cells at least, one of them free; a {grid.rows}×{grid.cols} grid "
                         "has one: give more --rows or --cols")
    if not 1 <= n_cubes < grid.n_cells:
        raise InputError(
            f"a {grid.rows}×{grid.cols} grid holds 1 to {grid.n_cells - 1} cubes with one cell free, got {n_cubes}")
    cubes = [cube_name(i) for i in range(1, n_cubes + 1)]

    def draw() -> State:
        order = rng.permutation(grid.n_cells)
        state: State = {c: None for c in grid.cells}
        for cube, k in zip(cubes, order, strict=False):
            state[cell_name(int(k) + 1)] = cube
        return state

    initial = draw()
    goal = draw()
    while goal == initial:
        goal = draw()
    return initial, goal


def cube_cells(state: State) -> dict[str, str]:
    """Inverse view of a state: cube → the cell it is on."""
    return {cube: cell for cell, cube in state.items() if cube is not None}


# -- the table ----------------------------------------------------------------------------------

TABLE = "table"         # the table's name in the scene and in contact records
TABLE_MARGIN = 0.15     # m of table beyond the outermost cell centres
TABLE_THICKNESS = 0.05


class Spots(Protocol):
    """Anything with named spots on the table: a `Layout`'s cells, a stacking scene's places."""

    @property
    def cell_xy(self) -> Mapping[str, tuple[float, float]]:
        """Each spot's name → its centre (x, y) on the table (m)."""
        ...


def table_extent(layout: Spots) -> tuple[FloatArray, FloatArray]:
    """Centre (x, y) and half size (x, y) of the table top, whose plane is Z = 0."""
    xy = np.array(list(layout.cell_xy.values()))
    lo, hi = xy.min(axis=0) - TABLE_MARGIN, xy.max(axis=0) + TABLE_MARGIN
    return (lo + hi) / 2, (hi - lo) / 2
