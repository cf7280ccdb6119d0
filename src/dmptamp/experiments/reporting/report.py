"""One self-contained HTML report of a run directory: results next to the thesis, figures, video, actions.

A run directory is what `dmptamp demo` writes: ``run.json`` (`dmptamp run --json`), optionally
``train.json`` (`dmptamp train --json`), the figures in ``figures/*.png`` and the video ``*.mp4``.
Every image and the video are embedded as base64 data URIs, and the page loads nothing else, so the
one file can be mailed or opened offline.  Every PNG of ``figures/`` is shown, the known ones under
the thesis figure they correspond to, any other under its file name.
"""

from __future__ import annotations

import base64
import json
from dataclasses import dataclass
from html import escape
from pathlib import Path
from typing import Any

from dmptamp import thesis as thesis_numbers
from dmptamp.errors import InputError
from dmptamp.experiments.reporting.captions import FIGURES, VIDEOS
from dmptamp.io import UNPARSABLE, read_text, why_unparsable, write_text

STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { margin-top: 1.8em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; } td, th { padding: 3px 10px; border-bottom: 1px solid #e4e4e4; }
th { text-align: left; background: #f4f4f4; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.ok { color: #17702f; } .bad { color: #b3261e; font-weight: 600; } .muted { color: #777; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.92em; } video { max-width: 100%; border: 1px solid #ddd; }
details { margin: 0.3em 0; } summary { cursor: pointer; }
"""


@dataclass(frozen=True)
class RunDirectory:
    """What a run directory holds."""

    path: Path
    run: dict[str, Any]
    train: dict[str, Any] | None
    figures: list[Path]
    video: Path | None
    more_videos: tuple[Path, ...] = ()    # e.g. `dmptamp demo`'s dense.mp4 beside run1.mp4
    tower: dict[str, Any] | None = None    # `dmptamp demo`'s tower.json: a stacking run

    @classmethod
    def read(cls, path: str | Path) -> RunDirectory:
        path = Path(path)
        if not path.is_dir():
            raise InputError(f"{path} is not a directory (expected a run directory, as `dmptamp demo` writes)")
        run = _read_json(path / "run.json")
        if run is None:
            raise InputError(f"{path} holds no run.json: write one with `dmptamp run --json {path}/run.json`")
        if not isinstance(run.get("totals"), dict) or not isinstance(run.get("runs"), list):
            raise InputError(f"{path / 'run.json'} is not the JSON of `dmptamp run` (no totals or runs)")
        videos = sorted((p for p in path.glob("*.mp4") if _regular(p)),
                        key=lambda p: (p.stem != "run1", p.stem.startswith("arm_"), p.name))   # run 1, …, arms
        return cls(path, run, _read_json(path / "train.json"), find_figures(path), videos[0] if videos else None,
                   tuple(videos[1:]), _read_json(path / "tower.json"))


def find_figures(path: Path) -> list[Path]:
    """The PNG figures of a run directory: in ``figures/``, or in the directory itself (`run --figures DIR`).
    Links are left out (a link could embed any file of the machine in a page meant to be shared), and so
    are hidden files and anything that is not a regular file."""
    found = [p for folder in (path / "figures", path) if _own_folder(folder) for p in sorted(folder.glob("*.png"))]
    return [p for p in found if _regular(p)]


def _own_folder(folder: Path) -> bool:
    return folder.is_dir() and not folder.is_symlink()


def _regular(path: Path) -> bool:
    """A regular file that is no link and no hidden file."""
    return not path.name.startswith(".") and not path.is_symlink() and path.is_file()


def _read_json(path: Path) -> dict[str, Any] | None:
    if not path.exists():
        return None
    try:
        data = json.loads(read_text(path, "run file"))
    except UNPARSABLE as exc:
        raise InputError(f"cannot read {path}: {why_unparsable(exc)}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path} does not hold a JSON object")
    return data


def _data_uri(path: Path, mime: str) -> str:
    try:
        return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None


def _text(value: Any) -> str:
    """Any value of a run.json, as text safe in HTML (a run.json may come from anyone)."""
    return escape(str(value))


def _num(value: Any, digits: int = 2, unit: str = "") -> str:
    if value is None:
        return '<span class="muted">—</span>'
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return escape(str(value))
    text = f"{value:,}" if isinstance(value, int) else f"{value:,.{digits}f}"
    return escape(text + unit)


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f'<td class="num">{c}</td>' if i else f"<td>{c}</td>" for i, c in enumerate(r))
                   + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def summary_section(run: dict[str, Any]) -> str:
    """The experiment's totals next to the thesis' (its figures hold for 20 runs on the 3×3 grid)."""
    t, vary = run["totals"], bool(run.get("vary_sizes"))
    grid = run.get("grid", {})
    same = thesis_numbers.same_setup(t.get("runs"), grid.get("rows"), grid.get("cols"), grid.get("cubes"))
    thesis = thesis_numbers.RUN[vary] if same else {}
    labels = [("runs", "tasks (runs)"), ("actions", "pickplace actions"), ("succeeded", "succeeded"),
              ("first_attempt", "succeeded at the first attempt"), ("collisions", "collisions"),
              ("tasks_completed", "tasks completed"), ("distinct_shapes", "distinct (r_c, r_L) shapes")]
    rows = [[escape(label), _num(t.get(key)), _num(thesis.get(key))] for key, label in labels]
    rows += [
        ["hand's tracking error, worst action (mm)", _num(t.get("tracking_max_mm"), 3), _num(None)],
        ["hand's tracking error, median action (mm)", _num(t.get("tracking_median_mm"), 3), _num(None)],
        ["motion planning per action, median (ms)", _num(_scaled(t.get("motion_s_median_per_action"), 1000)),
         _num(None)],
        ["task planning, all runs (s)", _num(t.get("task_s")), _num(None)],
        ["execution in the simulator, all runs (s)", _num(t.get("exec_s"), 1), _num(None)],
        ["wall time, all runs (s)", _num(t.get("wall_s"), 1), _num(None)],
    ]
    if t.get("constraints"):
        rows.append(["constraints fed back from motion / runs with no plan that grounds",
                     f"{_text(t.get('constraints'))} / {_text(t.get('no_grounded_plan'))}", _num(None)])
    if t.get("faults_injected"):
        rows.append(["faults injected / detected / recovered",
                     " / ".join(_text(t.get(k)) for k in ("faults_injected", "faults_detected", "faults_recovered")),
                     _num(None)])
    rows += _dynamic_rows(run)
    section = "§3.5 (varying block sizes, Table 3.4)" if vary else "§3.4 (equal cubes)"
    thesis_like = same and run.get("task") is None and run.get("pitch") in (None, [0.1, 0.15])
    heading = f"Results next to the thesis, {section}" if thesis_like else "Results"
    note = "" if thesis_like else ('<p class="muted">The thesis\' numbers are for its own set-up: 20 random tasks '
                                   "on the 3×3 grid with 8 cubes at Table 3.2's pitch.</p>")
    return f"<h2>{escape(heading)}</h2>" + _table(["", "this run", "thesis"], rows) + note


def _dynamic_rows(run: dict[str, Any]) -> list[list[str]]:
    """The dynamic scenario's totals, where the run had one."""
    t = run["totals"]
    if not run.get("dynamic"):
        return []
    least = t.get("min_separation_m")
    return [["dynamic events", _num(t.get("events")), _num(None)],
            ["contacts (robot-caused)", f"{_text(t.get('contacts'))} ({_text(t.get('robot_caused_contacts'))})",
             _num(None)],
            ["least separation (mm)", _num(_scaled(least, 1000), 0), _num(None)],
            ["detours", _num(t.get("detours")), _num(None)]]


def _listed(values: Any) -> str:
    return ", ".join(_text(v) for v in values) if isinstance(values, list) else _text(values)


def settings_section(run: dict[str, Any]) -> str:
    """What the experiment ran: its task, robot, grid, pitch, grasp, planner, faults and dynamic scenario."""
    grid, faults, dynamic = run.get("grid") or {}, run.get("faults") or {}, run.get("dynamic")
    pitch = run.get("pitch") or []
    rows = [["task", _text(run.get("task") or "random tasks")], ["robot", _text(run.get("robot"))],
            ["grid", f"{_text(grid.get('rows'))} × {_text(grid.get('cols'))}, {_text(grid.get('cubes'))} cubes"
                     f"{', varying block sizes (§3.5)' if run.get('vary_sizes') else ''}"],
            ["pitch v_X × v_Y (m)", " × ".join(_text(v) for v in pitch) or _num(None)],
            ["grasp", _text(run.get("grasp", "auto"))], ["planner", _text(run.get("planner"))],
            ["faults", f"{_text(faults.get('rate', 0))} per action ({_listed(faults.get('kinds', []))})"],
            ["dynamic", "—" if not dynamic else
             f"{_listed(dynamic.get('kinds', []))} at {_text(dynamic.get('rate'))} per action, reactive "
             f"{'on' if dynamic.get('reactive') else 'off'}, detour {'on' if dynamic.get('detour') else 'off'}"],
            ["seed", _text(run.get("seed"))]]
    if run.get("policy_sha256"):
        rows.append(["policy (SHA-256)", _text(str(run["policy_sha256"])[:16]) + "…"])
    return "<h2>Settings</h2>" + _table(["", ""], rows)


def _scaled(value: Any, factor: float) -> float | None:
    return value * factor if isinstance(value, (int, float)) else None


def training_section(train: dict[str, Any]) -> str:
    """The training summary (Table 3.3, Fig. 3.4, 3.5) next to the thesis'."""
    dg, dh = train.get("d_g", {}), train.get("d_H", {})
    ours = {"pi2_seconds": train.get("pi2_seconds"), "policy_seconds": train.get("policy_seconds"),
            "total_seconds": train.get("total_seconds"), "d_g mean": _scaled(dg.get("mean"), 100),
            "d_g max": _scaled(dg.get("max"), 100), "d_H mean": _scaled(dh.get("mean"), 100),
            "d_H max": _scaled(dh.get("max"), 100), "d_H min": _scaled(dh.get("min"), 100)}
    names = {"pi2_seconds": "PI^BB optimizations (s)", "policy_seconds": "policy training, LM (s)",
             "total_seconds": "training in total (s)", "d_g mean": "goal deviation d_g, mean (%)",
             "d_g max": "goal deviation d_g, max (%)", "d_H mean": "height deviation d_H, mean (%)",
             "d_H max": "height deviation d_H, max (%)", "d_H min": "height deviation d_H, min (%)"}
    rows = [[escape(names[k]), _num(ours[k]), _num(v)] for k, v in thesis_numbers.TRAINING.items()]
    opts = train.get("optimizations", [])
    if opts:
        converged = sum(bool(o.get("converged")) for o in opts)
        rows.insert(0, ["PI^BB optimizations converged", f"{converged} / {len(opts)}", "100 / 100"])
    return ("<h2>Offline training (Table 3.3, Fig. 3.4, 3.5)</h2>" + _table(["", "this run", "thesis"], rows)
            + _demonstration(train))


def _demonstration(train: dict[str, Any]) -> str:
    """Where the policy was trained from a recorded demonstration (`train --demo`): each recording's fit."""
    demo = train.get("demonstration")
    if not isinstance(demo, dict) or not isinstance(demo.get("recordings"), list):
        return ""
    rows = [[_text(r.get("source")), _text(r.get("cut")), _num(r.get("duration_s")), _num(_scaled(r.get("length_m"),
             1000), 0), _num(r.get("lateral_max_mm")), _num(r.get("rms_mm")), _num(r.get("max_mm"))]
            for r in demo["recordings"] if isinstance(r, dict)]
    rc = train.get("rc_range") or [None]
    return ("<h3>Recorded demonstration</h3>"
            + _table(["recording", "cut by", "transfer (s)", "length (mm)", "lateral dropped (mm)", "fit RMS (mm)",
                      "fit max (mm)"], rows)
            + f'<p class="muted">The DMP learned from their mean; the policy\'s r_c starts at {_num(rc[0])}, '
              "the clearance the demonstration keeps by itself.</p>")


def figures_section(figures: list[Path]) -> str:
    known = [f for stem in FIGURES for f in figures if f.stem == stem]
    ordered = known + [f for f in figures if f not in known]
    items = "".join(f'<figure><img src="{_data_uri(f, "image/png")}" alt="{escape(f.stem)}">'
                    f"<figcaption>{escape(FIGURES.get(f.stem, f.name))}</figcaption></figure>" for f in ordered)
    return "<h2>Figures</h2>" + (items or '<p class="muted">No figures in this run directory.</p>')


def tower_section(tower: dict[str, Any]) -> str:
    """The stacking run of `tower.json`: its totals and each action's outcome (every value escaped)."""
    found = tower.get("totals")
    totals: dict[str, Any] = found if isinstance(found, dict) else {}
    rows = [[escape(k.replace("_", " ")), _text(totals.get(k))] for k in
            ("actions", "succeeded", "first_attempt", "collisions", "tasks_completed", "worst_offset_mm",
             "constraints")]
    runs = tower.get("runs")
    first = runs[0] if isinstance(runs, list) and runs and isinstance(runs[0], dict) else {}
    actions = [a for a in first.get("actions", []) if isinstance(a, dict)]
    steps = "".join(f"<li>{escape(str(a.get('action')))}: "
                    f"{'ok' if a.get('success') else escape(str(a.get('failure')))}</li>" for a in actions)
    return ("<h2>A tower (beyond the thesis' grid: stacks on free places)</h2>" + _table(["", "this run"], rows)
            + f"<ol>{steps}</ol>" + constraints_list(first))


def constraints_list(run: dict[str, Any]) -> str:
    """The constraints a run's motion fed back to the planner, as a list (every value escaped; "" for none)."""
    fed = [c for c in run.get("constraints", []) if isinstance(c, dict)] \
        if isinstance(run.get("constraints"), list) else []
    told = "".join(f"<li>no {escape(str(c.get('action')))} while {escape(' '.join(map(str, c.get('while') or [])))}"
                   f": {escape(str(c.get('reason')))}</li>" for c in fed)
    return f"<p>Constraints fed back from motion to the planner:</p><ul>{told}</ul>" if told else ""


def video_section(video: Path) -> str:
    what = VIDEOS.get(video.stem, "run 1")
    return (f"<h2>Video of {escape(what)} ({escape(video.name)})</h2>"
            f'<video controls muted playsinline src="{_data_uri(video, "video/mp4")}"></video>')


def actions_section(run: dict[str, Any]) -> str:
    """Every run's actions: outcome, the policy's situation (r_c, r_L), times and the hand's tracking."""
    parts = ["<h2>Per action</h2>"]
    for k, r in enumerate(run["runs"], start=1):
        actions = r.get("actions", [])
        ok = sum(bool(a.get("success")) for a in actions)
        status = '<span class="ok">completed</span>' if r.get("completed") else \
            f'<span class="bad">not completed: {escape(str(r.get("reason")))}</span>'
        size = r.get("cube_size", {})
        rows = []
        for i, a in enumerate(actions, start=1):
            pick, place, tracking = a.get("pick", {}), a.get("place", {}), a.get("tracking") or {}
            verdict = ('<span class="ok">ok</span>' if a.get("first_attempt") else "ok, retried") if a.get("success") \
                else f'<span class="bad">{escape(str(a.get("failure")))}</span>'
            motion = sum(m.get("motion_s") or 0.0 for m in (pick, place)) * 1000
            rows.append([f"{i}. {escape(str(a.get('action')))}", verdict,
                         f"{_num(pick.get('r_c'))}, {_num(pick.get('r_L'))}",
                         f"{_num(place.get('r_c'))}, {_num(place.get('r_L'))}",
                         _num(motion), _num(a.get("exec_s")),
                         _num(tracking.get("max_mm"), 3), _num(tracking.get("median_mm"), 3)])
        table = _table(["action", "outcome", "pick r_c, r_L", "place r_c, r_L", "motion planning (ms)",
                        "execution (s)", "tracking max (mm)", "tracking median (mm)"], rows)
        parts.append(f"<details{' open' if k == 1 else ''}><summary>run {k}: plan of {_text(r.get('plan_length'))} "
                     f"actions, {ok}/{len(actions)} succeeded, {_text(r.get('replans', 0))} replans, blocks "
                     f"{_num(size.get('L'), 3)} × {_num(size.get('H'), 3)} m, {status}</summary>{table}"
                     f"{constraints_list(r)}</details>")
    return "".join(parts)


def render_report(directory: RunDirectory) -> str:
    run = directory.run
    grid = run.get("grid", {})
    title = (f"dmptamp — {_text(run.get('robot', 'gripper'))}, seed {_text(run.get('seed'))}, "
             f"{len(run['runs'])} runs on a {_text(grid.get('rows'))}×{_text(grid.get('cols'))} grid with "
             f"{_text(grid.get('cubes'))} cubes{', varying sizes' if run.get('vary_sizes') else ''}")
    source = (f'<p class="muted">From {escape(str(directory.path))}; planner {escape(str(run.get("planner")))}. '
              "Thesis: <i>Blending Task and Motion Planning using Learning from Demonstration and Reinforcement "
              "Learning</i>.</p>")
    body = [f"<h1>{title}</h1>", source, settings_section(run), summary_section(run)]
    if directory.train is not None:
        body.append(training_section(directory.train))
    for video in (directory.video, *directory.more_videos):
        if video is not None:
            body.append(video_section(video))
    if directory.tower is not None:
        body.append(tower_section(directory.tower))
    body += [figures_section(directory.figures), actions_section(run)]
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
            f"<style>{STYLE}</style></head><body>{''.join(body)}</body></html>\n")


def render_sweep(path: Path, summary: dict[str, Any]) -> str:
    """The page of a sweep directory (`dmptamp sweep --out DIR`): its settings, every cell's rates and times
    with their intervals, and the rates figure."""
    def span(interval: Any, fmt: str) -> str:
        ok = isinstance(interval, list) and len(interval) == 2 and all(isinstance(v, (int, float)) for v in interval)
        return f"{interval[0]:{fmt}}–{interval[1]:{fmt}}" if ok else "—"

    rows = [[_text(c.get("cell")), ", ".join(f"{_text(k)} = {_text(v)}" for k, v in (c.get("settings") or {}).items()),
             _num(c.get("runs")), _num(c.get("actions")),
             f"{_num(_scaled(c.get('success_rate'), 100), 1)} % ({span(c.get('success_ci95'), '.1%')})",
             f"{_num(_scaled(c.get('completion_rate'), 100), 0)} % ({span(c.get('completion_ci95'), '.0%')})",
             _num(c.get("collisions")), f"{_text(c.get('faults_detected'))}/{_text(c.get('faults_injected'))}",
             f"{_num(c.get('seconds_per_run'))} ({span(c.get('seconds_ci95'), '.2f')})"]
            for c in summary["cells"] if isinstance(c, dict)]
    table = _table(["cell", "settings", "runs", "actions", "actions succeeded (95 % CI)", "tasks completed (95 % CI)",
                    "collisions", "faults detected", "s per run (95 % CI)"], rows)
    setting = _table(["", ""], [["sweep file", _text(summary.get("spec"))],
                                ["runs per cell", _num(summary.get("runs_per_cell"))],
                                ["seed", _text(summary.get("seed"))], ["varied", _text(summary.get("vary"))],
                                ["shared", _text(summary.get("base"))]])
    figure = path / "rates.png"
    image = (f'<figure><img src="{_data_uri(figure, "image/png")}" alt="rates"><figcaption>The rates of every cell '
             "with their 95 % intervals</figcaption></figure>") if _regular(figure) else ""
    title = f"dmptamp sweep — {len(rows)} cells"
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>'
            f"<style>{STYLE}</style></head><body><h1>{escape(title)}</h1>"
            f'<p class="muted">From {escape(str(path))}.</p><h2>Settings</h2>{setting}<h2>Cells</h2>{table}'
            f"{image}</body></html>\n")


