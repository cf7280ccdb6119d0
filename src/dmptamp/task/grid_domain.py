"""The grid domain of Table 3.1 (§3): the typed ``domain.pddl`` that dmptamp writes, the thesis' untyped one, and
which PDDL files are that domain whatever their names (`is_grid_domain`), with a problem's grid read back from
them (`grid_problem_state`) for the SAS fast path of `task.rearrangement.solve_problem`."""

from __future__ import annotations

import functools
from importlib import resources

from dmptamp.task.pddl import Domain, Problem, parse_domain
from dmptamp.task.pddl_syntax import Atom
from dmptamp.world.grid import AIR, State


def domain_text() -> str:
    """The domain of Table 3.1, as shipped in ``dmptamp/task/domain.pddl``."""
    return resources.files("dmptamp.task").joinpath("domain.pddl").read_text(encoding="utf-8")


@functools.cache
def domain() -> Domain:
    return parse_domain(domain_text(), "domain.pddl")


# Table 3.1 as the thesis prints it, without types: its cells are the first arguments of `on` in a problem's init
TABLE_3_1_UNTYPED = """(define (domain table-3-1) (:requirements :strips) (:constants air) (:predicates (on ?x ?y))
  (:action pickplace :parameters (?from ?to ?cube) :precondition (and (on ?to air) (on ?from ?cube))
   :effect (and (on ?from air) (on ?to ?cube) (not (on ?to air)) (not (on ?from ?cube)))))"""


@functools.cache
def untyped_domain() -> Domain:
    return parse_domain(TABLE_3_1_UNTYPED, "Table 3.1")


def is_grid_domain(task_domain: Domain) -> bool:
    """Whether `task_domain` is Table 3.1's domain, typed as `domain.pddl` or untyped as the thesis prints it:
    the same types, constant, predicate and action, up to the domain's name and the names of the action's
    parameters."""
    return _structure(task_domain) in (_structure(domain()), _structure(untyped_domain()))


def _structure(task_domain: Domain) -> tuple[object, ...]:
    actions = []
    for name, schema in sorted(task_domain.actions.items()):
        rename = {var: f"?{k}" for k, (var, _) in enumerate(schema.parameters)}

        def terms(atoms: tuple[Atom, ...], rename: dict[str, str] = rename) -> frozenset[Atom]:
            return frozenset((a[0], *(rename.get(t, t) for t in a[1:])) for a in atoms)

        actions.append((name, tuple(t for _, t in schema.parameters), terms(schema.precondition), terms(schema.add),
                        terms(schema.delete), terms(schema.negative_precondition), schema.equal, schema.distinct))
    return (sorted(task_domain.types.items()), sorted(task_domain.constants.items()),
            sorted(task_domain.predicates.items()), actions)


def grid_problem_state(task_domain: Domain, problem: Problem) -> tuple[list[str], State, dict[str, str]] | None:
    """(cells, initial state, goal conditions) of a grid-domain problem whose initial state gives every
    cell exactly one content and whose goal names only cubes on the grid; None for anything else
    (another domain, negative or equality goals, a typed content on a cell that is no cube: pickplace cannot
    move it), which the translator then plans."""
    if not is_grid_domain(task_domain) or problem.goal_negative or problem.goal_equal or problem.goal_distinct:
        return None
    cells = [o for o, t in problem.objects.items() if t == "cell"]
    if not task_domain.types:   # untyped (Table 3.1 as printed): a cell is what something is on in the init
        firsts = {atom[1] for atom in problem.init if atom[0] == "on"}
        cells = [o for o in problem.objects if o in firsts]
    initial: dict[str, str | None] = {}
    for atom in problem.init:
        if atom[0] != "on" or atom[1] in initial:
            return None
        initial[atom[1]] = None if atom[2] == AIR else atom[2]
    conditions = {atom[1]: atom[2] for atom in problem.goal}
    placed = [c for c in initial.values() if c is not None]
    present = set(placed)
    consistent = (len(placed) == len(present) and len(conditions) == len(problem.goal)
                  and set(conditions.values()) <= present | {AIR})
    movable = not task_domain.types or all(problem.objects.get(c) == "cube" for c in present)   # others stay
    if set(initial) != set(cells) or not consistent or not set(conditions) <= set(cells) or present & set(cells) \
            or not movable:
        return None
    return cells, initial, conditions
