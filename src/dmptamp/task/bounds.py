"""The fewest `pickplace` actions a grid task can take, in closed form: a lower bound that proves a plan optimal.

In the grid domain of Table 3.1 (without grasp requirements) a cube moves from its cell to any
empty cell.  A cube *must move* when the goal wants it on another cell, or wants its cell to hold
air or another cube; each such cube takes at least one action, so

    LB = |must move| + |cycles|

where a cycle is a set of cubes c₁ … c_k that must move, each wanting the cell the next one stands
on (c_k the cell of c₁): none of them can go first to its goal cell, which another holds, so one of
them moves twice, through a free cell.  The cubes that must move point to the occupant of their
goal cell (each cell holds one cube, and is the goal cell of one cube at most), so they form paths
and cycles, and cycles share no cube: LB counts each once.  LB is admissible, whatever the free
cells; with free cells the goal says nothing of, left for the cycles and for the cubes it wants away, it
is the optimum (every path is moved from its free end, every cycle through a free cell: `task.closed_form`).

`task.rearrangement.plan_task` uses it on grids larger than the thesis' 3 × 3 (whose experiments keep A*'s own
plans): the plan `task.closed_form` builds to meet LB is taken first, and where it has none, a plan of LAMA's
whose length meets LB is optimal, so A* + LM-cut need not prove it.
"""

from __future__ import annotations

from collections.abc import Mapping

from dmptamp.world.grid import AIR, State


def moves_lower_bound(initial: State, conditions: Mapping[str, str]) -> int:
    """LB of the module docstring for `initial` (cell → cube or None) and the goal's `conditions` (cell → the
    cube it must hold, or AIR)."""
    cell_of = {cube: cell for cell, cube in initial.items() if cube is not None}
    wants = {cube: cell for cell, cube in conditions.items() if cube != AIR}   # cube → its goal cell
    must = {c for c, cell in wants.items() if cell_of.get(c) != cell}
    must |= {cube for cell, want in conditions.items() if (cube := initial.get(cell)) is not None and cube != want}
    cycles, seen = 0, set()
    for start in sorted(must):
        path: list[str] = []
        c: str | None = start
        while c is not None and c in must and c not in seen and c in wants:
            seen.add(c)
            path.append(c)
            c = initial.get(wants[c])   # the cube standing on c's goal cell, if any
        if c is not None and c in path:   # the walk came back onto itself: a cycle
            cycles += 1
    return len(must) + cycles
