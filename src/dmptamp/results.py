"""Results you can analyse: a run's JSON, its journal, or a sweep's folder as pandas DataFrames.

    tables = dmptamp.results.load("results/demo/run.json")   # or run.json.jsonl, or a sweep's folder
    tables.runs      # one row per run
    tables.actions   # one row per action of every run
    tables.events    # one row per anomaly, fault and dynamic event of every run (`type`: which of the three)

Every row carries `run` (its index in the experiment) and, for a sweep, `cell` (the cell's file stem, e.g.
``cell-03``) with the cell's varied options as columns (a record's own key of the same name is kept as
``event.cubes``, say); nested JSON objects become dotted columns
(``pick.r_c``, ``tracking.max_mm``), lists stay lists.  The JSON keys are those of `dmptamp run --json`
(docs/usage.md); towers' runs work the same way.  pandas is needed (`pip install pandas`, in the test extras).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

from dmptamp.errors import InputError
from dmptamp.io import JSONObject, read_text, why_unparsable

if TYPE_CHECKING:
    import pandas as pd

MAX_RESULT_BYTES = 1 << 30   # a run's JSON or journal: 1 GiB
EVENT_LISTS = {"anomalies": "anomaly", "faults": "fault", "events": "event"}   # a run's lists → an event's type


@dataclass
class Tables:
    """The DataFrames of `load`: `runs`, `actions`, `events` (see the module docstring)."""

    runs: pd.DataFrame
    actions: pd.DataFrame
    events: pd.DataFrame


def _parsed(text: str, what: str) -> object:
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{what} is not JSON ({exc.msg}, line {exc.lineno})") from None
    except RecursionError:
        raise InputError(f"{what} is nested deeper than any JSON of dmptamp") from None
    except ValueError as exc:   # an integer of more than 4,300 digits
        raise InputError(f"{what} is not JSON dmptamp reads ({why_unparsable(exc)})") from None


def _json(path: Path) -> JSONObject:
    data = _parsed(read_text(path, "results", MAX_RESULT_BYTES), f"results {path}")
    if not isinstance(data, dict) or not isinstance(data.get("runs"), list):
        raise InputError(f"results {path} is not a run's JSON of dmptamp (no list 'runs')")
    if not all(isinstance(r, dict) for r in data["runs"]):
        raise InputError(f"results {path}: 'runs' holds something that is not a run (a JSON object)")
    return cast(JSONObject, data)


def _journal(path: Path) -> list[JSONObject]:
    """The runs of a journal (`run --json PATH` writes PATH.jsonl as it goes), a torn last line left out."""
    lines = read_text(path, "journal", MAX_RESULT_BYTES).splitlines()
    header = _parsed(lines[0], f"journal {path}, line 1") if lines else None
    if not (isinstance(header, dict) and str(header.get("format", "")).startswith("dmptamp-journal/")):
        raise InputError(f"journal {path} does not start with a dmptamp journal's header (`run --json PATH` "
                         "writes PATH.jsonl)")
    runs: dict[object, JSONObject] = {}
    for k, line in enumerate(lines[1:], start=2):
        try:
            entry = json.loads(line)
        except (ValueError, RecursionError):   # not JSON, nested too deeply, an integer of 4,300+ digits
            if k == len(lines):
                break   # a run interrupted while written
            raise InputError(f"journal {path}, line {k}: not JSON") from None
        if not isinstance(entry, dict) or not isinstance(entry.get("run"), dict):
            raise InputError(f"journal {path}, line {k}: not a journaled run")
        if entry.get("index") in runs:
            raise InputError(f"journal {path}, line {k}: run {entry.get('index')} is in it twice")
        runs[entry.get("index")] = {"run": entry.get("index"), **entry["run"]}
    return list(runs.values())


def _runs_of(path: Path) -> list[tuple[dict[str, object], list[JSONObject]]]:
    """(the columns every row of it gets, its runs) per experiment in `path`."""
    if path.is_dir():
        summary = _summary(path)
        files = {c.stem for c in path.glob("cell-*.json")}
        if files != set(summary):
            odd = sorted(files ^ set(summary))[0]
            where = "is not in its summary.json (left from another sweep?)" if odd in files else "is missing"
            raise InputError(f"results {path}: {odd}.json {where}; load a sweep's folder as `dmptamp sweep` left it")
        return [({"cell": name, **summary[name]}, _indexed(_json(path / f"{name}.json"))) for name in sorted(summary)]
    if path.name.endswith(".jsonl"):
        return [({}, _journal(path))]
    return [({}, _indexed(_json(path)))]


def _summary(folder: Path) -> dict[str, dict[str, object]]:
    """A sweep's cells and their varied options, from its summary.json."""
    if not (folder / "summary.json").is_file():
        raise InputError(f"results {folder} is a folder without summary.json: not a sweep's folder (or one whose "
                         "sweep did not finish: run it again with resume)")
    data = _parsed(read_text(folder / "summary.json", "sweep summary"), f"sweep summary {folder / 'summary.json'}")
    cells = data.get("cells") if isinstance(data, dict) else None
    if not isinstance(cells, list) or not all(isinstance(c, dict) and isinstance(c.get("cell"), str)
                                              and isinstance(c.get("settings", {}), dict) for c in cells):
        raise InputError(f"sweep summary {folder / 'summary.json'} is not a dmptamp sweep's (no list of cells)")
    return {c["cell"]: dict(c.get("settings", {})) for c in cells}


