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

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from dmptamp.errors import InputError
from dmptamp.experiments.parallel import Engine, Job, Serial
from dmptamp.experiments.rearrangement import experiment_json
from dmptamp.experiments.run import Run
from dmptamp.experiments.spec import ExperimentSpec
from dmptamp.experiments.totals import RunSummary, Totals
from dmptamp.motion.policy import Policy

FORMAT = "dmptamp-journal/1"


def journal_path(json_path: str | Path) -> Path:
    """The journal beside `--json PATH`: PATH.jsonl."""
    path = Path(json_path)
    return path.with_name(path.name + ".jsonl")


@dataclass
class Journal:
    """An experiment's finished runs, one JSON line each, appended durably."""

    path: Path
    header: dict[str, Any]
    done: dict[int, tuple[dict[str, Any], RunSummary]] = field(default_factory=dict)
    _file: IO[str] | None = None

    @classmethod
    def open(cls, path: Path, header: dict[str, Any], *, resume: bool) -> Journal:
        journal = cls(path, header)
        if resume and path.exists():
            journal.done = _read(path, header)
            mode = "a"
        else:
            mode = "w"
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            journal._file = open(path, mode, encoding="utf-8")   # closed by close()
        except OSError as exc:
            raise InputError(f"cannot write the journal {path}: {exc.strerror}") from None
        if mode == "w":
            journal._write({"format": FORMAT, **header})
        return journal

    def append(self, index: int, run: dict[str, Any], summary: RunSummary) -> None:
        self.done[index] = (run, summary)
        self._write({"index": index, "run": run, "summary": summary.to_json()})

    def _write(self, line: dict[str, Any]) -> None:
        assert self._file is not None
        self._file.write(json.dumps(line) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def _read(path: Path, header: dict[str, Any]) -> dict[int, tuple[dict[str, Any], RunSummary]]:
    """The runs in a journal of this experiment.  A torn last line (a write interrupted by a kill) is
    cut off, and its run done again; a bad line anywhere else is refused."""
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    try:
        first = json.loads(lines[0])
    except json.JSONDecodeError:
        if len(lines) <= 2:   # killed while writing the header: nothing was done yet
            return {}
        raise InputError(f"{path} is not a dmptamp journal; remove it or run without --resume") from None
    if first != {"format": FORMAT, **header}:
        raise InputError(f"{path} is the journal of another experiment (other settings or number of runs); "
                         "run without --resume to start this one afresh")
    done: dict[int, tuple[dict[str, Any], RunSummary]] = {}
    good = len(lines[0]) + 1
    for number, line in enumerate(lines[1:], start=2):
        try:
            entry = json.loads(line)
            done[int(entry["index"])] = (entry["run"], RunSummary.from_json(entry["summary"]))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            if any(rest.strip() for rest in lines[number:]):
                raise InputError(f"{path}:{number}: a corrupt line in the middle of the journal; "
                                 "run without --resume to start afresh") from None
            break
        good += len(line) + 1
    if good != len(raw):   # cut a torn line off, or end a complete last line that lost its newline
        with open(path, "r+b") as handle:
            handle.truncate(min(good, len(raw)))
            if good > len(raw):
                handle.seek(0, os.SEEK_END)
                handle.write(b"\n")
    return done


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


def execute_all(policy: Policy, experiments: Sequence[tuple[ExperimentSpec, Path | None]], *,
                engine: Engine | None = None, resume: bool = False, video: str | Path | None = None,
                on_run: Callable[[int, int, Run], None] | None = None) -> list[Outcome]:
    """Several experiments (a sweep's cells), each with its journal, their runs all on one engine, so
    that the workers stay busy across experiments.  `on_run(experiment, k, run)` as each run finishes."""
    started = time.perf_counter()
    engine = engine or Serial()
    books = [Journal.open(path, {"experiment": spec.to_json(), "runs": spec.runs}, resume=resume) if path else None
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
    return [_outcome(spec, done[e], fresh[e], resumed[e], elapsed) for e, (spec, _) in enumerate(experiments)]


def _outcome(spec: ExperimentSpec, done: dict[int, tuple[dict[str, Any], RunSummary]], fresh: dict[int, Run],
             resumed: int, elapsed: float) -> Outcome:
    order = sorted(done)
    summaries = [done[k][1] for k in order]
    data = experiment_json(spec, [done[k][0] for k in order], summaries)
    data["elapsed_s"] = elapsed
    return Outcome(data, Totals.of(summaries), [fresh[k] for k in sorted(fresh)], resumed, elapsed)
