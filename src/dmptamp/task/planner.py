"""The planners `PLANNERS` names, behind one call (`solve`).

They are Fast Downward (A* + LM-cut, or LAMA's first iteration; `task.fast_downward`, with spare search
processes in `task.warm`) and pyperplan (`task.pyperplan_backend`).  `CLOSED_FORM` is the grid's optimal plan
built without search (`task.closed_form`, in `task.rearrangement.plan_task`); every task it does not apply to
goes to "fd", as here.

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

import time
from dataclasses import asdict, dataclass

from dmptamp.errors import InputError
from dmptamp.io import JSONObject
from dmptamp.task.fast_downward import SEARCH_OPTIONS, WARM_SEARCH, fast_downward, run_search
from dmptamp.task.limits import Deadline
from dmptamp.task.pddl import Domain, Problem
from dmptamp.task.pyperplan_backend import pyperplan
from dmptamp.task.strips import Action, validate_plan

CLOSED_FORM = "closed-form"   # the grid's optimal plan without search (`task.closed_form`) where it applies, else "fd"
PLANNERS = ("fd", "fd-lama", "pyperplan", CLOSED_FORM)


def searched(planner: str) -> str:
    """The planner that searches for `planner` where no closed form applies: "fd" for `CLOSED_FORM`."""
    return "fd" if planner == CLOSED_FORM else planner


@dataclass(frozen=True)
class Seconds:
    """How long one plan took, in s: ``translate``, ``search`` and ``wall`` (the module docstring)."""

    translate: float
    search: float
    wall: float

    def as_dict(self) -> dict[str, float]:
        """The three times by name (s), as the plan's JSON writes them under ``seconds``."""
        return asdict(self)


@dataclass(frozen=True)
class PlanResult:
    """A validated plan, the backend that found it and how long it took."""

    actions: list[Action]
    planner: str
    seconds: Seconds

    def to_json(self) -> JSONObject:
        """The JSON of `dmptamp plan --json` (a public interface).

        Returns:
            A JSON object: ``plan`` (each action's text, in order), ``length``, ``planner`` and ``seconds``
                (``translate``, ``search`` and ``wall``, in s).
        """
        return {"plan": [str(a) for a in self.actions], "length": len(self.actions), "planner": self.planner,
                "seconds": self.seconds.as_dict()}


MAX_TIME_LIMIT = 1e6   # s: beyond what the operating system's timers take (Python's overflow near 2.2e6 s)


def check_request(planner: str, time_limit: float | None) -> None:
    """A known planner and a positive, finite time limit (or none): InputError otherwise."""
    if planner not in PLANNERS:
        raise InputError(f"unknown planner '{planner}'; choose one of {', '.join(PLANNERS)}")
    if time_limit is not None and not 0 < time_limit <= MAX_TIME_LIMIT:
        raise InputError(f"the time limit must be a positive number of seconds up to {MAX_TIME_LIMIT:,.0f} "
                         f"(11 days), got {time_limit:g}")


def solve(domain: Domain, problem: Problem, planner: str = "fd", *, time_limit: float | None = None,
          started: float | None = None, warm: bool | None = None) -> PlanResult:
    """Plan for a parsed problem and validate the plan.

    `started` is the perf_counter() time at which the caller's request began (default: now), so
    that ``translate`` and ``wall`` include the caller's own preparation (reading, parsing); the
    time limit counts from there too.  `warm`: whether Fast Downward's search takes a spare process
    (None: `WARM_SEARCH`); the plan is the same either way.
    """
    started = time.perf_counter() if started is None else started
    check_request(planner, time_limit)
    deadline, planner = Deadline(started, time_limit), searched(planner)
    if not (problem.goal or problem.goal_negative or problem.goal_equal or problem.goal_distinct):
        validate_plan(domain, problem, [])   # an empty goal holds in every state: the empty plan, from every
        done = time.perf_counter() - started   # planner alike (Fast Downward's A* refuses it as unsupported)
        return PlanResult([], planner, Seconds(done, 0.0, done))
    if planner == "pyperplan":
        actions, translated, search = pyperplan(domain, problem, deadline)
    else:
        actions, translated, search = fast_downward(domain, problem, SEARCH_OPTIONS[planner], deadline,
                                                     WARM_SEARCH if warm is None else warm)
    validate_plan(domain, problem, actions)
    return PlanResult(actions, planner, Seconds(translated - started, search, time.perf_counter() - started))


def solve_sas(sas: str, name: str, planner: str = "fd", *, time_limit: float | None = None,
              started: float | None = None, warm: bool | None = None) -> PlanResult:
    """Search a task already in SAS form (see `sas.py`) with Fast Downward; the caller validates the plan.

    `warm` as in `solve`: a spare search process (the default, `WARM_SEARCH`) or one of its own.
    """
    started, planner = time.perf_counter() if started is None else started, searched(planner)
    if planner not in SEARCH_OPTIONS:
        raise InputError(f"planner '{planner}' does not read SAS tasks; choose one of {', '.join(SEARCH_OPTIONS)}")
    check_request(planner, time_limit)
    translated = time.perf_counter()
    actions, search = run_search(sas, SEARCH_OPTIONS[planner], Deadline(started, time_limit), name,
                              WARM_SEARCH if warm is None else warm)
    return PlanResult(actions, planner, Seconds(translated - started, search, time.perf_counter() - started))