def _indexed(data: JSONObject) -> list[JSONObject]:
    runs = data["runs"]
    assert isinstance(runs, list)
    return [{"run": k, **r} for k, r in enumerate(runs) if isinstance(r, dict)]


def load(path: str | Path) -> Tables:
    """The runs, actions and events of a run's JSON, a journal (``*.jsonl``) or a sweep's folder.

    Args:
        path: a `dmptamp run --json` file, its journal (PATH.jsonl) or a `dmptamp sweep --out` folder.

    Returns:
        `Tables` of three pandas DataFrames: `runs` (one row per run), `actions` (one per action) and
        `events` (one per fault, anomaly or dynamic event), nested keys flattened with dots.

    Raises:
        InputError: pandas is missing (the `analysis` extra), or the path holds no results.
    """
    try:
        import pandas as pd
    except ImportError:
        raise InputError("dmptamp.results needs pandas: pip install pandas") from None
    if not isinstance(path, (str, Path)):
        raise InputError(f"results.load takes a path, got {path!r:.60}")
    path = Path(path)
    if not path.exists():
        raise InputError(f"results {path}: no such file or folder")
    runs: list[dict[str, object]] = []
    actions: list[dict[str, object]] = []
    events: list[dict[str, object]] = []
    for columns, experiment in _runs_of(path):
        for run in experiment:
            keys = {**columns, "run": run.get("run")}
            runs.append(_row(keys, {k: v for k, v in run.items() if k not in ("actions", *EVENT_LISTS)}, "run"))
            steps = enumerate(_objects(run.get("actions")))
            actions += [_row({**keys, "step": step}, a, "action") for step, a in steps]
            events += [_row({**keys, "type": kind}, e, "event") for key, kind in EVENT_LISTS.items()
                       for e in _objects(run.get(key))]
    return Tables(pd.json_normalize(runs), pd.json_normalize(actions), pd.json_normalize(events))


def _row(keys: dict[str, object], record: dict[str, object], what: str) -> dict[str, object]:
    """`keys` (cell, its varied options, run, …) and `record`'s own keys.

    One of those that a key names too is kept as `what.key` (an anomaly's `cubes` beside a sweep's varied `cubes`).
    """
    return {**keys, **{(f"{what}.{k}" if k in keys and k != "run" else k): v for k, v in record.items()}}


def _objects(value: object) -> list[dict[str, object]]:
    """The JSON objects of a list (none where `value` is no list)."""
    return [dict(v) for v in value if isinstance(v, dict)] if isinstance(value, list) else []
