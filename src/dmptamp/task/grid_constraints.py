"""What the motion layer tells the grid's task planner: moves it cannot ground, as constraints of the task
(thesis ch. 4, "limited connectivity"; the grid's form of `task.constraints`).

On the grid every cube has the one size of the layout, so a refused ``pickplace s t c`` was refused for
cells that hold cubes, not for which cubes they hold: the cells of the blocks in the way (the one that
alone needs more than r_c* allows, else every block the move sweeps; `grounding.core.MotionCore.in_way`),
or, for a grasp that no yaw fits, the occupied cells beside s and t.  While every one of those cells holds a
cube, the move sweeps the same boxes and is refused again (more cubes about can only need more: r_c is a
maximum over the blocks in the way, eq. 2.12).  The constraint says exactly that::

    Blocked(c, s, t, cells):   pickplace s t c  is not applicable while every cell of `cells` holds a cube
                               (`cells` empty: never)

Encoding (Table 3.1's ``pickplace`` SAS operators, `task.sas`).  The precondition gains
¬(occupied(k₁) ∧ … ∧ occupied(k_n)) = ∨ᵢ kᵢ = air.  SAS has no disjunction, so the operator is written once
per cell kᵢ, with the prevail condition kᵢ = air; several constraints on one operator take one cell each
(the product; beyond `MAX_COPIES` copies its oldest constraints are left out, which forbids less and so stays
sound: grounding ahead refuses the move again).  A `never` constraint drops the operator.  The copies keep the
operator's name, so a plan reads back as before.  The split encoding forgets where a held cube came from, so
a task with constraints is planned in the pickplace one.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from dmptamp.io import JSONObject
from dmptamp.task.strips import Action
from dmptamp.world.grid import GridSpec, State, cube_cells

MAX_COPIES = 4096   # copies of one operator at most: beyond, its oldest constraints are left out of the encoding


@dataclass(frozen=True)
class Blocked:
    """``pickplace source target cube`` may not be planned while every cell of `cells` holds a cube.

    `reason` is the refusal it came from, `origin` the action refused (module docstring).
    """

    cube: str
    source: str
    target: str
    cells: tuple[str, ...]
    reason: str
    origin: str

    @property
    def move(self) -> tuple[str, str, str]:
        """The forbidden action's arguments: (source, target, cube)."""
        return self.source, self.target, self.cube

    def to_json(self) -> JSONObject:
        """The JSON of a run's ``constraints`` (a public interface, as the towers' `Forbidden`)."""
        return {"kind": "forbidden-move" if self.cells else "never", "action": f"pickplace {' '.join(self.move)}",
                "while": [f"(occupied {c})" for c in self.cells], "reason": self.reason, "from": self.origin}

    def __str__(self) -> str:
        kept = f" while {', '.join(self.cells)} {'are' if len(self.cells) > 1 else 'is'} occupied" if self.cells else ""
        return f"no pickplace {' '.join(self.move)}{kept}"


def blocked(action: Action, state: State, in_way: Iterable[str], reason: str) -> Blocked:
    """The constraint of a refused `action` in `state`: the cells of the cubes `in_way` (module docstring)."""
    source, target, cube = action.args
    where = cube_cells(state)
    cells = sorted({where[c] for c in in_way if c in where and c != cube} - {source, target})
    return Blocked(cube, source, target, tuple(cells), reason, str(action))


def neighbours(grid: GridSpec, cells: Iterable[str]) -> list[str]:
    """The cells around `cells` (the 8-neighbourhood on the grid), those themselves left out."""
    cells = list(cells)
    index = {c: divmod(k, grid.cols) for k, c in enumerate(grid.cells)}
    near = set()
    for cell in cells:
        r, q = index[cell]
        for dr, dq in itertools.product((-1, 0, 1), repeat=2):
            if 0 <= r + dr < grid.rows and 0 <= q + dq < grid.cols:
                near.add(grid.cells[(r + dr) * grid.cols + q + dq])
    return sorted(near - set(cells), key=grid.cells.index)


def encodable(constraints: Sequence[Blocked]) -> list[Blocked]:
    """The constraints the SAS task carries: per operator, the newest whose copies stay within `MAX_COPIES`."""
    newest_first: dict[tuple[str, str, str], list[Blocked]] = {}
    for c in reversed(constraints):
        on_move = newest_first.setdefault(c.move, [])
        if not on_move or math.prod(len(k.cells) for k in [*on_move, c]) <= MAX_COPIES:
            on_move.append(c)
    kept = {id(c) for group in newest_first.values() for c in group}
    return [c for c in constraints if id(c) in kept]


def copies(constraints: Sequence[Blocked]) -> list[tuple[str, ...]]:
    """The cells each copy of an operator that `constraints` (all on it) restrict needs empty, one tuple per
    copy (sorted, deduplicated); no copy when one of them is a `never`."""
    found = [tuple(sorted(set(pick))) for pick in itertools.product(*(c.cells for c in constraints))]
    return list(dict.fromkeys(found))
