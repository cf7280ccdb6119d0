"""pyperplan, the pure-Python fallback: A* with its own LM-cut heuristic (optimal, as "fd").  pyperplan
(2.1) reads plain STRIPS only, so a task with a negative precondition or goal, or an (in)equality, is
refused before it reaches pyperplan (whose parser would raise)."""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Iterator

from dmptamp.errors import InputError
from dmptamp.task.limits import Deadline, no_plan
from dmptamp.task.pddl import Domain, Problem
from dmptamp.task.pddl_syntax import EQUALITY, Atom, literal_text
from dmptamp.task.strips import Action


@contextlib.contextmanager
def _quiet_logging() -> Iterator[None]:
    """pyperplan logs through the root logger (and installs a handler on first use): mute and undo both."""
    handlers = list(logging.root.handlers)
    disabled = logging.root.manager.disable
    logging.disable(logging.CRITICAL)
    try:
        yield
    finally:
        logging.disable(disabled)
        logging.root.handlers[:] = handlers


def pyperplan_unsupported(domain: Domain, problem: Problem) -> str | None:
    """Where the task uses what pyperplan cannot read: "FILE, action 'turn_to': (not (= ?d_new ?d_prev))".

    pyperplan 2.1's parser takes preconditions and goals as conjunctions of atoms: it raises
    SemanticError on (not …) ("unknown predicate not") and (= …) ("unknown predicate =").
    """
    def beyond_strips(negative: tuple[Atom, ...], equal: tuple[tuple[str, str], ...],
                      distinct: tuple[tuple[str, str], ...]) -> list[tuple[bool, Atom]]:
        return [*((False, atom) for atom in negative), *((True, (EQUALITY, *pair)) for pair in equal),
                *((False, (EQUALITY, *pair)) for pair in distinct)]

    for schema in domain.actions.values():
        literals = beyond_strips(schema.negative_precondition, schema.equal, schema.distinct)
        if literals:
            return f"{domain.path}, action '{schema.name}': {literal_text(*literals[0])}"
    goal = beyond_strips(problem.goal_negative, problem.goal_equal, problem.goal_distinct)
    return f"{problem.path}, goal: {literal_text(*goal[0])}" if goal else None


def pyperplan(domain: Domain, problem: Problem, deadline: Deadline) -> tuple[list[Action], float, float]:
    unsupported = pyperplan_unsupported(domain, problem)
    if unsupported is not None:
        raise InputError(f"pyperplan does not read negative preconditions or equality ({unsupported}); "
                         "use --planner fd or fd-lama")
    from pyperplan import grounding
    from pyperplan.heuristics.lm_cut import LmCutHeuristic
    from pyperplan.pddl.parser import Parser
    from pyperplan.search import astar_search

    with _quiet_logging():
        parser = Parser(None)
        parser.domInput, parser.probInput = domain.text, problem.text
        task = grounding.ground(parser.parse_problem(parser.parse_domain(read_from_file=False), read_from_file=False))
        translated = time.perf_counter()
        deadline.remaining()
        lm_cut = LmCutHeuristic(task)

        def heuristic(node: object) -> float:  # A* calls it for every generated node
            deadline.remaining()
            value: float = lm_cut(node)
            return value

        plan = astar_search(task, heuristic)
        search = time.perf_counter() - translated
    if plan is None:
        raise no_plan(str(problem.path), "pyperplan's A* search exhausted the reachable states")
    return [Action.parse(op.name) for op in plan], translated, search
