"""The journal of a resumable experiment: a JSON-lines file whose first line names the experiment (its
settings and number of runs) and each further line one finished run (its index, JSON and summary),
flushed and fsynced as it is written; read back with a torn last line dropped."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from dmptamp.errors import InputError
from dmptamp.experiments.totals import RunSummary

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
