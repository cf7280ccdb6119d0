"""The grid rearrangement task written straight in Fast Downward's SAS format (finite-domain STRIPS).

Fast Downward's translator grounds PDDL in Python, which the online loop would pay at every
replan; the grid domain of Table 3.1 has an obvious finite-domain form, so the task is written
directly.  One variable per cell, its values the cubes of the task and air — ``(on ?cell ?obj)``;
the search is Fast Downward's, and every plan is validated against the STRIPS semantics of
Table 3.1.  Two encodings of the action:

``split`` (a departure from Table 3.1 in the planner's input only)::

    hand variable: one of the cubes, or empty
    pick(cell, cube):   cell: cube → air,   hand: empty → cube
    place(cell, cube):  cell: air → cube,   hand: cube → empty
    goal: the cells' contents, and the hand empty

    2 · cells · cubes operators (12,000 on a 10 × 10 grid with 60 cubes).

``pickplace`` (Table 3.1 as it stands, kept as the benchmark's baseline)::

    pickplace(from, to, cube):  from: cube → air,  to: air → cube
    one mutex group per cube: on at most one cell

    cells · (cells − 1) · cubes operators (594,000 on the same grid): reading and preprocessing them,
    not searching, is where Fast Downward spends its time on large grids.

`encoding_for` picks one: Table 3.1's own while it has at most `SMALL_TASK` ground operators (the
thesis' 3×3 grid with 8 cubes: 576), where A* + LM-cut searches it about twice as fast as the split
task (whose plans are twice as deep) and its plans stay those of earlier versions; the split one
above, where it is 2–10× faster (measured: `python -m benchmarks task_planning`).

Grasp requirements (`world.grasps.GraspRules`, thesis ch. 4).  Where a dense pitch makes a grasp in
yaw ψ need neighbouring cells empty, and no yaw needs nothing, the operators take the yaw as a
parameter with those cells' emptiness as prevail conditions, and the hand remembers the yaw of its
grasp, so that a cube is placed in the yaw it was picked with::

    pick(cell, cube, ψ):   prevail: every cell ψ needs beside `cell` holds air
                           cell: cube → air,   hand: empty → holding(cube, ψ)
    place(cell, cube, ψ):  prevail: the same beside `cell`;  cell: air → cube,  hand: holding(cube, ψ) → empty
    pickplace(from, to, cube, ψ):  prevail: the cells ψ needs beside `from` and beside `to` (other
                           than `to` and `from` themselves, which the action empties or needs empty)

Still 2 · cells · cubes · yaws operators: a plan of these is executable as planned, making room first
where a grasp needs it, and a task no plan solves is reported unsolvable by the search.

A split plan maps one to one onto a `pickplace` plan (`pickplace_steps`): a plan alternates pick and
place, since the hand holds one cube and the goal wants it empty, and ``pick c x; place d x`` is
``pickplace c d x`` (`d` was air before the pick unless d = c, a pair that changes nothing and is
dropped).  Both plans have the same number of pickplaces, so A* + LM-cut, optimal in the number of
split steps (2 per pickplace), stays optimal in pickplace actions.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

from dmptamp.errors import InputError, InvalidPlanError
from dmptamp.task.grid_constraints import Blocked, copies, encodable
from dmptamp.task.strips import Action
from dmptamp.world.grasps import GraspRules
from dmptamp.world.grid import AIR, cube_order

ENCODINGS = ("auto", "split", "pickplace")
SMALL_TASK = 1000   # ground pickplace operators up to which "auto" keeps Table 3.1's encoding


def encoding_for(n_cells: int, n_cubes: int, encoding: str = "auto", yaws: int = 1) -> str:
    """The encoding "auto" stands for on a task of this size (see the module docstring)."""
    if encoding not in ENCODINGS:
        raise InputError(f"unknown encoding '{encoding}'; choose one of {', '.join(ENCODINGS)}")
    if encoding != "auto":
        return encoding
    return "pickplace" if n_cells * (n_cells - 1) * n_cubes * yaws <= SMALL_TASK else "split"


def binding(rules: GraspRules | None) -> GraspRules | None:
    """The rules the planner must know: None where some yaw needs nothing (every plan is executable)."""
    return None if rules is None or rules.free else rules


def task_sas(cells: list[str], initial: Mapping[str, str | None], goal: Mapping[str, str], *,
             encoding: str = "split", rules: GraspRules | None = None, holding: tuple[str, int] | None = None,
             constraints: tuple[Blocked, ...] = ()) -> str:
    """SAS text of the task.

    `initial` maps every cell to its cube or None, `goal` some cells to the content they must hold (a cube,
    or air); `rules` (binding ones, see `binding`) add the grasp yaw.  `holding` (cube, yaw index): the hand
    starts with that cube (split encoding only), e.g. a replan while it carries one.  `constraints`: moves
    the motion layer refused (`task.grid_constraints`; the pickplace encoding only).
    """
    if holding is not None and encoding != "split":
        raise InputError("a task that starts with a cube in the hand needs the split encoding")
    if constraints and encoding != "pickplace":
        raise InputError("a task with constraints from motion needs the pickplace encoding")
    cubes = sorted([*(c for c in initial.values() if c is not None), *([holding[0]] if holding else [])],
                   key=cube_order)
    index = _values(cubes)
    air = index[AIR]
    yaws = [f"yaw{y:g}" for y in rules.yaws] if rules is not None else [""]
    empty = len(cubes) * len(yaws)   # the hand's value "empty" (the number of air without rules)
    out = ["begin_version", "3", "end_version", "begin_metric", "0", "end_metric"]
    split = encoding == "split"
    out.append(str(len(cells) + split))
    for v, cell in enumerate(cells):
        out += ["begin_variable", f"var{v}", "-1", str(len(index)), *(f"Atom on({cell}, {c})" for c in index)]
        out.append("end_variable")
    hand = len(cells)   # the hand's variable, with the split encoding
    if split:
        held = [f"Atom holding({c}{', ' + y if y else ''})" for c in cubes for y in yaws]
        out += ["begin_variable", f"var{hand}", "-1", str(empty + 1), *held, "Atom hand-empty()", "end_variable"]
    # Mutex groups (each cube on one cell at most) are hints the search does not need; the split task
    # leaves them out: reading them was a tenth of Fast Downward's time on a 10 × 10 grid, for the
    # same plans.  Table 3.1's task keeps them, so that its plans stay those of earlier versions.
    out.append("0" if split else str(len(cubes)))
    for cube in [] if split else cubes:
        facts = [f"{v} {index[cube]}" for v in range(len(cells))]
        out += ["begin_mutex_group", str(len(facts)), *facts, "end_mutex_group"]
    state = [air if (content := initial[cell]) is None else index[content] for cell in cells]
    hand_start = empty if holding is None else index[holding[0]] * len(yaws) + holding[1]
    out += ["begin_state", *map(str, state + ([hand_start] if split else [])), "end_state"]
    var = {cell: v for v, cell in enumerate(cells)}
    wanted = [f"{var[cell]} {index[content]}" for cell, content in goal.items()]
    wanted += [f"{hand} {empty}"] if split else []
    out += ["begin_goal", str(len(wanted)), *wanted, "end_goal"]
    out += _split_operators(tuple(cells), tuple(cubes), rules) if split else \
        _pickplace_operators(tuple(cells), tuple(cubes), rules, tuple(encodable(constraints)))
    out.append("0")
    return "\n".join(out) + "\n"


def _values(cubes: Sequence[str]) -> dict[str, int]:
    """The value of each cube, and of air after them, in a cell's SAS variable."""
    return {c: i for i, c in enumerate([*cubes, AIR])}


