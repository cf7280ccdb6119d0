"""Running a sweep (`experiments.sweep`): every cell's runs on one engine, then each cell's JSON and the summary.

What `dmptamp sweep` and `dmptamp.sweep` both do, in a folder `out`::

    cell-NN.json (and its journal cell-NN.json.jsonl)   each cell as `dmptamp run --json` writes it
    summary.json, summary.md                            the cells' rates with their 95 % intervals
    rates.png                                           the rates over the varied options
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dmptamp.errors import DmptampError, InputError
from dmptamp.experiments.engines.execution import Outcome, execute_all
from dmptamp.experiments.engines.journal import journal_path
from dmptamp.experiments.engines.parallel import Engine
from dmptamp.experiments.sweep import Sweep, cell_summary, rates_figure, table
from dmptamp.io import check_writable, read_text, write_json, write_text
from dmptamp.motion.policy import Policy


@dataclass
class SweepResult:
    """An executed sweep: each cell's outcome, the summary (as summary.json), its table and figure."""

    outcomes: list[Outcome]
    summary: dict[str, Any]
    table: str
    figure: Path


def run_sweep(sweep: Sweep, policy: Policy, out: str | Path, *, engine: Engine, source: str = "",
              resume: bool = False, on_run: Callable[..., None] | None = None) -> SweepResult:
    """Run `sweep` on `engine` into the folder `out` (see the module docstring); `source` names its file."""
    out = Path(out)
    if not sweep.cells:
        raise InputError(f"{source or 'the sweep'}: the sweep has no cells")
    check_writable(out / "summary.json")
    stale = sorted(p.name for p in out.glob("cell-*.json") if p.stem not in {c.name for c in sweep.cells})
    if stale:
        raise InputError(f"{out} holds {stale[0]} of another sweep (this one has {len(sweep.cells)} cells); give an "
                         "empty folder or remove it")
    other = _other_settings(out / "summary.json", sweep)
    if other:
        raise InputError(f"{out} holds the results of another sweep ({other}); give an empty folder or remove them")
    cells = [(cell.spec, journal_path(out / f"{cell.name}.json")) for cell in sweep.cells]
    outcomes = execute_all(policy, cells, engine=engine, resume=resume, on_run=on_run)
    rows = []
    for cell, outcome in zip(sweep.cells, outcomes, strict=True):
        write_json(out / f"{cell.name}.json", outcome.data)
        rows.append(cell_summary(cell, outcome.totals, outcome.data["runs"]))
    summary: dict[str, Any] = {"spec": source, "runs_per_cell": sweep.runs, "seed": sweep.seed, "vary": sweep.vary,
                               "base": sweep.base, "elapsed_s": outcomes[0].elapsed_s, "cells": rows}
    write_json(out / "summary.json", summary)
    text = table(rows)
    write_text(out / "summary.md", text + "\n")
    return SweepResult(outcomes, summary, text, rates_figure(rows, out / "rates.png"))


def _other_settings(path: Path, sweep: Sweep) -> str:
    """How an earlier summary's settings differ from `sweep`'s, in a few words ("" when they do not, or no summary is
    there)."""
    try:
        earlier = json.loads(read_text(path, "sweep summary")) if path.is_file() else None
    except (DmptampError, ValueError, RecursionError):
        return "its summary.json cannot be read"
    if not isinstance(earlier, dict):
        return "" if earlier is None else "its summary.json is no sweep's"
    ours = json.loads(json.dumps({"runs_per_cell": sweep.runs, "seed": sweep.seed, "vary": sweep.vary,
                                  "base": sweep.base}))   # as the summary holds them: lists, string keys
    differ = [k for k, v in ours.items() if earlier.get(k) != v]
    return f"its {', '.join(differ)} differ" if differ else ""

