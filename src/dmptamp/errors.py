"""Error types.  Each carries the process exit code the CLI uses for it.

Exit codes (a public interface, documented in the README):
    0  success
    1  an action or run failed in the world (the simulator said no)
    2  bad input: options, files, values out of range
    3  no plan exists, or the planner ran out of time
"""

from __future__ import annotations


class DmptampError(Exception):
    """Base class: a one-line, user-facing message and an exit code."""

    exit_code = 2


class InputError(DmptampError):
    """Bad user input: an option, a value, a file's content."""

    exit_code = 2


class ConfigError(InputError):
    """A configuration file or override is malformed or out of range."""


class PolicyError(InputError):
    """A policy file is missing, corrupt, or does not match the settings in use."""


class OutOfRangeError(InputError):
    """A query lies outside the range a policy was trained for."""


class GraspError(OutOfRangeError):
    """No grasp yaw leaves the open hand clear of the neighbouring blocks (the action is refused).

    `in_way` names the blocks the open hand would touch (what the task planner is told, `tamp.grid_feedback`).
    """

    def __init__(self, message: str, in_way: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.in_way = in_way


class PDDLError(InputError):
    """A PDDL file cannot be parsed or refers to unknown names."""


class NoPlanError(DmptampError):
    """The task has no plan, or the planner ran out of time."""

    exit_code = 3


class PlannerTimeout(NoPlanError):
    """The planner did not finish within its time limit."""


class FeedbackEnded(NoPlanError):
    """Feedback from motion ended without a plan that grounds and without a proof that none does.

    Its round bound, or a refusal that teaches nothing new: the run ends before the hand moves, not counted as
    proven (neither `no_grounded_plan` nor unsolvable).
    """


class InvalidPlanError(NoPlanError):
    """A plan step's preconditions do not hold, or the plan ends before the goal: there is no usable plan."""


class ExecutionError(DmptampError):
    """An action failed in the world and could not be recovered."""

    exit_code = 1


class ClusterLost(ExecutionError):
    """The Ray cluster the runs execute on stopped answering while they ran; the journal keeps the finished."""
