"""One run of an experiment (`Run`): its seed and world, what the online loop did, and what else happened
(faults injected, dynamic events); its JSON is a run of `dmptamp run --json`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dmptamp.sim.dynamic import Event
from dmptamp.sim.faults import Assessment, Fault, assess
from dmptamp.tamp import RunRecord
from dmptamp.world.grid import Layout


@dataclass
class Run:
    """One run of an experiment: its seed and world, what the loop did, and the faults injected."""

    seed: int
    layout: Layout
    record: RunRecord
    seconds: float
    faults: list[Fault] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    render_s: float = 0.0     # s of wall clock spent rendering it (video, viewer): not in `seconds`

    @property
    def assessed(self) -> list[Assessment]:
        """The injected faults next to what the loop saw of them."""
        return assess(self.faults, self.record.anomalies)

    def to_json(self) -> dict[str, Any]:
        loop = self.record.to_json()
        assessed = self.assessed
        return {"seed": self.seed, "initial": loop["initial"], "goal": loop["goal"],
                "cube_size": {"L": self.layout.cube.L, "H": self.layout.cube.H}, "unsolvable": loop["unsolvable"],
                "plan_length": loop["plan_length"], "replans": loop["replans"], "completed": loop["completed"],
                "reason": loop["reason"], "seconds": self.seconds, "actions": loop["actions"],
                "faults": [f.to_json() for f in assessed], "detected": sum(f.detected for f in assessed),
                "recovered": sum(f.recovered for f in assessed), "anomalies": loop["anomalies"],
                "constraints": loop["constraints"], "feedback_iterations": loop["feedback_iterations"],
                "no_grounded_plan": loop["no_grounded_plan"],
                **({"events": [e.to_json() for e in self.events]} if self.events else {}),
                **({"render_s": self.render_s} if self.render_s else {})}
