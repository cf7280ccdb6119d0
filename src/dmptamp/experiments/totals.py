"""The totals of an experiment, section by section: each capability adds up its own part.

A section is two records: what it keeps of one run (e.g. `FaultCounts`, made by `of(run)`, kept in the
journal of a resumable experiment at full precision) and what it adds up to over the runs (e.g.
`FaultTotals`, made by `of(parts)`, whose fields are its keys of "totals" in `dmptamp run --json`, a
public interface).  `RunSummary` and `Totals` hold one of each per section, in the order of the JSON keys;
a section's `notes` are its lines of the command's printed summary.  A new capability adds its section
here and one field to each of `RunSummary` and `Totals`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from dmptamp.experiments.run import Run
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.tamp import ActionRecord, distinct_shapes

P = TypeVar("P")


def _read(cls: type[P], data: dict[str, Any], convert: dict[str, Any] | None = None) -> P:
    """The part `cls` of a flat run summary: its fields, each through `convert` where given."""
    names = [f.name for f in dataclasses.fields(cls)]   # type: ignore[arg-type]
    return cls(**{n: (convert or {}).get(n, lambda v: v)(data[n]) for n in names})


def _floats(values: Sequence[float]) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


# -- actions: what was executed, refused, failed; grasps by yaw -------------------------------------------

@dataclass(frozen=True)
class ActionCounts:
    actions: int
    succeeded: int
    first_attempt: int
    collisions: int
    completed: bool
    unsolvable: bool
    plan_length: int
    refused: int
    yaws: tuple[int, int]                       # executed picks with the jaws along Y, along X

    @classmethod
    def of(cls, run: Run) -> ActionCounts:
        actions = run.record.actions
        return cls(actions=len(actions), succeeded=sum(a.success for a in actions),
                   first_attempt=sum(a.first_attempt for a in actions), collisions=sum(a.collision for a in actions),
                   completed=run.record.completed, unsolvable=run.record.unsolvable,
                   plan_length=run.record.plan_length, refused=sum(a.grounded is None for a in actions),
                   yaws=yaw_counts(actions))

    @classmethod
    def read(cls, data: dict[str, Any]) -> ActionCounts:
        return _read(cls, data, {"yaws": lambda y: (int(y[0]), int(y[1]))})


@dataclass(frozen=True)
class ActionTotals:
    runs: int
    actions: int
    succeeded: int
    first_attempt: int
    collisions: int                 # actions with a forbidden contact
    tasks_completed: int
    unsolvable: int                 # tasks no plan solves (with the grasps' requirements): never attempted
    refused: int                    # actions refused before execution (out of range, or no grasp)
    failed: int                     # executed actions that failed
    yaws: dict[str, int]            # executed picks by grasp yaw: "0" (jaws along Y), "90" (along X)
    plan_length_mean: float | None  # of the first plans of the tasks attempted (None: none attempted)

    @classmethod
    def of(cls, parts: Sequence[ActionCounts]) -> ActionTotals:
        attempted = [p.plan_length for p in parts if not p.unsolvable]
        return cls(runs=len(parts), actions=sum(p.actions for p in parts), succeeded=sum(p.succeeded for p in parts),
                   first_attempt=sum(p.first_attempt for p in parts), collisions=sum(p.collisions for p in parts),
                   tasks_completed=sum(p.completed for p in parts), unsolvable=sum(p.unsolvable for p in parts),
                   refused=sum(p.refused for p in parts),
                   failed=sum(p.actions - p.succeeded - p.refused for p in parts),
                   yaws={"0": sum(p.yaws[0] for p in parts), "90": sum(p.yaws[1] for p in parts)},
                   plan_length_mean=float(np.mean(attempted)) if attempted else None)

    def notes(self, spec: ExperimentSpec) -> list[str]:
        lines = [f"  grasps ({spec.grasp}): {self.yaws['0']} with the jaws along Y, {self.yaws['90']} along X; "
                 f"{self.refused} action(s) refused, {self.failed} failed"]
        if self.unsolvable:
            lines.append(f"  {self.unsolvable} task(s) unsolvable with the grasps' requirements: reported, "
                         "never attempted")
        return lines


def yaw_counts(actions: list[ActionRecord]) -> tuple[int, int]:
    """How many executed picks grasped with the jaws along Y (yaw near 0° or 180°) and along X (near ±90°)."""
    along_x = [abs(round(a.pick.yaw_end / 90.0)) % 2 == 1 for a in actions if a.pick is not None]
    return (along_x.count(False), along_x.count(True))


# -- dynamic events (`sim.dynamic`) ----------------------------------------------------------------------

@dataclass(frozen=True)
class EventCounts:
    events: int
    contacts: int
    robot_caused: int
    min_separation: float | None
    detours: int

    @classmethod
    def of(cls, run: Run) -> EventCounts:
        separations = [e.min_separation_m for e in run.events if e.min_separation_m is not None]
        return cls(events=len(run.events), contacts=sum(e.contact for e in run.events),
                   robot_caused=sum(e.robot_caused for e in run.events),
                   min_separation=min(separations) if separations else None,
                   detours=sum(e.detours for e in run.events))

    @classmethod
    def read(cls, data: dict[str, Any]) -> EventCounts:
        data = {"detours": 0, **data}   # a journal written before detours
        return _read(cls, data, {"min_separation": lambda v: None if v is None else float(v)})


@dataclass(frozen=True)
class EventTotals:
    events: int                     # dynamic events (`sim.dynamic`)
    contacts: int                   # events in which something touched the robot or its block
    robot_caused_contacts: int      # ... while the robot was moving
    min_separation_m: float | None  # the least intruder–robot separation of all events (None: no intruder)
    detours: int                    # moves re-grounded around an intruder at rest in the way

    @classmethod
    def of(cls, parts: Sequence[EventCounts]) -> EventTotals:
        return cls(events=sum(p.events for p in parts), contacts=sum(p.contacts for p in parts),
                   robot_caused_contacts=sum(p.robot_caused for p in parts),
                   min_separation_m=min((p.min_separation for p in parts if p.min_separation is not None),
                                        default=None),
                   detours=sum(p.detours for p in parts))

    def notes(self, spec: ExperimentSpec) -> list[str]:
        scenario = spec.scenario
        if not scenario.kinds:
            return []
        least = "—" if self.min_separation_m is None else f"{self.min_separation_m * 1000:.0f} mm"
        return [f"  dynamic ({', '.join(scenario.kinds)}, {scenario.rate:g} per action, reactive "
                f"{'on' if scenario.reactive else 'off'}): {self.events} events, {self.contacts} contacts "
                f"({self.robot_caused_contacts} robot-caused), least separation {least}, {self.detours} detour(s)"]


# -- injected faults (`sim.faults`) ----------------------------------------------------------------------

@dataclass(frozen=True)
class FaultCounts:
    faults_injected: int
    faults_detected: int
    faults_recovered: int

    @classmethod
    def of(cls, run: Run) -> FaultCounts:
        assessed = run.assessed
        return cls(faults_injected=len(assessed), faults_detected=sum(f.detected for f in assessed),
                   faults_recovered=sum(f.recovered for f in assessed))

    @classmethod
    def read(cls, data: dict[str, Any]) -> FaultCounts:
        return _read(cls, data)


@dataclass(frozen=True)
class FaultTotals:
    faults_injected: int
    faults_detected: int
    faults_recovered: int

    @classmethod
    def of(cls, parts: Sequence[FaultCounts]) -> FaultTotals:
        return cls(faults_injected=sum(p.faults_injected for p in parts),
                   faults_detected=sum(p.faults_detected for p in parts),
                   faults_recovered=sum(p.faults_recovered for p in parts))

    def notes(self, spec: ExperimentSpec) -> list[str]:
        if not spec.faults.rate:
            return []
        return [f"  faults ({spec.faults.rate:g} per action: {', '.join(spec.faults.kinds)}): {self.faults_injected} "
                f"injected, {self.faults_detected} detected, {self.faults_recovered} recovered"]


# -- motion fed back to the task planner (`tamp.grid_feedback`) -------------------------------------------

@dataclass(frozen=True)
class FeedbackCounts:
    constraints: int
    feedback_iterations: int
    no_grounded_plan: int

    @classmethod
    def of(cls, run: Run) -> FeedbackCounts:
        rec = run.record
        return cls(len(rec.constraints), rec.feedback_iterations, int(rec.no_grounded_plan))

    @classmethod
    def read(cls, data: dict[str, Any]) -> FeedbackCounts:
        return cls(**{f.name: int(data.get(f.name, 0)) for f in dataclasses.fields(cls)})   # 0 in older journals


@dataclass(frozen=True)
class FeedbackTotals:
    constraints: int              # fed back from motion, all runs
    feedback_iterations: int      # rounds of feedback, all runs
    no_grounded_plan: int         # runs that ended because no plan grounds under the constraints

    @classmethod
    def of(cls, parts: Sequence[FeedbackCounts]) -> FeedbackTotals:
        return cls(*(sum(getattr(p, f.name) for p in parts) for f in dataclasses.fields(cls)))

    def notes(self, spec: ExperimentSpec) -> list[str]:
        if not self.constraints:
            return []
        ended = f"; {self.no_grounded_plan} run(s) with no plan that grounds" if self.no_grounded_plan else ""
        return [f"  fed back from motion: {self.constraints} constraint(s) in {self.feedback_iterations} "
                f"round(s){ended}"]


# -- the shapes the policy was asked for (Fig. 3.8 / 3.9) --------------------------------------------------

@dataclass(frozen=True)
class Shapes:
    shapes: tuple[tuple[float, float], ...]     # the distinct (r_c, r_L) of its motions

    @classmethod
    def of(cls, run: Run) -> Shapes:
        return cls(tuple(distinct_shapes([run.record])))

    @classmethod
    def read(cls, data: dict[str, Any]) -> Shapes:
        return cls(tuple((float(a), float(b)) for a, b in data["shapes"]))


@dataclass(frozen=True)
class ShapeTotals:
    distinct_shapes: int            # distinct (r_c, r_L) of the executed motions (Fig. 3.8 / 3.9)

    @classmethod
    def of(cls, parts: Sequence[Shapes]) -> ShapeTotals:
        return cls(len({shape for p in parts for shape in p.shapes}))


# -- wall-clock times ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Timings:
    task_s: tuple[float, ...]                   # per action
    motion_s: tuple[float, ...]                 # per executed action, pick and place together
    exec_s: tuple[float, ...]                   # per action
    seconds: float                              # the run's

    @classmethod
    def of(cls, run: Run) -> Timings:
        actions = run.record.actions
        return cls(task_s=tuple(a.task_s for a in actions),
                   motion_s=tuple(a.motion_s for a in actions if a.motion_s is not None),
                   exec_s=tuple(a.exec_s for a in actions), seconds=run.seconds)

    @classmethod
    def read(cls, data: dict[str, Any]) -> Timings:
        return _read(cls, data, {"task_s": _floats, "motion_s": _floats, "exec_s": _floats})


@dataclass(frozen=True)
class TimingTotals:
    task_s: float
    motion_s_median_per_action: float | None   # the README's older name of the next key, kept as its alias
    motion_median_per_action_s: float | None   # s, the median motion planning of an executed action
    exec_s: float
    wall_s: float

    @classmethod
    def of(cls, parts: Sequence[Timings]) -> TimingTotals:
        motion = [v for p in parts for v in p.motion_s]
        median = float(np.median(motion)) if motion else None
        return cls(task_s=sum(v for p in parts for v in p.task_s), motion_s_median_per_action=median,
                   motion_median_per_action_s=median, exec_s=sum(v for p in parts for v in p.exec_s),
                   wall_s=sum(p.seconds for p in parts))

    def notes(self, spec: ExperimentSpec) -> list[str]:
        if self.motion_median_per_action_s is None:
            return []
        return [f"  motion planning per action (median): {self.motion_median_per_action_s * 1000:.2f} ms; task "
                f"planning in total: {self.task_s:.2f} s; execution: {self.exec_s:.1f} s; wall {self.wall_s:.1f} s"]


# -- how closely the hand followed its paths -------------------------------------------------------------

@dataclass(frozen=True)
class TrackingErrors:
    tracking_max: tuple[float, ...]             # m, per executed action
    tracking_median: tuple[float, ...]          # m, per executed action

    @classmethod
    def of(cls, run: Run) -> TrackingErrors:
        tracked = [a.tracking for a in run.record.actions if a.tracking is not None]
        return cls(tuple(t.max for t in tracked), tuple(t.median for t in tracked))

    @classmethod
    def read(cls, data: dict[str, Any]) -> TrackingErrors:
        return _read(cls, data, {"tracking_max": _floats, "tracking_median": _floats})


@dataclass(frozen=True)
class TrackingTotals:
    tracking_max_mm: float | None     # the worst action's largest tracking error
    tracking_median_mm: float | None  # the median action's median tracking error

    @classmethod
    def of(cls, parts: Sequence[TrackingErrors]) -> TrackingTotals:
        maxima = [v for p in parts for v in p.tracking_max]
        medians = [v for p in parts for v in p.tracking_median]
        return cls(max(maxima) * 1000 if maxima else None, float(np.median(medians)) * 1000 if medians else None)

    def notes(self, spec: ExperimentSpec) -> list[str]:
        if self.tracking_max_mm is None or self.tracking_median_mm is None:
            return []
        return [f"  {spec.robot} tracking the DMP paths: {self.tracking_max_mm:.2f} mm at worst, "
                f"{self.tracking_median_mm:.2f} mm median"]


# -- the whole ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RunSummary:
    """What the totals need of one run, at full precision (a run's JSON rounds some of it): kept in the
    journal of a resumable experiment (`engines.journal`) beside the run's JSON, flat."""

    actions: ActionCounts
    dynamic: EventCounts
    faults: FaultCounts
    shapes: Shapes
    timing: Timings
    tracking: TrackingErrors
    feedback: FeedbackCounts

    @classmethod
    def of(cls, run: Run) -> RunSummary:
        return cls(ActionCounts.of(run), EventCounts.of(run), FaultCounts.of(run), Shapes.of(run), Timings.of(run),
                   TrackingErrors.of(run), FeedbackCounts.of(run))

    def to_json(self) -> dict[str, Any]:
        return {k: v for part in self._parts() for k, v in dataclasses.asdict(part).items()}

    @classmethod
    def from_json(cls, data: object) -> RunSummary:
        """Read back `to_json()`; ValueError for anything else."""
        keys = {f.name for part in (ActionCounts, EventCounts, FaultCounts, Shapes, Timings, TrackingErrors)
                for f in dataclasses.fields(part)}
        optional = {"detours", *(f.name for f in dataclasses.fields(FeedbackCounts))}   # not in older journals
        if not isinstance(data, dict) or set(data) - optional != keys - optional:
            raise ValueError("not a run summary")
        try:
            return cls(ActionCounts.read(data), EventCounts.read(data), FaultCounts.read(data), Shapes.read(data),
                       Timings.read(data), TrackingErrors.read(data), FeedbackCounts.read(data))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"not a run summary ({exc})") from None

    def _parts(self) -> tuple[Any, ...]:
        return (self.actions, self.dynamic, self.faults, self.shapes, self.timing, self.tracking, self.feedback)


