"""The journal of a resumable experiment: a JSON-lines file whose first line names the experiment and
each further line one finished run (its index, JSON and summary), flushed and fsynced as it is written.

The first line identifies the experiment completely: every option (`ExperimentSpec.to_json`), the number
of runs, a hash of the task's content (a given task) and of the policy's.  `--resume` takes the runs of a
journal with exactly that first line and refuses any other in one line; a torn last line (a write cut by a
kill) is dropped and its run done again.  A journal without a complete first line (empty, or killed while
writing it: no newline yet) holds no run and is started afresh; a whole first line that is no header is refused.

Nothing is lost: a new journal is written beside the old one (a hidden temporary file) and replaces it
only once its first run is journaled, so a rerun that fails before that leaves the earlier journal whole.
A journal is only ever a regular file: a link or anything else at its path is refused, never followed.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from dmptamp.errors import DmptampError, InputError
from dmptamp.experiments.totals import RunSummary
from dmptamp.io import check_replaceable, read_bytes

FORMAT = "dmptamp-journal/2"
JOURNAL_BYTES = 1 << 30   # a journal dmptamp reads: at most 1 GiB (about 50,000 runs of §3.4)
Done = dict[int, tuple[dict[str, Any], RunSummary]]


def journal_path(json_path: str | Path) -> Path:
    """The journal beside `--json PATH`: PATH.jsonl."""
    path = Path(json_path)
    return path.with_name(path.name + ".jsonl")


@dataclass
class Journal:
    """An experiment's finished runs, one JSON line each, appended durably."""

    path: Path
    header: dict[str, Any]
    done: Done = field(default_factory=dict)
    _file: IO[str] | None = None
    _pending: Path | None = None     # the new journal, until its first run replaces the old one with it

    @classmethod
    def open(cls, path: Path, header: dict[str, Any], *, resume: bool) -> Journal:
        """The journal at `path` of the experiment `header` names: its runs taken back with `resume`."""
        journal = cls(path, {"format": FORMAT, **header})
        check_replaceable(path)
        if resume and path.exists():
            journal.done = _read(path, journal.header)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            if journal.done:
                journal._file = open(path, "a", encoding="utf-8")   # a regular file, checked above; closed by close()
            else:
                journal._start()
        except OSError as exc:
            raise InputError(f"cannot write the journal {path}: {exc.strerror}") from None
        return journal

    def _start(self) -> None:
        """A new journal beside the path, its first line written and fsynced."""
        fd, name = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".new", dir=self.path.parent)
        self._file, self._pending = os.fdopen(fd, "w", encoding="utf-8"), Path(name)
        self._write(self.header)

    def append(self, index: int, run: dict[str, Any], summary: RunSummary) -> None:
        self.done[index] = (run, summary)
        self._write({"index": index, "run": run, "summary": summary.to_json()})
        if self._pending is not None:   # the first run: the new journal replaces the old one
            os.replace(self._pending, self.path)
            self._pending = None

    def _write(self, line: dict[str, Any]) -> None:
        assert self._file is not None
        try:
            self._file.write(json.dumps(line) + "\n")
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            kept = len(self.done) - 1 if "index" in line else len(self.done)
            raise DmptampError(f"cannot write the journal {self.path} ({exc.strerror}); it keeps {kept} run(s): "
                               "free the space and finish with --resume") from None

    def close(self) -> None:
        if self._file is not None:
            with contextlib.suppress(OSError):   # a full disk: every line was fsynced as written, a failure said
                self._file.close()
            self._file = None
        if self._pending is not None:   # no run was journaled: the earlier journal stays as it was
            self._pending.unlink(missing_ok=True)
            self._pending = None


def _read(path: Path, header: dict[str, Any]) -> Done:
    """The runs in a journal of this experiment.  A torn last line (a write interrupted by a kill) is
    cut off, and its run done again; a bad line anywhere else is refused."""
    raw = read_bytes(path, "journal", JOURNAL_BYTES)
    lines = raw.split(b"\n")
    first = _line(lines[0])
    if first is None:
        if raw.strip() and b"\n" in raw:   # a whole first line (its newline written) that is no header
            raise InputError(f"{path} is not a dmptamp journal; remove it or run without --resume")
        return {}   # empty, or killed while writing its first line: nothing was done yet
    if first != header:
        raise InputError(f"{path} is the journal of another experiment ({_difference(first, header)}); "
                         "run without --resume to start this one afresh")
    done, good = _runs(path, lines, int(header["runs"]))
    if good != len(raw):   # cut a torn line off, or end a complete last line that lost its newline
        with open(path, "r+b") as handle:
            handle.truncate(min(good, len(raw)))
            if good > len(raw):
                handle.seek(0, os.SEEK_END)
                handle.write(b"\n")
    return done


def _line(raw: bytes) -> Any:
    """One line's JSON, or None for anything that is not (binary garbage included)."""
    try:
        return json.loads(raw)
    except (ValueError, RecursionError):   # JSONDecodeError, UnicodeDecodeError, nested too deeply
        return None


def _runs(path: Path, lines: list[bytes], runs: int) -> tuple[Done, int]:
    """The journaled runs after the first line, and the length of the good prefix (bytes)."""
    done: Done = {}
    good = len(lines[0]) + 1
    for number, line in enumerate(lines[1:], start=2):
        entry = _line(line)
        try:
            index = int(entry["index"])
            if not 0 <= index < runs:
                raise InputError(f"{path}:{number}: run index {index} is outside the experiment's {runs} runs; "
                                 "run without --resume to start afresh")
            if not isinstance(entry["run"], dict):
                raise TypeError("a run is a JSON object")
            done[index] = (entry["run"], RunSummary.from_json(entry["summary"]))
        except (KeyError, TypeError, ValueError):
            if entry is not None:   # whole JSON, but no journaled run: edited, not torn by a kill
                raise InputError(f"{path}:{number}: a line that is no journaled run; run without --resume to start "
                                 "afresh") from None
            if any(rest.strip() for rest in lines[number:]):
                raise InputError(f"{path}:{number}: a corrupt line in the middle of the journal; "
                                 "run without --resume to start afresh") from None
            break
        good += len(line) + 1
    return done, good


def _difference(found: Any, wanted: dict[str, Any]) -> str:
    """What differs between a journal's first line and this experiment's, in a few words."""
    if not isinstance(found, dict) or found.get("format") != wanted["format"]:
        return "written by another version of dmptamp" if isinstance(found, dict) else "not a journal header"
    keys = [k for k in wanted if found.get(k) != wanted[k]]
    names = {"experiment": _settings(found.get("experiment"), wanted["experiment"]), "runs": "another number of runs",
             "task_sha256": "another task", "policy_sha256": "another policy",
             "robot_sha256": "another arm model file"}
    return ", ".join(n for n in (names.get(k, k) for k in keys) if n) or "other settings"


def _settings(found: Any, wanted: Any) -> str | None:
    """The settings that differ, as 'seed 0 in the journal, 1 now' (three at most, as JSON); None when only the
    number of runs does (said apart)."""
    if not isinstance(found, dict) or not isinstance(wanted, dict):
        return "other settings"
    keys = sorted(k for k in found.keys() | wanted.keys() if found.get(k) != wanted.get(k))
    shown = [f"{k} {json.dumps(found.get(k))} in the journal, {json.dumps(wanted.get(k))} now"
             for k in keys if k != "runs"]
    if not shown:
        return None if keys else "other settings"
    return f"other settings: {'; '.join(shown[:3])}{' …' if len(shown) > 3 else ''}"
