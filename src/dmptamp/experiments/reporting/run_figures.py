"""Figures of the rearrangement experiments: thesis Fig. 3.7 (times per plan length), Fig. 3.8/3.9
(the distinct (r_c, r_L) shapes used, with counts) and one trajectory plot per action type."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from dmptamp.control.separation import SeparationMonitoring
from dmptamp.experiments.reporting.figures import save
from dmptamp.experiments.run import Run
from dmptamp.grounding import Motion
from dmptamp.sim.dynamic import Event
from dmptamp.tamp import ActionRecord
from dmptamp.task.rearrangement import apply
from dmptamp.task.strips import Action
from dmptamp.world.grasps import turned
from dmptamp.world.grid import Layout
from dmptamp.world.hands import GripperGeometry, HandGeometry
from dmptamp.world.observation import Tracking

KINDS = {"pick": "tab:blue", "place, obstacle": "tab:red", "place, free": "tab:green"}


def _kind(motion: Motion) -> str:
    if motion.kind == "pick":
        return "pick"
    return "place, obstacle" if motion.obstacles.pair is not None else "place, free"


def computation_times(runs: list[Run], path: str | Path) -> Path:
    """Fig. 3.7: task- and motion-planning seconds of each run over its plan length (log scale)."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    by_len: dict[int, list[tuple[float, float]]] = {}
    for r in runs:
        acts = r.record.actions
        task = sum(a.task_s for a in acts)
        motion = sum(a.motion_s for a in acts if a.motion_s is not None)
        by_len.setdefault(r.record.plan_length, []).append((task, motion))
    lengths = sorted(by_len)
    for i, (label, color) in enumerate((("task planning (Fast Downward)", "tab:blue"),
                                        ("motion planning (policy + DMP)", "tab:orange"))):
        xs = [n for n in lengths for _ in by_len[n]]
        ys = [v[i] for n in lengths for v in by_len[n]]
        ax.scatter(xs, ys, color=color, s=16, alpha=0.6, label=label)
        ax.plot(lengths, [np.mean([v[i] for v in by_len[n]]) for n in lengths], color=color)
    ax.set(yscale="log", xlabel="plan length (actions)", ylabel="seconds per run",
           title="Computation times per plan length (cf. Fig. 3.7)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))   # a plan has a whole number of actions
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    return save(fig, path)


def shapes_used(runs: list[Run], path: str | Path, title: str) -> Path:
    """Fig. 3.8 / 3.9: every executed (r_c, r_L), by action type, with how often it was used."""
    counts: dict[str, Counter[tuple[float, float]]] = {k: Counter() for k in KINDS}
    for r in runs:
        for a in r.record.actions:
            if a.grounded is None:
                continue
            for m in (a.grounded.pick, a.grounded.place):
                counts[_kind(m)][(round(m.r_c, 2), round(m.r_L, 2))] += 1
    fig, ax = plt.subplots(figsize=(8, 5))
    total: Counter[tuple[float, float]] = Counter()
    for kind, c in counts.items():
        if c:
            pts = np.array(list(c))
            ax.scatter(pts[:, 0], pts[:, 1], color=KINDS[kind], s=30, alpha=0.7,
                       label=f"{kind}: {sum(c.values())} motions, {len(c)} shapes")
        total.update(c)
    for (r_c, r_L), n in total.items():
        if n > 1:
            ax.annotate(str(n), (r_c, r_L), textcoords="offset points", xytext=(0, 5), ha="center", fontsize=7)
    ax.set(xlabel="r_c", ylabel="r_L", title=f"{title}: {len(total)} distinct shapes")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    return save(fig, path)


def example_trajectories(runs: list[Run], path: str | Path) -> Path:
    """One executed path of each action type, as height over distance along the move, with the blocked spans."""
    examples: dict[str, tuple[Action, Motion, Layout]] = {}
    for r in runs:
        for a in r.record.actions:
            if a.grounded is None:
                continue
            for m in (a.grounded.pick, a.grounded.place):
                examples.setdefault(_kind(m), (a.action, m, r.layout))
    fig, axes = plt.subplots(1, len(KINDS), figsize=(5 * len(KINDS), 3.8), squeeze=False, sharey=True)
    for ax, kind in zip(axes[0], KINDS, strict=False):   # one height scale: the panels compare
        if kind not in examples:
            ax.axis("off")
            continue
        action, m, layout = examples[kind]
        p = m.positions
        u = (p[-1] - p[0])[:2] / np.linalg.norm((p[-1] - p[0])[:2])
        along = (p[:, :2] - p[0, :2]) @ u
        ax.plot(along, p[:, 2], color=KINDS[kind], lw=1.5, label="TCP path")
        for s_a, s_b in m.obstacles.blocked:
            ax.axvspan(s_a, s_b, color="gray", alpha=0.25)
        ax.axhline(layout.cube.H, color="gray", ls=":", lw=1, label=f"block top Ĥ = {layout.cube.H:.3f} m")
        ax.set(xlabel="distance along the move (m)", ylabel="Z (m)",
               title=f"{kind}: r_c = {m.r_c:.2f}, r_L = {m.r_L:.2f}\n{action}")
        ax.legend(fontsize=7)
    return save(fig, path)


def _tracking(action: ActionRecord) -> Tracking:
    assert action.tracking is not None   # only executed actions are plotted
    return action.tracking


def tracking(runs: list[Run], path: str | Path) -> Path:
    """The hand against the DMP: the worst-tracked action's commanded and executed paths (a), and every
    action's largest and median deviation (b)."""
    executed = [(r, a) for r in runs for a in r.record.actions if a.tracking is not None and a.grounded is not None]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    if executed:
        _, worst = max(executed, key=lambda ra: _tracking(ra[1]).max)
        assert worst.tracking is not None and worst.grounded is not None
        for m, done, color in ((worst.grounded.pick, worst.tracking.pick, "tab:blue"),
                               (worst.grounded.place, worst.tracking.place, "tab:red")):
            p = m.positions
            u = (p[-1] - p[0])[:2] / np.linalg.norm((p[-1] - p[0])[:2])
            ax.plot((p[:, :2] - p[0, :2]) @ u, p[:, 2], color=color, lw=1, ls="--", label=f"{m.kind}: DMP")
            ax.plot((done[:, :2] - p[0, :2]) @ u, done[:, 2], color=color, lw=2, alpha=0.5, label=f"{m.kind}: executed")
        ax.set(xlabel="distance along the move (m)", ylabel="Z (m)",
               title=f"(a) worst tracked action: {worst.tracking.max * 1000:.2f} mm\n{worst.action}")
        ax.legend(fontsize=7)
        k = np.arange(1, len(executed) + 1)
        bx.plot(k, [_tracking(a).max * 1000 for _, a in executed], ".", color="tab:orange", label="largest")
        bx.plot(k, [_tracking(a).median * 1000 for _, a in executed], ".", color="tab:green", label="median")
        bx.legend(fontsize=8)
    bx.set(xlabel="action (all runs, in order)", ylabel="TCP deviation from the DMP path (mm)",
           title="(b) tracking error per action")
    bx.grid(alpha=0.3)
    return save(fig, path)


YAW_COLOURS = {0: "tab:blue", 1: "tab:orange"}   # jaws along Y, along X


def grasp_yaws(run: Run, hand: HandGeometry, path: str | Path, *, max_panels: int = 12) -> Path:
    """Top view of each executed action of one run: the blocks before it, the open hand's low parts at
    the grasp pose turned by the chosen yaw (blue: jaws along Y, orange: along X), the move to the target."""
    layout, record = run.layout, run.record
    executed = [a for a in record.actions if a.grounded is not None][:max_panels]
    cols = min(4, max(1, len(executed)))
    rows = max(1, -(-len(executed) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.1 * cols, 3.1 * rows), squeeze=False)
    state = dict(record.initial)
    height = hand.grasp_height(layout.cube)
    low = [p for p in hand.parts(None, height) if height + p.bottom < layout.cube.H]
    for ax, action in zip(axes.flat, executed, strict=False):
        _layout_panel(ax, layout, state)
        assert action.grounded is not None
        pick = action.grounded.pick
        along_x = abs(round(pick.yaw_end / 90.0)) % 2
        g = pick.positions[-1]
        for part in (turned(p, pick.yaw_end) for p in low):
            ax.add_patch(Rectangle((g[0] + part.centre[0] - part.half[0], g[1] + part.centre[1] - part.half[1]),
                                       2 * part.half[0], 2 * part.half[1], color=YAW_COLOURS[along_x], alpha=0.8))
        t = action.grounded.place.positions[-1]
        ax.annotate("", xy=(t[0], t[1]), xytext=(g[0], g[1]), arrowprops={"arrowstyle": "->", "color": "k"})
        failed = "" if action.success else " (failed)"
        ax.set_title(f"{action.action.cube}: yaw {abs(round(pick.yaw_end)) % 180:.0f}°{failed}", fontsize=8)
        if action.success and action.action.source in state:
            state = apply(state, action.action)
    for ax in axes.flat[len(executed):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("X (m)", fontsize=7)
    for ax in axes[:, 0]:
        ax.set_ylabel("Y (m)", fontsize=7)
    keys = [Rectangle((0, 0), 1, 1, color=YAW_COLOURS[0], alpha=0.8), Rectangle((0, 0), 1, 1, color=YAW_COLOURS[1],
                                                                                 alpha=0.8),
            Rectangle((0, 0), 1, 1, color="0.6")]
    fig.legend(keys, ["open hand's fingers, jaws along Y (0°)", "jaws along X (90°)", "a block (its number)"],
               loc="lower center", ncol=3, fontsize=8, bbox_to_anchor=(0.5, -0.02))
    fig.suptitle(f"grasp yaw per pick (the arrow: to the target), pitch {layout.grid.v_x:g} × {layout.grid.v_y:g} m "
                 f"({hand.name})", fontsize=10)
    return save(fig, path)


def _layout_panel(ax: Axes, layout: Layout, state: dict[str, str | None]) -> None:
    L = layout.cube.L
    for cell, cube in state.items():
        x, y = layout.xy(cell)
        ax.add_patch(Rectangle((x - 0.025, y - 0.025), 0.05, 0.05, fill=False, ls=":", color="gray", lw=0.6))
        if cube is not None:
            ax.add_patch(Rectangle((x - L / 2, y - L / 2), L, L, color="0.6"))
            ax.text(x, y, cube.removeprefix("cube"), ha="center", va="center", fontsize=7)
    xy = np.array(list(layout.cell_xy.values()))
    ax.set_xlim(xy[:, 0].min() - 0.07, xy[:, 0].max() + 0.07)
    ax.set_ylim(xy[:, 1].min() - 0.07, xy[:, 1].max() + 0.07)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)


def intrusion(reactive: Event, open_loop: Event | None, monitoring: SeparationMonitoring, path: str | Path) -> Path:
    """One intrusion: the separation between the forearm and the robot over time, reactive and open loop
    (the same episode), with the protective and slowdown separations, and the reactive phase rate."""
    fig, ax = plt.subplots(figsize=(8, 4.2))
    trace = np.array(reactive.trace)
    ax.plot(trace[:, 0], trace[:, 1] * 1000, color="tab:blue", lw=2, label="separation, reactive")
    if open_loop is not None and open_loop.trace:
        blind = np.array(open_loop.trace)
        ax.plot(blind[:, 0], np.maximum(blind[:, 1], 0.0) * 1000, color="tab:red", lw=1.5, ls="--",
                label="separation, open loop (the same episode)")
    ax.axhline(monitoring.protective_m * 1000, color="k", lw=1, ls=":", label=f"S_p = {monitoring.protective_m:.3f} m")
    ax.axhline(monitoring.slowdown_m * 1000, color="gray", lw=1, ls=":", label=f"S_w = {monitoring.slowdown_m:.3f} m")
    ax.set(xlabel="time since the action began (s)", ylabel="separation (mm)", ylim=(0, None),
           title=f"An intrusion during action {reactive.action}: least separation "
                 f"{(reactive.min_separation_m or 0) * 1000:.0f} mm reactive"
                 + (f", {(open_loop.min_separation_m or 0) * 1000:.0f} mm open loop" if open_loop else ""))
    _with_rate(ax, trace, "phase rate ṡ (reactive)", 2)
    return save(fig, path)


def _with_rate(ax: Axes, trace: np.ndarray, label: str, columns: int) -> None:
    """The phase rate of an event's trace on a second axis of `ax`, and one legend for both, below the axes
    in `columns` columns (never over the data)."""
    rate = ax.twinx()
    rate.plot(trace[:, 0], trace[:, 2], color="tab:green", lw=1.2, label=label)
    rate.set(ylabel="phase rate ṡ", ylim=(-0.05, 1.05))
    lines = ax.get_legend_handles_labels()[0] + rate.get_legend_handles_labels()[0]
    ax.legend(lines, [str(h.get_label()) for h in lines], fontsize=7, loc="upper center",
              bbox_to_anchor=(0.5, -0.16), ncol=columns)


def _stadium(a: np.ndarray, b: np.ndarray, radius: float, n: int = 24) -> np.ndarray:
    """The outline (m, 2) of the points within `radius` of the 2D segment a–b: a capsule seen along an axis."""
    d = b - a
    angle = math.atan2(float(d[1]), float(d[0])) if float(np.hypot(*d)) > 1e-12 else 0.0
    half = np.linspace(-math.pi / 2, math.pi / 2, n)
    cap_b = b + radius * np.column_stack([np.cos(half + angle), np.sin(half + angle)])
    cap_a = a + radius * np.column_stack([np.cos(half + angle + math.pi), np.sin(half + angle + math.pi)])
    outline: np.ndarray = np.vstack([cap_b, cap_a, cap_b[:1]])
    return outline


def detour(event: Event, monitoring: SeparationMonitoring, path: str | Path) -> Path:
    """A detour around a forearm at rest (`Event.detoured`): the remaining path it left and the detour,
    from above and from the side (along the move), with the forearm as measured; and the separation and
    phase rate over the event, with S_p and the thresholds of an obstacle at rest (R.12)."""
    way = event.detoured[0]
    fig, (top, side, over_time) = plt.subplots(1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1, 1, 1.4]})
    start, end = way.remaining[0], way.remaining[-1]
    u = (end - start)[:2] / max(float(np.hypot(*(end - start)[:2])), 1e-12)
    def seen_from_side(points: np.ndarray) -> np.ndarray:   # (distance along the move, Z)
        return np.column_stack([(points[:, :2] - start[:2]) @ u, points[:, 2]])

    ends = np.array([way.obstacle.a, way.obstacle.b])
    for ax, (a, b) in ((top, ends[:, :2]), (side, seen_from_side(ends))):
        outline = _stadium(a, b, way.obstacle.radius) * 1000
        ax.fill(outline[:, 0], outline[:, 1], color="tab:orange", alpha=0.35, label="forearm at rest")
    for ax, view in ((top, lambda q: q[:, :2]), (side, seen_from_side)):
        ax.plot(*view(way.remaining).T * 1000, color="gray", ls="--", label="the remaining path it left")
        ax.plot(*view(way.detour).T * 1000, color="tab:blue", lw=2, label="the detour")
    top.plot(*(start[:2] * 1000), "ko", ms=4, label="where the hand stood")
    side.plot(0, start[2] * 1000, "ko", ms=4)
    top.set(xlabel="X (mm)", ylabel="Y (mm)", title="from above", aspect="equal")
    side.set(xlabel="along the move (mm)", ylabel="Z (mm)", title="from the side", aspect="equal", ylim=(0, None))
    top.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16))   # below the axes, not over the data
    trace = np.array(event.trace)
    over_time.plot(trace[:, 0], trace[:, 1] * 1000, color="tab:blue", lw=2, label="separation")
    for value, style, label in ((monitoring.protective_m, ":", "S_p (a person moving)"),
                                (monitoring.at_rest(1.0), "--", "S_p⁰ at 1 m/s towards it (R.12)"),
                                (monitoring.at_rest(0.0), "-.", "S_p⁰ moving away, C + Z")):
        over_time.axhline(value * 1000, color="k", lw=1, ls=style, label=f"{label}: {value * 1000:.0f} mm")
    over_time.set(xlabel="time since the action began (s)", ylabel="separation (mm)", ylim=(0, None),
                  title=f"action {event.action}: {event.detours} detour(s), {event.extra_s:.2f} s extra")
    _with_rate(over_time, trace, "phase rate ṡ", 1)
    return save(fig, path)