def _prevail(air: int, var: dict[str, int], cells: list[str]) -> list[str]:
    """The prevail conditions that `cells` hold air, sorted by variable (no duplicates)."""
    return [str(len(set(cells))), *(f"{v} {air}" for v in sorted({var[c] for c in cells}))]


@functools.lru_cache(maxsize=8)   # the same for every state of a grid's cubes: a replan writes only the rest
def _split_operators(cells: tuple[str, ...], cubes: tuple[str, ...], rules: GraspRules | None) -> tuple[str, ...]:
    index = _values(cubes)
    air, hand = index[AIR], len(cells)
    var = {cell: v for v, cell in enumerate(cells)}
    n_yaws = 1 if rules is None else len(rules.yaws)
    empty = len(cubes) * n_yaws
    out = [str(2 * len(cells) * len(cubes) * n_yaws)]
    for v, cell in enumerate(cells):
        for cube in cubes:
            i = index[cube]
            for k in range(n_yaws):
                yaw = "" if rules is None else f" yaw{rules.yaws[k]:g}"
                held = i * n_yaws + k
                prevail = ["0"] if rules is None else _prevail(air, var, rules.neighbours(cell, k))
                out += ["begin_operator", f"pick {cell} {cube}{yaw}", *prevail, "2",
                        f"0 {v} {i} {air}", f"0 {hand} {empty} {held}", "1", "end_operator"]
                out += ["begin_operator", f"place {cell} {cube}{yaw}", *prevail, "2",
                        f"0 {v} {air} {i}", f"0 {hand} {held} {empty}", "1", "end_operator"]
    return tuple(out)


