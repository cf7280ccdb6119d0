"""The thesis' task: rearranging cubes on a grid with `pickplace` (§3, Table 3.1, Appendix A).

A grid state maps every cell to the cube on it or None (PDDL: ``(on ?cell air)``).  This module
writes PDDL problems from such states, plans them, and gives the same STRIPS semantics directly
on grid states (`apply`, `check_plan`) for the online loop, which replans from observed states.  The domain
itself, and which PDDL files are it whatever their spelling, is `task.grid_domain`.

A goal is either a whole configuration (a `State`: every cell and what must be on it) or a partial
one: some cells and what must be on them (cell → cube, or None for air), or a mapping cube → cell,
leaving the other cubes and cells free.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from dmptamp.errors import InputError, InvalidPlanError, NoPlanError, PDDLError
from dmptamp.task.bounds import moves_lower_bound
from dmptamp.task.closed_form import closed_form_plan
from dmptamp.task.grid_constraints import Blocked
from dmptamp.task.grid_domain import domain, grid_problem_state
from dmptamp.task.limits import no_plan
from dmptamp.task.pddl import Domain, Problem, parse_problem
from dmptamp.task.planner import CLOSED_FORM, PlanResult, Seconds, check_request, searched, solve, solve_sas
from dmptamp.task.sas import binding, encoding_for, pickplace_steps, task_sas
from dmptamp.task.strips import Action, validate_plan
from dmptamp.world.grasps import GraspRules
from dmptamp.world.grid import AIR, GridSpec, State, check_state, cube_cells, cube_order

Goal = State | dict[str, str]  # cell → cube | None, or cube → cell


def goal_conditions(grid: GridSpec, initial: State, goal: Goal) -> dict[str, str]:
    """The goal as cell → required content (a cube, or AIR), checked against the grid and `initial`.

    Bad goals are input errors: two cubes in one cell, a cube in two cells, a cube that is not on
    the grid, or a whole configuration that leaves out a cube of the initial state.
    """
    present = cube_cells(initial)
    if any(key in grid.cells for key in goal) and set(goal) != set(grid.cells):   # some cells: a partial goal
        for named_cell in goal:
            grid.index(named_cell)
        conditions = {c: AIR if content is None else str(content) for c, content in goal.items()}
        named = [c for c in conditions.values() if c != AIR]
        if len(named) != len(set(named)):
            raise InputError(f"the goal puts {sorted(c for c in named if named.count(c) > 1)[0]} on two cells")
    elif any(key in grid.cells for key in goal):  # a whole configuration
        state: State = {cell: cube for cell, cube in goal.items()}
        check_state(grid, state)
        missing = sorted(set(present) - set(cube_cells(state)), key=cube_order)
        if missing:
            raise InputError(f"the goal configuration leaves out {', '.join(missing)}; give every cube a cell, "
                             f"or give the goal as a cube → cell mapping")
        conditions = {cell: AIR if cube is None else cube for cell, cube in state.items()}
    else:
        conditions = {}
        for cube, cell in goal.items():
            if cell is None:
                raise InputError(f"the goal gives {cube} no cell; map each cube to a cell, or each cell to its content")
            grid.index(cell)
            if cell in conditions:
                raise InputError(f"the goal puts both {conditions[cell]} and {cube} on {cell}")
            conditions[cell] = cube
    strangers = sorted({c for c in conditions.values() if c != AIR} - set(present), key=cube_order)
    if strangers:
        raise InputError(f"the goal names {', '.join(strangers)}, which is not on the grid in the initial state")
    return conditions


def problem_text(grid: GridSpec, initial: State, goal: Goal, name: str | None = None) -> str:
    """A PDDL problem for the domain of Table 3.1 (layout of Table 2.2), one atom a line."""
    check_state(grid, initial)
    conditions = goal_conditions(grid, initial, goal)
    name = name or f"grid{grid.rows}x{grid.cols}"
    cubes = sorted(cube_cells(initial), key=cube_order)
    init = "\n         ".join(f"(on {cell} {cube or AIR})" for cell, cube in initial.items())
    goals = "\n              ".join(f"(on {cell} {content})" for cell, content in conditions.items())
    return (f"(define (problem {name})\n"
            f"  (:domain {domain().name})\n"
            f"  (:objects {' '.join(grid.cells)} - cell\n"
            f"            {' '.join(cubes)} - cube)\n"
            f"  (:init {init})\n"
            f"  (:goal (and {goals})))\n")


def grid_problem(grid: GridSpec, initial: State, goal: Goal, name: str | None = None) -> Problem:
    text = problem_text(grid, initial, goal, name)
    return parse_problem(text, domain(), name or f"grid{grid.rows}x{grid.cols}")


def plan_task(grid: GridSpec, initial: State, goal: Goal, planner: str = "fd", *,
              time_limit: float | None = None, encoding: str = "auto", rules: GraspRules | None = None,
              constraints: Sequence[Blocked] = ()) -> PlanResult:
    """A validated plan of pickplace actions from `initial` to `goal` (times include writing the task).

    Fast Downward gets the task in SAS form directly (`sas.task_sas`, no translator run), in the
    encoding `sas.encoding_for` chooses ("split" or Table 3.1's "pickplace" forces one); pyperplan
    gets the PDDL problem.  `rules` (`world.grasps.grasp_rules`) are the grasps' neighbour
    requirements: where they bind (`sas.binding`), every action of the plan can be grasped and
    released in some yaw, which is checked (`check_grasps`); a task no such plan solves is a
    `NoPlanError` that names the requirements.  ``fd`` on a grid larger than the thesis' 3 × 3 without
    them takes the closed form's plan (`task.closed_form`, optimal by construction), else LAMA's where it meets
    the closed-form lower bound (`task.bounds`): optimal all the same (`_without_astar`).  `constraints` are
    moves the motion layer refused
    (`task.grid_constraints`): the task is then planned in Table 3.1's pickplace encoding, which carries them.
    """
    started = time.perf_counter()
    check_request(planner, time_limit)
    rules = binding(rules)
    name = f"the {grid.rows}×{grid.cols} grid task"
    if planner == "pyperplan":
        if constraints:
            raise InputError("pyperplan plans Table 3.1's domain without the constraints from motion; use --planner "
                             "fd or fd-lama, or --feedback off")
        if rules is not None:
            raise InputError("pyperplan plans Table 3.1's domain without the grasps' requirements "
                             f"({rules.describe()}); use --planner fd or fd-lama")
        problem = grid_problem(grid, initial, goal)
        check_room(initial, goal_conditions(grid, initial, goal), name)
        return solve(domain(), problem, planner, time_limit=time_limit, started=started)
    check_state(grid, initial)
    conditions = goal_conditions(grid, initial, goal)
    check_room(initial, conditions, name)
    if rules is not None:
        name += f" at a pitch of {grid.v_x:g} × {grid.v_y:g} m ({rules.describe()})"
    if constraints:
        name += f" under {len(constraints)} constraint(s) from motion"
    result = None
    if rules is None and not constraints:
        result = _without_astar((grid.cells, initial, conditions), name, planner, (time_limit, started, encoding))
    if result is None:
        result = _plan_sas((grid.cells, initial, conditions), name, searched(planner), time_limit=time_limit,
                           started=started,
                           encoding="pickplace" if constraints else encoding, rules=rules,
                           constraints=tuple(constraints))
    check_plan(grid, initial, goal, result.actions)
    if rules is not None:
        check_grasps(rules, initial, result.actions)
    return _timed(result, started)


def plan_holding(grid: GridSpec, state: State, goal: Goal, cube: str, planner: str = "fd", *,
                 rules: GraspRules | None = None, yaw: int = 0, warm: bool = True) -> PlanResult:
    """A plan from `state` with `cube` in the hand (on no cell), e.g. while carrying it to a cell someone
    else has just taken: its first action is ``pickplace hand <cell> <cube>`` (`sas.HELD`), the rest
    Table 3.1's.  `yaw` is the index in `rules.yaws` of the grasp the hand holds it with.  The search
    takes a warm process by default (`planner.solve_sas`): this is a replan during a motion."""
    started = time.perf_counter()
    check_state(grid, state)
    rules = binding(rules)
    free = [cell for cell, content in state.items() if content is None]
    if not free:
        raise NoPlanError(f"every cell holds a cube: there is nowhere to put {cube} down")
    conditions = goal_conditions(grid, dict(state, **{free[0]: cube}), goal)   # the cube counts as present
    sas = task_sas(grid.cells, state, conditions, encoding="split", rules=rules, holding=(cube, yaw))
    result = solve_sas(sas, f"the {grid.rows}×{grid.cols} grid task with {cube} in the hand", planner,
                       started=started, warm=warm)
    actions = pickplace_steps(result.actions, holding=cube)
    first = actions[0]
    if state.get(first.target, cube) is not None:
        raise InvalidPlanError(f"'{first}' places {cube} on {first.target}, which is not empty")
    check_plan(grid, dict(state, **{first.target: cube}), goal, actions[1:])
    if rules is not None:
        check_grasps(rules, dict(state, **{first.target: cube}), actions[1:])
    return _timed(PlanResult(actions, result.planner, result.seconds), started)


def check_room(initial: State, conditions: dict[str, str], name: str) -> None:
    """NoPlanError where the goal wants more cells to hold air than the cubes leave free (A* would take seconds,
    on larger grids minutes, to prove it)."""
    cubes = sum(content is not None for content in initial.values())
    air = sum(want == AIR for want in conditions.values())
    if cubes + air > len(initial):
        raise no_plan(name, f"the goal wants {air} cells to hold air, but its {cubes} cubes leave "
                            f"{len(initial) - cubes} free")


def check_grasps(rules: GraspRules, initial: State, plan: list[Action]) -> None:
    """Every action of `plan` can be grasped at its source and released at its target in one yaw whose
    neighbour requirements hold in the state before it (InvalidPlanError otherwise)."""
    state = dict(initial)
    for step, action in enumerate(plan, start=1):
        ends = (action.source, action.target)
        if not any(all(state[c] is None for end in ends for c in rules.neighbours(end, k) if c not in ends)
                   for k in range(len(rules.yaws))):
            raise InvalidPlanError(f"step {step}: '{action}' cannot be grasped and released in any yaw "
                                   f"({rules.describe()})")
        state = apply(state, action)


THESIS_CELLS = 9   # the thesis' 3 × 3 grid: its tasks keep A* + LM-cut's own plans (the experiments' results)


def _without_astar(grid_state: tuple[list[str], State, dict[str, str]], name: str, planner: str,
                   how: tuple[float | None, float, str]) -> PlanResult | None:
    """An optimal plan without A* + LM-cut's proof, or None (A* then plans).

    For ``closed-form`` on any grid, and for ``fd`` on a grid larger than the thesis' (whose experiments keep
    A*'s own plans): the closed form's plan (`task.closed_form`), optimal by construction, its planner named so.
    Where it has none, ``fd`` on a larger grid takes LAMA's plan where its length meets the closed-form lower
    bound (`task.bounds`), which proves it optimal; ``closed-form`` goes to A* at once."""
    cells, initial, conditions = grid_state
    larger = len(cells) > THESIS_CELLS
    if planner == CLOSED_FORM or (planner == "fd" and larger):
        built = _closed_form(initial, conditions, how[1])
        if built is not None:
            return built
    if planner != "fd" or not larger:   # closed-form without its plan: A* at once, as before
        return None
    time_limit, started, encoding = how
    found = _plan_sas(grid_state, name, "fd-lama", time_limit=time_limit, started=started, encoding=encoding)
    if len(found.actions) != moves_lower_bound(initial, conditions):
        return None
    return PlanResult(found.actions, "fd", found.seconds)


def _closed_form(initial: State, conditions: dict[str, str], started: float) -> PlanResult | None:
    """The closed form's plan (`task.closed_form`), optimal by construction; None where it does not apply."""
    built = time.perf_counter()
    actions = closed_form_plan(initial, conditions)
    if actions is None:
        return None
    done = time.perf_counter()
    return PlanResult(actions, CLOSED_FORM, Seconds(built - started, done - built, done - started))


def _plan_sas(grid_state: tuple[list[str], State, dict[str, str]], name: str, planner: str, *,
              time_limit: float | None, started: float, encoding: str, rules: GraspRules | None = None,
              constraints: tuple[Blocked, ...] = ()) -> PlanResult:
    """Plan the grid task (cells, initial state, goal conditions) in its SAS encoding; an empty goal is the empty
    plan (Fast Downward's A* refuses it as unsupported)."""
    cells, initial, conditions = grid_state
    if not conditions:
        done = time.perf_counter() - started
        return PlanResult([], planner, Seconds(done, 0.0, done))
    yaws = 1 if rules is None else len(rules.yaws)
    encoding = encoding_for(len(cells), sum(c is not None for c in initial.values()), encoding, yaws)
    sas = task_sas(cells, initial, conditions, encoding=encoding, rules=rules, constraints=constraints)
    result = solve_sas(sas, name, planner, time_limit=time_limit, started=started)
    return PlanResult(pickplace_steps(result.actions, encoding=encoding), result.planner, result.seconds)


def _timed(result: PlanResult, started: float) -> PlanResult:
    """`result` with its wall time running to now (the validation included)."""
    seconds = Seconds(result.seconds.translate, result.seconds.search, time.perf_counter() - started)
    return PlanResult(result.actions, result.planner, seconds)


def solve_problem(task_domain: Domain, problem: Problem, planner: str = "fd", *, time_limit: float | None = None,
                  started: float | None = None) -> PlanResult:
    """Plan PDDL files: a problem of the grid domain (any names, same structure as Table 3.1) takes the
    SAS fast path of `plan_task` and is validated against its own domain; every other task goes
    through Fast Downward's translator (`planner.solve`)."""
    started = time.perf_counter() if started is None else started
    check_request(planner, time_limit)
    grid_state = grid_problem_state(task_domain, problem)
    if grid_state is not None:
        check_room(*grid_state[1:], str(problem.path))
    if grid_state is None or planner == "pyperplan":
        return solve(task_domain, problem, planner, time_limit=time_limit, started=started)
    result = _without_astar(grid_state, str(problem.path), planner, (time_limit, started, "auto"))
    result = result or _plan_sas(grid_state, str(problem.path), searched(planner), time_limit=time_limit,
                                 started=started, encoding="auto")
    validate_plan(task_domain, problem, result.actions)
    return _timed(result, started)


def apply(state: State, action: Action) -> State:
    """The STRIPS successor of Table 3.1 on a grid state.

    pickplace ?from ?to ?cube — pre: (on ?from ?cube), (on ?to air);
    effect: ?from holds air, ?to holds ?cube.
    """
    if action.name != "pickplace":
        raise PDDLError(f"unknown action '{action.name}' in '{action}' (the grid domain defines: pickplace)")
    source, target, cube = action.source, action.target, action.cube
    if state.get(source) != cube:
        raise InvalidPlanError(f"'{action}' is not applicable: {cube} is not on {source}")
    if target not in state or state[target] is not None:
        raise InvalidPlanError(f"'{action}' is not applicable: {target} is not an empty cell")
    successor = dict(state)
    successor[source], successor[target] = None, cube
    return successor


def check_plan(grid: GridSpec, initial: State, goal: Goal, plan: list[Action]) -> State:
    """Run `plan` from `initial` with `apply`; return the final state if it meets `goal`, else raise."""
    conditions = goal_conditions(grid, initial, goal)
    state = dict(initial)
    for step, action in enumerate(plan, start=1):
        try:
            state = apply(state, action)
        except InvalidPlanError as exc:
            raise InvalidPlanError(f"step {step}: {exc}") from None
    unmet = [(cell, content) for cell, content in conditions.items() if (state[cell] or AIR) != content]
    if unmet:
        raise InvalidPlanError(f"the plan ends after {len(plan)} step(s) without reaching the goal: "
                               f"(on {unmet[0][0]} {unmet[0][1]}) does not hold")
    return state


def min_moves(initial: State, goal: State) -> int:
    """Length of a shortest plan between two configurations of the same cubes with a free cell.

    Let M be the number of cubes off their goal cell.  Draw an edge from each such cube's cell to
    its goal cell: every cell has at most one edge out and one in, so the edges form disjoint
    paths and cycles.  A path is undone with one move per cube, starting at its free end; a cycle
    of k cubes needs k + 1 (one cube first parks on a free cell), and no plan does better, since
    the first cube of a cycle to move cannot go to its goal cell.  Hence M + (number of cycles):
    `task.bounds.moves_lower_bound`, which partial goals share.
    """
    here, there = cube_cells(initial), cube_cells(goal)
    if set(here) != set(there):
        raise InputError("min_moves compares two configurations of the same cubes")
    if None not in initial.values() and here != there:
        raise NoPlanError("every cell is full: no cube can move")
    return moves_lower_bound(initial, {cell: AIR if cube is None else cube for cell, cube in goal.items()})


def check_problem(domain: Domain, problem: Problem) -> None:
    """For domains that use the thesis' encoding (``on`` of a cell and its content, constant ``air``):
    no cell holds two things and no cube is on two cells, in the initial state or in the goal."""
    if len(domain.predicates.get("on", ())) != 2 or AIR not in domain.constants:
        return
    for part, lines in (("initial state", problem.init_lines), ("goal", problem.goal_lines)):
        holds: dict[str, str] = {}
        where: dict[str, str] = {}
        for atom in sorted((a for a in lines if a[0] == "on"), key=lines.__getitem__):
            _, cell, content = atom
            line = f"{problem.path}:{lines[atom]}"
            if holds.setdefault(cell, content) != content:
                raise PDDLError(f"{line}: the {part} puts both {holds[cell]} and {content} on {cell}; "
                                f"a cell holds one cube or air")
            if content != AIR and where.setdefault(content, cell) != cell:
                raise PDDLError(f"{line}: the {part} puts {content} on both {where[content]} and {cell}")
