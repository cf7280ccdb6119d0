"""Planning towers: the stacking domain (``stacking.pddl``), partial goals, and optimal plans.

The thesis' ``pickplace ?from ?to ?cube`` generalised: a block goes from its support to another
support, a support being a place on the table or a block, and both must be clear::

    pickplace ?from ?to ?block — pre: (on ?block ?from), (clear ?block), (clear ?to), ?to ≠ ?block
                                 eff: (on ?block ?to), (clear ?from), ¬(on ?block ?from), ¬(clear ?to)

A goal is any set of ``on`` facts (`world.stacks.On`), the blocks it leaves out free.  Fast Downward
gets the task in SAS form, written here (no translator run), in one of two encodings of `sas.py`'s
kind::

    pos(b)    each block: the support it stands on (a place or another block) [, or the hand]
    clear(s)  each support: nothing stands on it
    table(b)  each block the goal wants on the table (``(on b table)``: on any place)

    pickplace(s, t, b):  prevail clear(b);  pos(b): s → t,  clear(s): → true,  clear(t): true → false,
                         table(b): → whether t is a place
    goal: pos(b) = s for each (on b s), table(b) for each (on b table)

    split: a hand variable (empty, or the block it holds), and pick(s, b), place(t, b) for pickplace

B · (S − 1) · (S − 2) pickplace operators for B blocks and S supports (10 blocks on 4 places: 1,560),
2 · B · (S − 1) split ones (260).  A* + LM-cut searched the pickplace task 1.3–2× faster on random
8-block tasks on 4 places, so "auto" takes it up to `SMALL_TASK` operators, the split one above.  A
split plan alternates pick and place (one hand, an empty hand at the goal), so ``pick s b; place t
b`` is ``pickplace s t b``, and A* + LM-cut, optimal in split steps, is optimal in pickplace actions.
`plan_stacks(..., encoding="pddl")` plans the PDDL instead (Fast Downward's translator): the same
optimal lengths, the benchmark's baseline.  Constraints fed back from the motion layer
(`task.constraints`) restrict pickplace operators (copies with extra prevail conditions), so a task
with constraints keeps that encoding whatever its size.  Every plan is checked step by step
(`apply_move`, and against the constraints) before it is returned.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Sequence
from importlib import resources

from dmptamp.errors import InputError, InvalidPlanError, PDDLError
from dmptamp.task.constraints import Forbidden, encodable, holds_in, prevail_choices
from dmptamp.task.fast_downward import SEARCH_OPTIONS
from dmptamp.task.pddl import Domain, Problem, parse_domain, parse_problem
from dmptamp.task.planner import PlanResult, Seconds, searched, solve, solve_sas
from dmptamp.task.sas import pickplace_steps
from dmptamp.task.strips import Action
from dmptamp.world.grid import TABLE
from dmptamp.world.stacks import Stacks, StackTask, holds, supports

ENCODINGS = ("auto", "pickplace", "split", "pddl")
SMALL_TASK = 20_000   # ground pickplace operators up to which "auto" takes that encoding, else the split one


def stacking_domain_text() -> str:
    return resources.files("dmptamp.task").joinpath("stacking.pddl").read_text(encoding="utf-8")


@functools.cache
def stacking_domain() -> Domain:
    return parse_domain(stacking_domain_text(), "stacking.pddl")


def stacking_problem_text(task: StackTask) -> str:
    """The task as a PDDL problem of the stacking domain."""
    below = supports(task.initial)
    on_top = set(below.values())
    clear = [s for s in [*task.scene.place_names, *task.blocks] if s not in on_top]
    init = [f"(on {b} {s})" for b, s in below.items()] + [f"(clear {s})" for s in clear]
    return (f"(define (problem {task.name})\n  (:domain stacking)\n"
            f"  (:objects {' '.join(task.scene.place_names)} - place\n            {' '.join(task.blocks)} - block)\n"
            f"  (:init {' '.join(init)})\n"
            f"  (:goal (and {' '.join(map(str, task.goal))})))\n")


def stacking_problem(task: StackTask) -> Problem:
    return parse_problem(stacking_problem_text(task), stacking_domain(), task.name)


def plan_stacks(task: StackTask, planner: str = "fd", *, time_limit: float | None = None,
                encoding: str = "auto", initial: Stacks | None = None,
                constraints: Sequence[Forbidden] = ()) -> PlanResult:
    """A checked, optimal (``fd``) plan of `pickplace` actions from `initial` (default: the task's) to a
    state where every fact of the goal holds, none of them forbidden by `constraints` where it is taken
    (`task.constraints`: they need the pickplace encoding, which "auto" then takes)."""
    started, planner = time.perf_counter(), searched(planner)   # the closed form is the grid's: fd plans towers
    if encoding not in ENCODINGS:
        raise InputError(f"unknown encoding '{encoding}'; choose one of {', '.join(ENCODINGS)}")
    if planner not in SEARCH_OPTIONS:
        raise InputError(f"towers are planned by Fast Downward; choose one of {', '.join(SEARCH_OPTIONS)} "
                         f"(pyperplan reads no :equality), got '{planner}'")
    state = task.initial if initial is None else task.scene.check_stacks(initial, "state")
    if constraints and encoding not in ("auto", "pickplace"):
        raise InputError(f"constraints fed back from motion need the pickplace encoding, not '{encoding}'")
    if encoding == "pddl":
        if any(f.support == TABLE for f in task.goal):
            raise InputError(f"the PDDL encoding names places: a goal (on BLOCK {TABLE}) needs another encoding")
        start = StackTask(task.scene, state, task.goal, task.name)
        result = solve(stacking_domain(), stacking_problem(start), planner, time_limit=time_limit, started=started)
        actions = result.actions
    else:
        n, s = len(task.blocks), len(task.blocks) + len(task.scene.places)
        split = encoding == "split" or (encoding == "auto" and n * (s - 1) * (s - 2) > SMALL_TASK
                                         and not constraints)
        constraints = encodable(constraints, _supports_of(task))
        result = solve_sas(stacking_sas(task, state, split=split, constraints=constraints),
                           f"the stacking task {task.name}", planner, time_limit=time_limit, started=started)
        actions = pickplace_steps(result.actions) if split else result.actions   # the grid's pairs alike
    check_stack_plan(task, state, actions, constraints)
    seconds = Seconds(result.seconds.translate, result.seconds.search, time.perf_counter() - started)
    return PlanResult(actions, planner, seconds)


def stacking_sas(task: StackTask, state: Stacks, *, split: bool = False,
                 constraints: Sequence[Forbidden] = ()) -> str:
    """SAS text of the task from `state`: `split` in picks and places (module docstring), else one
    operator per `pickplace`, copied where `constraints` restrict it (`task.constraints`)."""
    if split and constraints:
        raise InputError("constraints fed back from motion need the pickplace encoding")
    places, blocks = task.scene.place_names, task.blocks
    supports_of = _supports_of(task)   # pos(b)'s values, then the hand
    clear_var = {s: len(blocks) + k for k, s in enumerate([*places, *blocks])}
    tabled = [f.block for f in task.goal if f.support == TABLE]
    table_var = {b: len(blocks) + len(clear_var) + k for k, b in enumerate(tabled)}
    hand = len(blocks) + len(clear_var) + len(tabled)   # the split encoding's hand variable
    out = ["begin_version", "3", "end_version", "begin_metric", "0", "end_metric", str(hand + split)]
    for v, b in enumerate(blocks):
        values = [f"Atom on({b}, {s})" for s in supports_of[b]] + ([f"Atom held({b})"] if split else [])
        out += ["begin_variable", f"var{v}", "-1", str(len(values)), *values, "end_variable"]
    for s, v in clear_var.items():
        out += ["begin_variable", f"var{v}", "-1", "2", f"NegatedAtom clear({s})", f"Atom clear({s})", "end_variable"]
    for b, v in table_var.items():
        out += ["begin_variable", f"var{v}", "-1", "2", f"NegatedAtom on-table({b})", f"Atom on-table({b})",
                "end_variable"]
    if split:
        out += ["begin_variable", f"var{hand}", "-1", str(len(blocks) + 1),
                *(f"Atom holding({b})" for b in blocks), "Atom hand-empty()", "end_variable"]
    out.append("0")
    below = supports(state)
    start = [supports_of[b].index(below[b]) for b in blocks]
    start += [int(s not in set(below.values())) for s in clear_var]
    start += [int(below[b] in state) for b in tabled]
    out += ["begin_state", *map(str, [*start, *([len(blocks)] if split else [])]), "end_state"]
    wanted = [f"{table_var[f.block]} 1" if f.support == TABLE else
              f"{blocks.index(f.block)} {supports_of[f.block].index(f.support)}" for f in task.goal]
    wanted = sorted(wanted, key=lambda w: int(w.split()[0])) + ([f"{hand} {len(blocks)}"] if split else [])
    out += ["begin_goal", str(len(wanted)), *wanted, "end_goal"]
    out += _operators(task, supports_of, clear_var, table_var, split, constraints)
    out.append("0")
    return "\n".join(out) + "\n"


def _supports_of(task: StackTask) -> dict[str, list[str]]:
    """Each block's supports: the values of its pos variable (places, then the other blocks)."""
    return {b: [*task.scene.place_names, *(o for o in task.blocks if o != b)] for b in task.blocks}


def _operators(task: StackTask, supports_of: dict[str, list[str]], clear_var: dict[str, int],
               table_var: dict[str, int], split: bool, constraints: Sequence[Forbidden] = ()) -> list[str]:
    blocks, scene = task.blocks, task.scene
    hand, empty = len(blocks) + len(clear_var) + len(table_var), len(blocks)
    position = {b: v for v, b in enumerate(blocks)}
    on_move: dict[tuple[str, str, str], list[Forbidden]] = {}
    for c in constraints:
        on_move.setdefault(c.move, []).append(c)
    ops: list[list[str]] = []
    for v, b in enumerate(blocks):
        held = len(supports_of[b])
        for k, s in enumerate(supports_of[b]):
            table = [f"0 {table_var[b]} -1 {int(scene.is_place(s))}"] if b in table_var else []
            if split:
                ops.append(["begin_operator", f"pick {s} {b}", "1", f"{clear_var[b]} 1", "3", f"0 {v} {k} {held}",
                            f"0 {clear_var[s]} -1 1", f"0 {hand} {empty} {v}", "1", "end_operator"])
                ops.append(["begin_operator", f"place {s} {b}", "0", str(3 + len(table)), f"0 {v} {held} {k}",
                            f"0 {clear_var[s]} 1 0", *table, f"0 {hand} {v} {empty}", "1", "end_operator"])
                continue
            for j, t in enumerate(supports_of[b]):
                if t == s:
                    continue
                table = [f"0 {table_var[b]} -1 {int(scene.is_place(t))}"] if b in table_var else []
                effects = [str(3 + len(table)), f"0 {v} {k} {j}", f"0 {clear_var[s]} -1 1", f"0 {clear_var[t]} 1 0",
                           *table, "1", "end_operator"]
                for extra in prevail_choices(on_move.get((s, t, b), []), position, supports_of):
                    prevail = sorted({(clear_var[b], 1), *extra})
                    ops.append(["begin_operator", f"pickplace {s} {t} {b}", str(len(prevail)),
                                *(f"{var} {value}" for var, value in prevail), *effects])
    return [str(len(ops)), *itertools.chain.from_iterable(ops)]


def apply_move(state: Stacks, action: Action, is_place: set[str] | None = None) -> Stacks:
    """The STRIPS successor of the stacking domain on stacks (module docstring)."""
    if action.name != "pickplace" or len(action.args) != 3:
        raise PDDLError(f"'{action}' is no pickplace ?from ?to ?block of the stacking domain")
    source, target, block = action.args
    where = {b: p for p, tower in state.items() for b in tower}
    below = supports(state)
    if below.get(block) != source:
        raise InvalidPlanError(f"'{action}' is not applicable: {block} is not on {source}")
    if state[where[block]][-1] != block:
        raise InvalidPlanError(f"'{action}' is not applicable: {block} is not clear")
    if target == block or target not in state and target not in where:
        raise InvalidPlanError(f"'{action}' is not applicable: {target} is no other support")
    place = target if target in state else where[target]
    if state[place] and state[place][-1] != target or (target in state and state[place]):
        raise InvalidPlanError(f"'{action}' is not applicable: {target} is not clear")
    successor = dict(state)
    successor[where[block]] = state[where[block]][:-1]
    successor[place] = (*successor[place], block)
    return successor


def check_stack_plan(task: StackTask, state: Stacks, plan: list[Action],
                     constraints: Sequence[Forbidden] = ()) -> Stacks:
    """Run `plan` from `state` with `apply_move`; the final stacks if they meet the goal and no step is one
    that `constraints` forbid where it is taken, else raise."""
    for step, action in enumerate(plan, start=1):
        broken = next((c for c in constraints if c.move == action.args and holds_in(c, state)), None)
        if broken is not None:
            raise InvalidPlanError(f"step {step}: '{action}' breaks the constraint {broken}")
        try:
            state = apply_move(state, action)
        except InvalidPlanError as exc:
            raise InvalidPlanError(f"step {step}: {exc}") from None
    unmet = [f for f in task.goal if not holds(f, state)]
    if unmet:
        raise InvalidPlanError(f"the plan ends after {len(plan)} step(s) without reaching the goal: {unmet[0]} "
                               "does not hold")
    return state