@dataclass(frozen=True)
class Totals:
    """The totals of an experiment, as `dmptamp run --json` writes them under "totals" (sections in order)."""

    actions: ActionTotals
    dynamic: EventTotals
    faults: FaultTotals
    shapes: ShapeTotals
    timing: TimingTotals
    tracking: TrackingTotals
    feedback: FeedbackTotals

    @classmethod
    def of(cls, summaries: Sequence[RunSummary]) -> Totals:
        """The totals of the runs these summarise (in seed order: the sums are taken in that order)."""
        return cls(ActionTotals.of([s.actions for s in summaries]), EventTotals.of([s.dynamic for s in summaries]),
                   FaultTotals.of([s.faults for s in summaries]), ShapeTotals.of([s.shapes for s in summaries]),
                   TimingTotals.of([s.timing for s in summaries]), TrackingTotals.of([s.tracking for s in summaries]),
                   FeedbackTotals.of([s.feedback for s in summaries]))

    def to_json(self) -> dict[str, Any]:
        parts = (self.actions, self.dynamic, self.faults, self.shapes, self.timing, self.tracking, self.feedback)
        return {k: v for part in parts for k, v in dataclasses.asdict(part).items()}

    def notes(self, spec: ExperimentSpec) -> list[str]:
        """The sections' lines of the printed summary, below the table next to the thesis."""
        return [*self.actions.notes(spec), *self.dynamic.notes(spec), *self.faults.notes(spec),
                *self.feedback.notes(spec), *self.tracking.notes(spec), *self.timing.notes(spec)]
