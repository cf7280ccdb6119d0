"""A plan that meets the closed-form lower bound of `task.bounds`, built without search: optimal, in this process.

In Table 3.1's grid domain without grasp requirements, LB = |must move| + |cycles| is the optimum
wherever a free cell is left for the cycles and for the cubes the goal only wants away.  The
construction moves, while any cube must move:

1. a cube whose goal cell is empty now, onto it (each such move is that cube's last);
2. else a cube the goal only wants away (its cell must hold air or another cube), onto an empty cell
   the goal says nothing of (where it may stay) — first one whose cell another cube wants, whose chain of
   cubes, each wanting the cell of the one before, ends on a cell the goal says nothing of: that chain
   moves up (1) and gives that cell back; then any whose cell another cube wants (its chain moves up);
   then the others.  Each such cube takes one of those cells for good, and taking first those that
   give one back or free the way leaves the table a free cell whenever it has enough of them;
3. else a cube of a cycle (every cube left wants a cell another one holds), onto any empty cell: the
   cycle then unwinds through 1, this cube last.

Each cube that must move moves once, and one cube per cycle twice: LB moves.  Where the table leaves no
cell for 2 or 3 (the goal may still be reachable, longer or through cells it names), `closed_form_plan`
returns None and the caller plans with Fast Downward; a plan it returns has LB actions by construction,
and the caller checks it against the task (`task.rearrangement.check_plan`).  Among equal choices the
first cube in `cube_order` and the first cell in `initial`'s order are taken: the same task, the same plan.
"""

from __future__ import annotations

from collections.abc import Mapping

from dmptamp.task.bounds import moves_lower_bound
from dmptamp.task.strips import Action
from dmptamp.world.grid import AIR, State, cube_order


def closed_form_plan(initial: State, conditions: Mapping[str, str]) -> list[Action] | None:
    """The plan of the module docstring for `initial` (cell → cube or None, in the grid's order) and the goal's
    `conditions` (cell → the cube it must hold, or AIR); None where the table leaves it no free cell."""
    state = dict(initial)
    cell_of = {cube: cell for cell, cube in state.items() if cube is not None}
    wants = {cube: cell for cell, cube in conditions.items() if cube != AIR}
    plan: list[Action] = []
    while must := sorted((c for c, cell in cell_of.items() if _must_move(c, cell, wants, conditions)),
                         key=cube_order):
        move = _next_move(must, state, wants, conditions)
        if move is None or len(plan) > 2 * len(cell_of):   # no cell for it; or (never seen) a loop: fd plans
            return None
        cube, target = move
        plan.append(Action("pickplace", (cell_of[cube], target, cube)))
        state[cell_of[cube]], state[target], cell_of[cube] = None, cube, target
    return plan if len(plan) == moves_lower_bound(initial, conditions) else None


def _must_move(cube: str, cell: str, wants: Mapping[str, str], conditions: Mapping[str, str]) -> bool:
    """Whether `cube` on `cell` is not where the goal wants it: its goal cell is another, or its cell must hold
    air or another cube."""
    return wants.get(cube, cell) != cell or conditions.get(cell, cube) != cube


def _next_move(must: list[str], state: State, wants: Mapping[str, str],
               conditions: Mapping[str, str]) -> tuple[str, str] | None:
    """(cube, target cell) of the next step of the module docstring (1, 2, then 3); None: no cell for it."""
    empty = [cell for cell, content in state.items() if content is None]
    for cube in must:
        if cube in wants and state[wants[cube]] is None:
            return cube, wants[cube]                                   # 1: onto its goal cell
    unnamed = [cell for cell in empty if cell not in conditions]
    away = [cube for cube in must if cube not in wants]
    if away:   # 2: wanted away, to where it may stay, those that give a cell back or free the way first
        return (min(away, key=lambda cube: _parking_order(cube, state, wants, conditions)), unnamed[0]) \
            if unnamed else None
    return (must[0], (unnamed or empty)[0]) if empty else None        # 3: a cycle, through a free cell


def _parking_order(cube: str, state: State, wants: Mapping[str, str], conditions: Mapping[str, str]) -> tuple[
        bool, bool, tuple[int, str]]:
    """Step 2's order of the cubes the goal wants away: (gives no cell back, frees no way, `cube_order`).  The
    chain behind `cube` is the cube that wants its cell, the cube that wants that one's cell, and so on."""
    cell_of = {c: cell for cell, c in state.items() if c is not None}
    wanted_by = {cell: c for c, cell in wants.items()}
    cell, steps = cell_of[cube], 0
    while cell in wanted_by and wanted_by[cell] in cell_of and steps <= len(cell_of):
        cell, steps = cell_of[wanted_by[cell]], steps + 1
    return (steps == 0 or cell in conditions, steps == 0, cube_order(cube))