@functools.lru_cache(maxsize=8)
def _pickplace_operators(cells: tuple[str, ...], cubes: tuple[str, ...], rules: GraspRules | None,
                         constraints: tuple[Blocked, ...] = ()) -> tuple[str, ...]:
    index = _values(cubes)
    air = index[AIR]
    var = {cell: v for v, cell in enumerate(cells)}
    n_yaws = 1 if rules is None else len(rules.yaws)
    on_move: dict[tuple[str, str, str], list[Blocked]] = {}
    for c in constraints:
        on_move.setdefault(c.move, []).append(c)
    ops: list[str] = []
    for vs, source in enumerate(cells):
        for vt, target in enumerate(cells):
            if target == source:
                continue
            for cube in cubes:
                i = index[cube]
                kept = on_move.get((source, target, cube))
                extra = copies(kept) if kept else [()]   # one copy per choice of a cell that is empty; none: never
                for k in range(n_yaws):
                    name = f"pickplace {source} {target} {cube}" + ("" if rules is None else f" yaw{rules.yaws[k]:g}")
                    beside = [] if rules is None else [c for c in rules.neighbours(source, k) +
                                                       rules.neighbours(target, k) if c not in (source, target)]
                    for empty in extra:
                        prevail = _prevail(air, var, [*beside, *empty]) if beside or empty else ["0"]
                        ops += ["begin_operator", name, *prevail, "2",
                                f"0 {vs} {i} {air}", f"0 {vt} {air} {i}", "1", "end_operator"]
    return (str(ops.count("begin_operator")), *ops)


HELD = "hand"   # the source of a plan's first action when the hand starts with a cube (`task_sas` holding)


def pickplace_steps(steps: list[Action], *, encoding: str = "split", holding: str | None = None) -> list[Action]:
    """The plan in Table 3.1's `pickplace` actions (a split plan's pick/place pairs joined); with the hand
    `holding` a cube, its first place is ``pickplace hand <cell> <cube>``."""
    if encoding == "pickplace":
        return [Action(s.name, s.args[:3]) for s in steps]   # without the yaw of the grasp rules
    if holding is not None:
        if not steps or steps[0].name != "place" or steps[0].args[1] != holding:
            raise InvalidPlanError(f"a plan that starts with {holding} in the hand must first place it")
        return [Action("pickplace", (HELD, steps[0].args[0], holding)),
                *pickplace_steps(steps[1:], encoding=encoding)]
    if len(steps) % 2:
        raise InvalidPlanError(f"a plan of picks and places has an odd number of steps ({len(steps)})")
    plan = []
    for pick, place in zip(steps[::2], steps[1::2], strict=True):
        if (pick.name, place.name) != ("pick", "place") or pick.args[1] != place.args[1]:
            raise InvalidPlanError(f"'{pick}' and '{place}' are not a pick and a place of one cube")
        if pick.args[0] != place.args[0]:   # put back where it was: a pair that changes nothing
            plan.append(Action("pickplace", (pick.args[0], place.args[0], pick.args[1])))   # the yaw left to grounding
    return plan
