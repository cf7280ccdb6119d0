"""The grid rearrangement task written straight in Fast Downward's SAS format (finite-domain STRIPS).

Fast Downward's translator grounds PDDL in Python; on a 5×5 grid with 24 cubes that takes about a
second for ~14,000 operators, which the online loop would pay at every replan.  The grid domain of
Table 3.1 has an obvious finite-domain form, so for it the task is written directly:

    one variable per cell, its values: the cubes of the task and air          (on ?cell ?obj)
    pickplace(from, to, cube):  from: cube → air,  to: air → cube             (Table 3.1)
    one mutex group per cube: it is on at most one cell

This is the encoding the translator itself finds (each cell holds exactly one content); the search is
Fast Downward's, and every plan is still validated against the STRIPS semantics.  User-written PDDL
files go through the translator as before.
"""

from __future__ import annotations

from dmptamp.world.grid import AIR, GridSpec, State, cube_order


def grid_sas(grid: GridSpec, initial: State, goal: dict[str, str]) -> str:
    """SAS text of the task: `goal` maps cells to the content they must hold (a cube, or air)."""
    cells = grid.cells
    cubes = sorted((c for c in initial.values() if c is not None), key=cube_order)
    values = cubes + [AIR]
    air = len(cubes)
    index = {c: i for i, c in enumerate(values)}
    var = {cell: v for v, cell in enumerate(cells)}
    out = ["begin_version", "3", "end_version", "begin_metric", "0", "end_metric", str(len(cells))]
    for cell in cells:
        out += ["begin_variable", f"var{var[cell]}", "-1", str(len(values))]
        out += [f"Atom on({cell}, {v})" for v in values]
        out.append("end_variable")
    out.append(str(len(cubes)))
    for cube in cubes:
        out += ["begin_mutex_group", str(len(cells))]
        out += [f"{var[cell]} {index[cube]}" for cell in cells]
        out.append("end_mutex_group")
    out += ["begin_state"] + [str(air if (content := initial[c]) is None else index[content]) for c in cells]
    out.append("end_state")
    out += ["begin_goal", str(len(goal))] + [f"{var[cell]} {index[content]}" for cell, content in goal.items()]
    out.append("end_goal")
    out.append(str(len(cells) * (len(cells) - 1) * len(cubes)))
    for source in cells:
        for target in cells:
            if target == source:
                continue
            vs, vt = var[source], var[target]
            for cube in cubes:
                i = index[cube]
                out += ["begin_operator", f"pickplace {source} {target} {cube}", "0", "2",
                        f"0 {vs} {i} {air}", f"0 {vt} {air} {i}", "1", "end_operator"]
    out.append("0")
    return "\n".join(out) + "\n"
