"""Planner backends: Fast Downward (A* + LM-cut, or LAMA's first iteration) and pyperplan.

Fast Downward comes from the ``up-fast-downward`` wheel (search binary) and the
``fast-downward.translate`` package (translator).  Start-up, not search, dominates its wall time
on small tasks, so the translator runs in this process on the already-parsed s-expressions (no
interpreter start, no re-reading files) and only the search binary is a subprocess, reading the
SAS task on stdin.  pyperplan is the pure-Python fallback: A* with its own LM-cut heuristic, so
both "fd" and "pyperplan" return optimal (shortest) plans.  Fast Downward reads every requirement
of `pddl.py`; pyperplan (2.1) reads plain STRIPS only, so a task with a negative precondition or
goal, or an (in)equality, is refused before it reaches pyperplan (whose parser would raise).

Every plan is validated against the STRIPS semantics of `strips.py` before it is returned.

Times (`Seconds`): ``translate`` — from the request to the instantiated SAS task (parsing included);
``search`` — the search itself as the planner reports it (Fast Downward's "Search time");
``wall`` — everything from the request to the validated plan.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import logging
import math
import re
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from dmptamp.errors import DmptampError, InputError, NoPlanError, PDDLError, PlannerTimeout
from dmptamp.io import JSONObject
from dmptamp.task.pddl import EQUALITY, Atom, Domain, Problem, literal_text, plain
from dmptamp.task.strips import Action, validate_plan

PLANNERS = ("fd", "fd-lama", "pyperplan")

# Search options of the Fast Downward binary.  "fd-lama" is the driver's alias "lama-first"
# (driver/aliases.py of the same release): greedy search with FF and landmarks, not optimal.
SEARCH_OPTIONS = {
    "fd": ["--search", "astar(lmcut())"],
    "fd-lama": [
        "--search",
        "let(hlm, eval_modify_costs(landmark_sum(lm_factory=lm_reasonable_orders_hps(lm_rhw()),pref=false),"
        "cost_type=one),let(hff, eval_modify_costs(ff(),cost_type=one),"
        "lazy_greedy([hff,hlm],preferred=[hff,hlm],cost_type=one,reopen_closed=false)))",
    ],
}
SEARCH_UNSOLVABLE = (11, 12)  # Fast Downward exit codes: proved unsolvable / search space exhausted
SEARCH_OUT_OF_MEMORY = 22


@dataclass(frozen=True)
class Seconds:
    translate: float
    search: float
    wall: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class PlanResult:
    """A validated plan, the backend that found it and how long it took."""

    actions: list[Action]
    planner: str
    seconds: Seconds

    def to_json(self) -> JSONObject:
        """The JSON of `dmptamp plan --json` (a public interface)."""
        return {"plan": [str(a) for a in self.actions], "length": len(self.actions), "planner": self.planner,
                "seconds": self.seconds.as_dict()}


@dataclass(frozen=True)
class _Deadline:
    """The time limit of one request, counted from its start (perf_counter seconds)."""

    started: float
    limit: float | None

    def remaining(self) -> float | None:
        """Seconds left (None: no limit); raises PlannerTimeout when none are."""
        if self.limit is None:
            return None
        left = self.started + self.limit - time.perf_counter()
        if left <= 0:
            raise self.expired()
        return left

    def expired(self) -> PlannerTimeout:
        return PlannerTimeout(f"no plan found within the time limit of {self.limit:g} s; "
                              f"raise --time-limit, or use --planner fd-lama for large tasks")


def solve(domain: Domain, problem: Problem, planner: str = "fd", *, time_limit: float | None = None,
          started: float | None = None) -> PlanResult:
    """Plan for a parsed problem and validate the plan.

    `started` is the perf_counter() time at which the caller's request began (default: now), so
    that ``translate`` and ``wall`` include the caller's own preparation (reading, parsing); the
    time limit counts from there too.
    """
    started = time.perf_counter() if started is None else started
    if planner not in PLANNERS:
        raise InputError(f"unknown planner '{planner}'; choose one of {', '.join(PLANNERS)}")
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit}")
    deadline = _Deadline(started, time_limit)
    if planner == "pyperplan":
        actions, translated, search = _pyperplan(domain, problem, deadline)
    else:
        actions, translated, search = _fast_downward(domain, problem, SEARCH_OPTIONS[planner], deadline)
    validate_plan(domain, problem, actions)
    return PlanResult(actions, planner, Seconds(translated - started, search, time.perf_counter() - started))


def solve_sas(sas: str, name: str, planner: str = "fd", *, time_limit: float | None = None,
              started: float | None = None) -> PlanResult:
    """Search a task already in SAS form (see `sas.py`) with Fast Downward; the caller validates the plan."""
    started = time.perf_counter() if started is None else started
    if planner not in SEARCH_OPTIONS:
        raise InputError(f"planner '{planner}' does not read SAS tasks; choose one of {', '.join(SEARCH_OPTIONS)}")
    if time_limit is not None and not (time_limit > 0 and math.isfinite(time_limit)):
        raise InputError(f"the time limit must be a positive number of seconds, got {time_limit}")
    translated = time.perf_counter()
    actions, search = _search(sas, SEARCH_OPTIONS[planner], _Deadline(started, time_limit), name)
    return PlanResult(actions, planner, Seconds(translated - started, search, time.perf_counter() - started))


def _no_plan(name: str, why: str) -> NoPlanError:
    return NoPlanError(f"no plan exists for {name}: {why}")


# ---------------------------------------------------------------- Fast Downward

def _fast_downward(domain: Domain, problem: Problem, search_options: list[str],
                   deadline: _Deadline) -> tuple[list[Action], float, float]:
    sas = _translate(domain, problem)
    translated = time.perf_counter()
    actions, search = _search(sas, search_options, deadline, str(problem.path))
    return actions, translated, search


def _translate(domain: Domain, problem: Problem) -> str:
    """PDDL → SAS text with Fast Downward's translator, in this process.

    The translator keeps its options in a module global and reports progress with print():
    the options are set to their defaults for this call and restored after it, and its output
    is captured (it is only read to learn why a task was found unsolvable).
    """
    from fast_downward.translate import main as translator
    from fast_downward.translate import normalize, options
    from fast_downward.translate.pddl_parser import ParseError, parsing_functions

    log = io.StringIO()
    previous = options.options
    try:
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            options.set_options(["domain.pddl", "problem.pddl"])  # the defaults; no file is read
            task = parsing_functions.parse_task(plain(domain.sexpr), plain(problem.sexpr))
            normalize.normalize(task)
            sas_task = translator.pddl_to_sas(task)
    except ParseError as exc:
        raise PDDLError(f"{problem.path}: Fast Downward's translator refused the task: "
                        f"{' '.join(str(exc).split())}") from None
    finally:
        options.options = previous
    unsolvable = [line for line in log.getvalue().splitlines() if "Generating unsolvable task" in line]
    if unsolvable:
        reason = unsolvable[0].split("!")[0]
        raise _no_plan(str(problem.path), f"the goal cannot be reached from the initial state "
                                f"(Fast Downward's translator: {reason.lower()})")
    out = io.StringIO()
    sas_task.output(out)
    return out.getvalue()


def search_binary() -> Path:
    """Fast Downward's search executable inside the up-fast-downward wheel."""
    spec = importlib.util.find_spec("up_fast_downward")  # locate the wheel without importing it
    binary = None
    if spec is not None and spec.submodule_search_locations:
        binary = Path(spec.submodule_search_locations[0]) / "downward" / "builds" / "release" / "bin" / "downward"
    if binary is None or not binary.is_file():
        raise DmptampError("Fast Downward's search binary is missing; reinstall it with "
                           "'pip install up-fast-downward==1.0.0', or use --planner pyperplan")
    return binary


