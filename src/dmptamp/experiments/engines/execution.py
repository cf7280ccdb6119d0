"""Executing an experiment so that nothing is lost: runs on any engine, each journaled as it finishes.

    seeds ← spec.run_seeds()
    journal ← PATH.jsonl (with --resume: the runs already in it, a torn last line dropped)
    for each run k not in the journal, on the engine (serial, N processes, Ray), as it finishes:
        append {index k, the run's JSON, its summary} to the journal, flushed and fsynced
    the experiment's JSON ← the runs in seed order, their totals (`rearrangement.experiment_json`)

The journal's first line names the experiment (its settings and number of runs); `--resume` on a
journal of another experiment is refused.  A run's JSON and its summary (`RunSummary`, the totals'
full-precision inputs) are all the final JSON needs, so an experiment killed at any moment and
resumed gives the same JSON as one never interrupted, the wall-clock fields aside.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dmptamp.experiments.engines.journal import Journal
from dmptamp.experiments.engines.parallel import Engine, Job, Serial
from dmptamp.experiments.rearrangement import experiment_json
from dmptamp.experiments.run import Run
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.totals import RunSummary, Totals
from dmptamp.motion.policy import Policy
from dmptamp.world.user_arms import digest, is_model_path


@dataclass
class Outcome:
    """An executed experiment: its JSON, totals, the runs executed now (typed, for figures), how many came
    from the journal, and the elapsed wall clock of the whole command (engine start-up included)."""

    data: dict[str, Any]
    totals: Totals
    fresh: list[Run]
    resumed: int
    elapsed_s: float


def execute(policy: Policy, spec: ExperimentSpec, *, engine: Engine | None = None, journal: Path | None = None,
            resume: bool = False, video: str | Path | None = None,
            on_run: Callable[[int, Run], None] | None = None) -> Outcome:
    """Run every run of `spec` not already journaled, on `engine` (default: here), as described above."""
    [outcome] = execute_all(policy, [(spec, journal)], engine=engine, resume=resume, video=video,
                            on_run=(lambda _, k, run: on_run(k, run)) if on_run else None)
    return outcome


def journal_header(spec: ExperimentSpec, policy: Policy) -> dict[str, Any]:
    """What identifies an experiment in its journal: every option, the number of runs, the task's content
    and the policy."""
    arm = {"robot_sha256": digest(spec.robot)} if is_model_path(spec.robot) else {}   # a user's arm file
    return {"experiment": spec.to_json(), "runs": spec.runs, "task_sha256": spec.source.fingerprint,
            "policy_sha256": policy.fingerprint, **arm}


def execute_all(policy: Policy, experiments: Sequence[tuple[ExperimentSpec, Path | None]], *,
                engine: Engine | None = None, resume: bool = False, video: str | Path | None = None,
                on_run: Callable[[int, int, Run], None] | None = None) -> list[Outcome]:
    """Several experiments (a sweep's cells), each with its journal, their runs all on one engine, so
    that the workers stay busy across experiments.  `on_run(experiment, k, run)` as each run finishes."""
    started = time.perf_counter()
    engine = engine or Serial()
    books = [Journal.open(path, journal_header(spec, policy), resume=resume) if path else None
             for spec, path in experiments]
    done: list[dict[int, tuple[dict[str, Any], RunSummary]]] = [dict(b.done) if b else {} for b in books]
    resumed = [len(d) for d in done]
    jobs: list[Job] = [((e, k), spec, k, seed) for e, (spec, _) in enumerate(experiments)
                       for k, seed in enumerate(spec.run_seeds()) if k not in done[e]]
    fresh: list[dict[int, Run]] = [{} for _ in experiments]
    try:
        for key, run in engine.runs(policy, jobs, video if jobs and jobs[0][2] == 0 else None):
            assert isinstance(key, tuple)   # the (experiment, index) pairs made above
            e, k = int(key[0]), int(key[1])
            entry = (run.to_json(), RunSummary.of(run))
            done[e][k], fresh[e][k] = entry, run
            book = books[e]
            if book:
                book.append(k, *entry)
            if on_run:
                on_run(e, k, run)
    finally:
        for book in books:
            if book:
                book.close()
    elapsed = time.perf_counter() - started
    return [_outcome(spec, policy, done[e], fresh[e], resumed[e], elapsed) for e, (spec, _) in enumerate(experiments)]


def _outcome(spec: ExperimentSpec, policy: Policy, done: dict[int, tuple[dict[str, Any], RunSummary]],
             fresh: dict[int, Run], resumed: int, elapsed: float) -> Outcome:
    order = sorted(done)
    summaries = [done[k][1] for k in order]
    data = experiment_json(spec, [done[k][0] for k in order], summaries)
    data["policy_sha256"], data["elapsed_s"] = policy.fingerprint, elapsed
    return Outcome(data, Totals.of(summaries), [fresh[k] for k in sorted(fresh)], resumed, elapsed)