def run_figures(runs: list[Run], directory: str | Path, *, vary_sizes: bool,
                hand: HandGeometry | None = None) -> list[Path]:
    d = Path(directory)
    title = "Shapes used, varying sizes (cf. Fig. 3.9)" if vary_sizes else "Shapes used (cf. Fig. 3.8)"
    figures = [
        computation_times(runs, d / "fig3_7_times.png"),
        shapes_used(runs, d / ("fig3_9_shapes_varied.png" if vary_sizes else "fig3_8_shapes.png"), title),
        example_trajectories(runs, d / "trajectories_by_action_type.png"),
        tracking(runs, d / "tracking.png"),
    ]
    attempted = [r for r in runs if not r.record.unsolvable]
    if attempted:
        figures.append(grasp_yaws(attempted[0], hand or GripperGeometry(), d / "grasp_yaws.png"))
    around = nearest_detour([e for r in runs for e in r.events])
    if around is not None:
        figures.append(detour(around, SeparationMonitoring(), d / "detour.png"))
    return figures


def nearest_detour(events: list[Event]) -> Event | None:
    """The event whose first detour left the remaining path that came nearest the forearm's axis (the most
    'around' of them), or None without detours."""
    around = [e for e in events if e.detoured]
    return min(around, key=lambda e: float(e.detoured[0].obstacle.axis_distance(e.detoured[0].remaining).min()),
               default=None)