def _search(sas: str, search_options: list[str], deadline: _Deadline,
            name: str) -> tuple[list[Action], float]:
    """Run the search binary on the SAS task; return the plan and the search time it reports."""
    with tempfile.TemporaryDirectory(prefix="dmptamp-fd-") as tmp:
        plan_file = Path(tmp) / "plan"
        command = [str(search_binary()), *search_options, "--internal-plan-file", str(plan_file)]
        try:
            run = subprocess.run(command, input=sas, capture_output=True, text=True, cwd=tmp,
                                 timeout=deadline.remaining())
        except subprocess.TimeoutExpired:
            raise deadline.expired() from None
        except OSError as exc:
            raise DmptampError(f"cannot run Fast Downward's search binary {command[0]} ({exc.strerror}); "
                               "reinstall up-fast-downward==1.0.0, or use --planner pyperplan") from None
        if run.returncode in SEARCH_UNSOLVABLE:
            raise _no_plan(name, "Fast Downward's search proved that the goal cannot be reached")
        if run.returncode == SEARCH_OUT_OF_MEMORY:
            raise NoPlanError(f"Fast Downward ran out of memory on {name}; try --planner fd-lama")
        if run.returncode != 0:
            last = (run.stderr.strip() or run.stdout.strip() or "no output").splitlines()[-1]
            raise NoPlanError(f"Fast Downward's search failed on {name} (exit code {run.returncode}): {last}")
        if not plan_file.is_file():
            raise NoPlanError(f"Fast Downward's search ended without a plan for {name}")
        steps = [line for line in plan_file.read_text().splitlines() if line.startswith("(")]
    reported = re.search(r"Search time: ([0-9.eE+-]+)s", run.stdout)
    if reported is None:
        raise NoPlanError("Fast Downward's search log has no 'Search time' line; is the up-fast-downward wheel intact?")
    return [Action.parse(step) for step in steps], float(reported.group(1))


# ---------------------------------------------------------------- pyperplan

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


def _pyperplan(domain: Domain, problem: Problem, deadline: _Deadline) -> tuple[list[Action], float, float]:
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
        raise _no_plan(str(problem.path), "pyperplan's A* search exhausted the reachable states")
    return [Action.parse(op.name) for op in plan], translated, search

