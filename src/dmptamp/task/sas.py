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

A split plan maps one to one onto a `pickplace` plan (`pickplace_steps`): a plan alternates pick and
place, since the hand holds one cube and the goal wants it empty, and ``pick c x; place d x`` is
``pickplace c d x`` (`d` was air before the pick unless d = c, a pair that changes nothing and is
dropped).  Both plans have the same number of pickplaces, so A* + LM-cut, optimal in the number of
split steps (2 per pickplace), stays optimal in pickplace actions.
"""

from __future__ import annotations

from collections.abc import Mapping

from dmptamp.errors import InputError, InvalidPlanError
from dmptamp.task.strips import Action
from dmptamp.world.grid import AIR, cube_order

ENCODINGS = ("auto", "split", "pickplace")
SMALL_TASK = 1000   # ground pickplace operators up to which "auto" keeps Table 3.1's encoding


def encoding_for(n_cells: int, n_cubes: int, encoding: str = "auto") -> str:
    """The encoding "auto" stands for on a task of this size (see the module docstring)."""
    if encoding not in ENCODINGS:
        raise InputError(f"unknown encoding '{encoding}'; choose one of {', '.join(ENCODINGS)}")
    if encoding != "auto":
        return encoding
    return "pickplace" if n_cells * (n_cells - 1) * n_cubes <= SMALL_TASK else "split"


def task_sas(cells: list[str], initial: Mapping[str, str | None], goal: Mapping[str, str], *,
             encoding: str = "split") -> str:
    """SAS text of the task: `initial` maps every cell to its cube or None, `goal` some cells to the
    content they must hold (a cube, or air)."""
    cubes = sorted((c for c in initial.values() if c is not None), key=cube_order)
    index = {c: i for i, c in enumerate([*cubes, AIR])}
    air = index[AIR]
    out = ["begin_version", "3", "end_version", "begin_metric", "0", "end_metric"]
    split = encoding == "split"
    out.append(str(len(cells) + split))
    for v, cell in enumerate(cells):
        out += ["begin_variable", f"var{v}", "-1", str(len(index)), *(f"Atom on({cell}, {c})" for c in index)]
        out.append("end_variable")
    hand = len(cells)   # the hand's variable, with the split encoding
    if split:
        out += ["begin_variable", f"var{hand}", "-1", str(len(index)),
                *(f"Atom holding({c})" for c in cubes), "Atom hand-empty()", "end_variable"]
    # Mutex groups (each cube on one cell at most) are hints the search does not need; the split task
    # leaves them out: reading them was a tenth of Fast Downward's time on a 10 × 10 grid, for the
    # same plans.  Table 3.1's task keeps them, so that its plans stay those of earlier versions.
    out.append("0" if split else str(len(cubes)))
    for cube in [] if split else cubes:
        facts = [f"{v} {index[cube]}" for v in range(len(cells))]
        out += ["begin_mutex_group", str(len(facts)), *facts, "end_mutex_group"]
    state = [air if (content := initial[cell]) is None else index[content] for cell in cells]
    out += ["begin_state", *map(str, state + ([air] if split else [])), "end_state"]
    var = {cell: v for v, cell in enumerate(cells)}
    wanted = [f"{var[cell]} {index[content]}" for cell, content in goal.items()] + ([f"{hand} {air}"] if split else [])
    out += ["begin_goal", str(len(wanted)), *wanted, "end_goal"]
    out += _split_operators(cells, cubes, index) if split else _pickplace_operators(cells, cubes, index)
    out.append("0")
    return "\n".join(out) + "\n"


def _split_operators(cells: list[str], cubes: list[str], index: dict[str, int]) -> list[str]:
    air, hand = index[AIR], len(cells)   # the hand's value "empty" has the number of air
    out = [str(2 * len(cells) * len(cubes))]
    for v, cell in enumerate(cells):
        for cube in cubes:
            i = index[cube]
            out += ["begin_operator", f"pick {cell} {cube}", "0", "2",
                    f"0 {v} {i} {air}", f"0 {hand} {air} {i}", "1", "end_operator"]
            out += ["begin_operator", f"place {cell} {cube}", "0", "2",
                    f"0 {v} {air} {i}", f"0 {hand} {i} {air}", "1", "end_operator"]
    return out


def _pickplace_operators(cells: list[str], cubes: list[str], index: dict[str, int]) -> list[str]:
    air = index[AIR]
    out = [str(len(cells) * (len(cells) - 1) * len(cubes))]
    for vs, source in enumerate(cells):
        for vt, target in enumerate(cells):
            if target == source:
                continue
            for cube in cubes:
                i = index[cube]
                out += ["begin_operator", f"pickplace {source} {target} {cube}", "0", "2",
                        f"0 {vs} {i} {air}", f"0 {vt} {air} {i}", "1", "end_operator"]
    return out


def pickplace_steps(steps: list[Action], *, encoding: str = "split") -> list[Action]:
    """The plan in Table 3.1's `pickplace` actions (a split plan's pick/place pairs joined)."""
    if encoding == "pickplace":
        return steps
    if len(steps) % 2:
        raise InvalidPlanError(f"a plan of picks and places has an odd number of steps ({len(steps)})")
    plan = []
    for pick, place in zip(steps[::2], steps[1::2], strict=True):
        if (pick.name, place.name) != ("pick", "place") or pick.args[1] != place.args[1]:
            raise InvalidPlanError(f"'{pick}' and '{place}' are not a pick and a place of one cube")
        if pick.args[0] != place.args[0]:   # put back where it was: a pair that changes nothing
            plan.append(Action("pickplace", (pick.args[0], place.args[0], pick.args[1])))
    return plan
