"""Random grid tasks whose shortest plan has a given length (the IDTMP comparison's, thesis §3.4.1, Fig. 3.7)."""

from __future__ import annotations

import numpy as np

from dmptamp.errors import InputError
from dmptamp.task.rearrangement import min_moves
from dmptamp.world.grid import GridSpec, State, cube_cells, random_task


def fewest_cubes(actions: int) -> int:
    """Fewest misplaced cubes that make a shortest plan of `actions` actions: two-cycles (3 actions
    for 2 cubes), then a path of the 0–2 actions left."""
    return 2 * (actions // 3) + actions % 3


def task_of_length(grid: GridSpec, cubes: int, length: int, rng: np.random.Generator) -> tuple[State, State]:
    """A random task whose shortest plan has exactly `length` actions (see `min_moves`).

    From a random initial state, the goal sends random cubes round random cycles (a cycle of k
    cubes costs k + 1 actions) and the rest of the budget along one path ending at a free cell
    (one action per cube).
    """
    if fewest_cubes(length) > cubes:
        raise InputError(f"no task of {cubes} cubes needs {length} actions")
    initial, _ = random_task(grid, cubes, rng)
    order = [str(c) for c in rng.permutation(sorted(cube_cells(initial)))]
    where = cube_cells(initial)
    cycles: list[list[str]] = []
    budget, used = length, 0  # invariant: fewest_cubes(budget) ≤ cubes − used
    while True:
        sizes = [k for k in range(2, budget) if fewest_cubes(budget - k - 1) <= cubes - used - k]
        if not sizes or (budget <= cubes - used and rng.random() < 0.3):
            break
        k = int(rng.choice(sizes))
        cycles.append(order[used:used + k])
        used, budget = used + k, budget - k - 1
    path = order[used:used + budget]
    goal_cell = {}
    for cycle in cycles:  # x1 → cell of x2 → … → xk → cell of x1
        for cube, nxt in zip(cycle, cycle[1:] + cycle[:1], strict=True):
            goal_cell[cube] = where[nxt]
    free = str(rng.choice([c for c, x in initial.items() if x is None]))
    for cube, cell in zip(path, [free] + [where[c] for c in path], strict=False):  # y1 → free, y2 → cell of y1, …
        goal_cell[cube] = cell
    goal: State = {cell: None for cell in initial}
    for cube, cell in where.items():
        goal[goal_cell.get(cube, cell)] = cube
    if min_moves(initial, goal) != length:  # the construction above guarantees it; checked all the same
        raise AssertionError(f"task_of_length built a task of {min_moves(initial, goal)} actions, not {length}")
    return initial, goal