def write_report(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write `report.html` (or `out`) for the run directory `run_dir` (or a sweep's directory), atomically.

    `out` is an HTML page (its name ends in .html or .htm): never one of the files the report reads.
    """
    if out is not None and Path(out).suffix.lower() not in (".html", ".htm"):
        raise InputError(f"the report is an HTML page: --out {out} must end in .html (the files of the run "
                         "directory are its input)")
    folder = Path(run_dir)
    if folder.is_dir() and not (folder / "run.json").exists() and (folder / "summary.json").exists():
        summary = _read_json(folder / "summary.json")
        if summary is None or not isinstance(summary.get("cells"), list):
            raise InputError(f"{folder / 'summary.json'} is not the summary of `dmptamp sweep` (no cells)")
        try:
            page = render_sweep(folder, summary)
        except (AttributeError, TypeError, KeyError, ValueError) as exc:   # a summary of some other shape
            raise InputError(f"{folder / 'summary.json'} is not the summary of `dmptamp sweep` "
                             f"({type(exc).__name__}: {exc}); rerun the sweep to recreate it") from None
        return write_text(Path(out) if out is not None else folder / "report.html", page)
    directory = RunDirectory.read(run_dir)
    try:
        html = render_report(directory)
    except (AttributeError, TypeError, KeyError, ValueError) as exc:  # a run.json of some other shape
        raise InputError(f"{directory.path / 'run.json'} is not the JSON of 'dmptamp run' ({type(exc).__name__}: "
                         f"{exc}); rerun the experiment to recreate it") from None
    return write_text(Path(out) if out is not None else directory.path / "report.html", html)
