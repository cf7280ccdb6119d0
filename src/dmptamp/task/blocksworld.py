"""The competitions' blocks world: its problem files read as stacking tasks, its plans checked in its terms.

A problem of the IPC blocks world (2000; the 4-operator domain ``pick-up``, ``put-down``, ``stack``,
``unstack`` of ``blocksworld.pddl``) names blocks, which blocks stand on the table (``ontable``, or
``on-table``), which on which (``on``), and a goal of ``on`` and ``ontable`` facts.  Names may be in
any case (the competitions write them in upper case); a typed variant's ``- block`` in ``:objects`` is
read as untyped.  Its table has no places: the task gets one free place per block, p1 … pn, laid out
row by row on the thesis' pitch (`world.stacks.row_places`), so that every block may stand on the
table at once, as in the competition; the blocks on the table take p1, p2, … in the order of
``:objects``.  (A TOML task file fixes places where a user wants them.)  A goal ``(ontable x)`` is
``On(x, TABLE)``: x on any place.

A plan of the stacking domain maps one to one onto the competition's: ``pickplace s t b`` is
``unstack b s`` (or ``pick-up b`` from a place) followed by ``stack b t`` (or ``put-down b`` onto a
place), so an optimal plan of one is optimal in the other, at twice the length; `competition_plan`
writes it, and `check_in_competition_terms` validates it against the competition's own domain.
"""

from __future__ import annotations

import functools
import re
from importlib import resources

from dmptamp.errors import InputError, PDDLError
from dmptamp.task.pddl import Domain, Problem, parse_domain, parse_problem
from dmptamp.task.sexpr import SList, read_sexpr
from dmptamp.task.strips import Action, validate_plan
from dmptamp.world.grid import TABLE
from dmptamp.world.stacks import BlockSize, On, Place, Scene, StackTask, row_places

_ALIASES = {"on-table": "ontable", "arm-empty": "handempty", "hand-empty": "handempty"}
_ALIAS = re.compile(r"(?<![\w-])(on-table|arm-empty|hand-empty)(?![\w-])", re.IGNORECASE)
_TYPED = re.compile(r"\s-\s+(block|blocks|object)(?![\w-])", re.IGNORECASE)
_MARKS = {"ontable", "on-table", "handempty", "arm-empty", "hand-empty"}


def blocksworld_domain_text() -> str:
    return resources.files("dmptamp.task").joinpath("blocksworld.pddl").read_text(encoding="utf-8")


@functools.cache
def blocksworld_domain() -> Domain:
    return parse_domain(blocksworld_domain_text(), "blocksworld.pddl")


def is_blocksworld(text: str, path: str) -> bool:
    """Whether a PDDL problem speaks of the blocks world: its ``:init`` holds ``ontable`` or ``handempty``."""
    top = read_sexpr(text, path)
    for section in top:
        if isinstance(section, SList) and section and section[0] == ":init":
            return any(isinstance(a, SList) and a and a[0] in _MARKS for a in section[1:])
    return False


def _normalised(text: str) -> str:
    """The problem with the variants' names for the table and the hand, and their types, made the domain's."""
    text = _ALIAS.sub(lambda m: _ALIASES[m.group(1).lower()], text)
    return _TYPED.sub(" ", text)


def blocksworld_problem(text: str, path: str) -> Problem:
    return parse_problem(_normalised(text), blocksworld_domain(), path)


def task_from_blocksworld(text: str, path: str = "<problem>", *, places: tuple[Place, ...] | None = None,
                          block: BlockSize | None = None) -> StackTask:
    """The problem as a stacking task (module docstring): one place per block unless `places` are given,
    every block of size `block` (default: the thesis' 0.04 m cube)."""
    problem = blocksworld_problem(text, path)
    blocks = list(problem.objects)
    if not blocks:
        raise InputError(f"{path}: the problem names no block")
    if any(a[0] == "holding" for a in problem.init):
        raise InputError(f"{path}: the initial state has a block in the hand; put it on the table or a block")
    places = places or row_places(len(blocks))
    scene = Scene(places, dict.fromkeys(blocks, block or BlockSize()))
    try:
        initial = _towers(problem, scene)
        return StackTask(scene, initial, _goal(problem), problem.name)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def _towers(problem: Problem, scene: Scene) -> dict[str, tuple[str, ...]]:
    """The initial towers: each block on the table starts one, on the next free place."""
    bottoms = [b for b in problem.objects if ("ontable", b) in problem.init]
    if len(bottoms) > len(scene.places):
        raise InputError(f"{len(bottoms)} blocks stand on the table and there are {len(scene.places)} places")
    above: dict[str, str] = {}
    for atom in problem.init:
        if atom[0] == "on":
            if atom[2] in above:
                raise InputError(f"both {above[atom[2]]} and {atom[1]} stand on {atom[2]}")
            above[atom[2]] = atom[1]
    towers = {}
    for place, bottom in zip(scene.place_names, bottoms, strict=False):
        tower = [bottom]
        while tower[-1] in above and len(tower) <= len(problem.objects):
            tower.append(above[tower[-1]])
        towers[place] = tuple(tower)
    stacked = {b for tower in towers.values() for b in tower}
    loose = [b for b in problem.objects if b not in stacked]
    if loose:
        raise InputError(f"{loose[0]} stands neither on the table nor on a tower that does (every block needs "
                         "(ontable X) or (on X Y) down to the table)")
    return towers


def _goal(problem: Problem) -> tuple[On, ...]:
    if problem.goal_negative or problem.goal_equal or problem.goal_distinct:
        raise InputError("a blocks-world goal is a conjunction of (on X Y) and (ontable X) facts")
    goal = []
    for atom in problem.goal:
        if atom[0] == "on":
            goal.append(On(atom[1], atom[2]))
        elif atom[0] == "ontable":
            goal.append(On(atom[1], TABLE))
        elif atom[0] != "handempty":   # the hand is empty at the end of every plan
            raise InputError(f"the goal ({' '.join(atom)}) is not supported; a goal is (on X Y) and (ontable X) "
                             "facts")
    return tuple(goal)


def competition_plan(task: StackTask, plan: list[Action]) -> list[Action]:
    """The plan in the competition's four operators (module docstring)."""
    steps = []
    for action in plan:
        source, target, block = action.args
        steps.append(Action("pick-up", (block,)) if task.scene.is_place(source) else
                     Action("unstack", (block, source)))
        steps.append(Action("put-down", (block,)) if task.scene.is_place(target) else
                     Action("stack", (block, target)))
    return steps


def check_in_competition_terms(text: str, path: str, task: StackTask, plan: list[Action]) -> None:
    """Validate `plan` against the competition's domain and the problem as written (PDDLError, InvalidPlanError)."""
    problem = blocksworld_problem(text, path)
    if set(problem.objects) != set(task.blocks):
        raise PDDLError(f"{path}: the problem's blocks are not the task's")
    validate_plan(blocksworld_domain(), problem, competition_plan(task, plan))
