"""pyperplan, the pure-Python fallback: A* with its own LM-cut heuristic (optimal, as "fd").  pyperplan
(2.1) reads plain STRIPS only, so a task with a negative precondition or goal, or an (in)equality, is
refused before it reaches pyperplan (whose parser would raise).

pyperplan grounds into Python sets, so which of several shortest plans it returns follows the interpreter's
string hashes, random per process unless PYTHONHASHSEED fixes them.  Unless they are PYTHONHASHSEED=0's, the
search runs in a child interpreter with PYTHONHASHSEED=0 (`python -m dmptamp.task.pyperplan_backend`, the task on its
stdin, the plan on its stdout as JSON; it dies with this process): the same task, the same plan, every run.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import subprocess
import sys
import time
from collections.abc import Iterator

from dmptamp import children
from dmptamp.errors import InputError, NoPlanError, PlannerTimeout
from dmptamp.task.limits import Deadline, no_plan
from dmptamp.task.pddl import Domain, Problem
from dmptamp.task.pddl_syntax import EQUALITY, Atom, literal_text
from dmptamp.task.strips import Action

CHILD_START_S = 5.0   # s the child may take beyond the time limit to start and answer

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
    """The plan, when its translation ended (perf_counter s) and the search's seconds."""
    unsupported = pyperplan_unsupported(domain, problem)
    if unsupported is not None:
        raise InputError(f"pyperplan does not read negative preconditions or equality ({unsupported}); "
                         "use --planner fd or fd-lama")
    if os.environ.get("PYTHONHASHSEED") != "0":
        return _in_child(domain, problem, deadline)
    return _search(domain.text, problem.text, str(problem.path), deadline)


def _in_child(domain: Domain, problem: Problem, deadline: Deadline) -> tuple[list[Action], float, float]:
    """`_search` in a child interpreter whose string hashes are fixed (module docstring)."""
    request = json.dumps({"domain": domain.text, "problem": problem.text, "name": str(problem.path),
                          "limit": deadline.remaining()})
    left = deadline.remaining()
    try:
        done = children.run(["env", "PYTHONHASHSEED=0", sys.executable, "-m", __name__], request, cwd=os.getcwd(),
                            timeout=None if left is None else left + CHILD_START_S)
    except subprocess.TimeoutExpired:
        raise deadline.expired() from None
    try:
        answer = json.loads(done.stdout)
    except json.JSONDecodeError:
        raise InputError(f"pyperplan's search ended without a plan (exit {done.returncode}): "
                         f"{done.stderr.strip()[-300:]}") from None
    if "no_plan" in answer:
        raise no_plan(str(problem.path), answer["no_plan"])
    if "timeout" in answer:
        raise deadline.expired()
    return [Action.parse(name) for name in answer["plan"]], deadline.started + answer["translate_s"], \
        answer["search_s"]


def _child() -> int:
    """The child's side: the task from stdin, the answer to stdout (`_in_child`)."""
    request = json.loads(sys.stdin.read())
    deadline = Deadline(time.perf_counter(), request["limit"])
    try:
        actions, translated, search = _search(request["domain"], request["problem"], request["name"], deadline)
    except PlannerTimeout:
        print(json.dumps({"timeout": True}))
        return 0
    except NoPlanError:
        print(json.dumps({"no_plan": "pyperplan's A* search exhausted the reachable states"}))
        return 0
    print(json.dumps({"plan": [str(a) for a in actions], "translate_s": translated - deadline.started,
                      "search_s": search}))
    return 0


def _search(domain_text: str, problem_text: str, name: str, deadline: Deadline) -> tuple[list[Action], float, float]:
    from pyperplan import grounding
    from pyperplan.heuristics.lm_cut import LmCutHeuristic
    from pyperplan.pddl.parser import Parser
    from pyperplan.search import astar_search

    with _quiet_logging():
        parser = Parser(None)
        parser.domInput, parser.probInput = domain_text, problem_text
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
        raise no_plan(name, "pyperplan's A* search exhausted the reachable states")
    return [Action.parse(op.name) for op in plan], translated, search


if __name__ == "__main__":
    sys.exit(_child())
