"""Task planning (thesis §2.1, §3): PDDL for grid rearrangement, solved by Fast Downward or pyperplan.

- `pddl`: reading and checking PDDL (STRIPS with :typing, :equality, :negative-preconditions) with
  file:line errors;
- `strips`: plan steps (`Action`), STRIPS instantiation, successor and plan validation;
- `planner`: the backends "fd" (A* + LM-cut; on grids larger than 3 × 3 the closed form's plan first), "fd-lama"
  (LAMA's first iteration), "pyperplan";
- `grid_domain`: the grid domain of Table 3.1 and which PDDL files are it, whatever their names;
- `rearrangement`: the grid task: problems from grid states, `plan_task`, `apply`,
  and `solve_problem` for PDDL files (the grid domain's on the SAS fast path of `sas`);
- `sas`: grid tasks in Fast Downward's SAS format, in the pick/place encoding;
- `files`: a user's task from a TOML file or a grid-domain PDDL problem.
"""

from dmptamp.task.grid_domain import domain, domain_text, is_grid_domain
from dmptamp.task.pddl import Domain, Problem, parse_domain, parse_problem, read_domain, read_problem
from dmptamp.task.planner import PLANNERS, PlanResult, Seconds, solve
from dmptamp.task.rearrangement import (
    apply,
    check_plan,
    check_problem,
    grid_problem,
    min_moves,
    plan_task,
    problem_text,
    solve_problem,
)
from dmptamp.task.strips import Action, validate_plan

__all__ = [
    "PLANNERS", "Action", "Domain", "PlanResult", "Problem", "Seconds", "apply", "check_plan", "check_problem",
    "domain", "domain_text", "grid_problem", "is_grid_domain", "min_moves", "parse_domain", "parse_problem",
    "plan_task", "problem_text", "read_domain", "read_problem", "solve", "solve_problem", "validate_plan",
]
