"""What bounds a planning request: its time limit (`Deadline`), and the error of a task no plan solves."""

from __future__ import annotations

import time
from dataclasses import dataclass

from dmptamp.errors import NoPlanError, PlannerTimeout


@dataclass(frozen=True)
class Deadline:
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


def no_plan(name: str, why: str) -> NoPlanError:
    """The NoPlanError of a task `name` that no plan solves, and why."""
    return NoPlanError(f"no plan exists for {name}: {why}")
