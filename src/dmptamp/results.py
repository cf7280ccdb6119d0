"""Results you can analyse: a run's JSON, its journal, or a sweep's folder as pandas DataFrames.

    tables = dmptamp.results.load("results/demo/run.json")   # or run.json.jsonl, or a sweep's folder
    tables.runs      # one row per run
    tables.actions   # one row per action of every run
    tables.events    # one row per anomaly, fault and dynamic event of every run (`type`: which of the three)

Every row carries `run` (its index in the experiment) and, for a sweep, `cell` (the cell's file stem, e.g.
``cell-03``) with the cell's varied options as columns; nested JSON objects become dotted columns
(``pick.r_c``, ``tracking.max_mm``), lists stay lists.  The JSON keys are those of `dmptamp run --json`
(docs/usage.md); towers' runs work the same way.  pandas is needed (`pip install pandas`, in the test extras).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

from dmptamp.errors import InputError
from dmptamp.io import JSONObject, read_text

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


def _json(path: Path) -> JSONObject:
    try:
        data = json.loads(read_text(path, "results", MAX_RESULT_BYTES))
    except json.JSONDecodeError as exc:
        raise InputError(f"results {path} is not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(data, dict) or not isinstance(data.get("runs"), list):
        raise InputError(f"results {path} is not a run's JSON of dmptamp (no list 'runs')")
    return cast(JSONObject, data)


def _journal(path: Path) -> list[JSONObject]:
    """The runs of a journal (`run --json PATH` writes PATH.jsonl as it goes), a torn last line left out."""
    lines = read_text(path, "journal", MAX_RESULT_BYTES).splitlines()
    runs: list[JSONObject] = []
    for k, line in enumerate(lines[1:], start=2):
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            if k == len(lines):
                break   # a run interrupted while written
            raise InputError(f"journal {path}, line {k}: not JSON") from None
        if not isinstance(entry, dict) or not isinstance(entry.get("run"), dict):
            raise InputError(f"journal {path}, line {k}: not a journaled run")
        runs.append({"run": entry.get("index"), **entry["run"]})
    return runs


def _runs_of(path: Path) -> list[tuple[dict[str, object], list[JSONObject]]]:
    """(the columns every row of it gets, its runs) per experiment in `path`."""
    if path.is_dir():
        cells = sorted(path.glob("cell-*.json"))
        if not cells:
            raise InputError(f"results {path} is a folder without cell-NN.json (a sweep's folder holds them)")
        summary = _summary(path)
        return [({"cell": c.stem, **summary.get(c.stem, {})}, _indexed(_json(c))) for c in cells]
    if path.name.endswith(".jsonl"):
        return [({}, _journal(path))]
    return [({}, _indexed(_json(path)))]


def _summary(folder: Path) -> dict[str, dict[str, object]]:
    """A sweep's varied options per cell, from its summary.json (nothing where it is missing)."""
    if not (folder / "summary.json").is_file():
        return {}
    cells = json.loads(read_text(folder / "summary.json", "sweep summary")).get("cells", [])
    return {str(c.get("cell")): dict(c.get("settings", {})) for c in cells if isinstance(c, dict)}


def _indexed(data: JSONObject) -> list[JSONObject]:
    runs = data["runs"]
    assert isinstance(runs, list)
    return [{"run": k, **r} for k, r in enumerate(runs) if isinstance(r, dict)]


def load(path: str | Path) -> Tables:
    """The runs, actions and events of a run's JSON, a journal (``*.jsonl``) or a sweep's folder."""
    try:
        import pandas as pd
    except ImportError:
        raise InputError("dmptamp.results needs pandas: pip install pandas") from None
    path = Path(path)
    if not path.exists():
        raise InputError(f"results {path}: no such file or folder")
    runs: list[dict[str, object]] = []
    actions: list[dict[str, object]] = []
    events: list[dict[str, object]] = []
    for columns, experiment in _runs_of(path):
        for run in experiment:
            keys = {**columns, "run": run.get("run")}
            runs.append({**keys, **{k: v for k, v in run.items() if k not in ("actions", *EVENT_LISTS)}})
            actions += [{**keys, "step": step, **a} for step, a in enumerate(_objects(run.get("actions")))]
            events += [{**keys, "type": kind, **e} for key, kind in EVENT_LISTS.items() for e in _objects(run.get(key))]
    return Tables(pd.json_normalize(runs), pd.json_normalize(actions), pd.json_normalize(events))


def _objects(value: object) -> list[dict[str, object]]:
    """The JSON objects of a list (none where `value` is no list)."""
    return [dict(v) for v in value if isinstance(v, dict)] if isinstance(value, list) else []
