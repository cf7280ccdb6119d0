"""Figures of the offline training: equivalents of thesis Fig. 2.3, 3.4, 3.5 and 3.6, and Fig. 2.5 from a recording.

Plotting only: every function takes computed results and a path, and writes one PNG atomically.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from dmptamp.experiments.training import Precision, TrainingResult
from dmptamp.io import atomic_write
from dmptamp.motion.dmp import DMP, X, Z
from dmptamp.motion.policy import Policy
from dmptamp.motion.shaping import (
    ObservationPoints,
    Shaping,
    library_pairs,
    pair_for_steepness,
    precision_cost,
    steepness,
)


def save(fig: Figure, path: str | Path) -> Path:
    def write(tmp: Path) -> None:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")

    try:
        return atomic_write(path, write)
    finally:
        plt.close(fig)


def optimization_evolution(result: TrainingResult, path: str | Path, pair: tuple[int, int] = (8, 13)) -> Path:
    """Fig. 2.3: one optimization's mean trajectory every 100 iterations (a) and its cost (b)."""
    runs = [r for r in result.library.runs if tuple(r.pair) == pair] or result.library.runs
    run = runs[0]
    dmp, cfg = result.dmp, result.config
    traj = dmp.rollout(run.thetas)
    points = ObservationPoints.for_pair(run.pair, cfg.shaping.n_borders, dmp.cfg.demo_length)
    shaping = Shaping(dmp, cfg.shaping, points.x[None], points.axis, points.weight[None])
    costs = shaping.cost(run.thetas[None], np.array([0]))[0]
    s_prec = cfg.shaping.c_prec * precision_cost(traj, dmp.demo_goal)

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.2))
    shown = list(range(0, run.iterations + 1, 100)) + [run.iterations]
    colors = plt.cm.viridis(np.linspace(0, 1, len(shown)))
    for j, c in zip(shown, colors, strict=False):
        ax.plot(traj[j, :, X], traj[j, :, Z], color="black" if j == 0 else c, lw=1.2,
                label="demonstration" if j == 0 else (f"j = {j}" if j in (shown[1], shown[-1]) else None))
        if j:
            ax.axhline(run.r_c[j] * dmp.cfg.demo_length, color=c, ls="--", lw=0.6)
    for p in points.x:
        ax.axvline(p, color="red", lw=0.8)
    ax.set(xlabel="X (m)", ylabel="Z (m)", title=f"(a) L̃ = {run.pair}, every 100 iterations", aspect="equal")
    ax.legend(loc="upper right", fontsize=8)
    bx.plot(costs, lw=0.8, label="S (eq. 2.11)")
    bx.plot(s_prec, lw=0.8, label="c₁·S_prec")
    bx.set(xlabel="iteration j", ylabel="cost", title=f"(b) cost; r_c* reached at J = {run.iterations}")
    bx.legend()
    return save(fig, path)


def optimization_effort(result: TrainingResult, path: str | Path) -> Path:
    """Fig. 3.4: seconds (blue) and iterations J (red) of every optimization, per L̃ (or over r_L)."""
    fig, ax = plt.subplots(figsize=(9, 4))
    bx = ax.twinx()
    n_conv = sum(r.converged for r in result.library.runs)
    title = f"PI^BB: {n_conv}/{len(result.library.runs)} converged, {result.pi2_seconds:.1f} s for all"
    if result.policy.continuous:
        runs = result.library.runs
        ax.scatter([r.r_L for r in runs], [r.seconds for r in runs], color="tab:blue", s=8)
        bx.scatter([r.r_L for r in runs], [r.iterations for r in runs], color="tab:red", s=8, marker="x")
        ax.set_xlabel("r_L")
        ax.set_ylabel("seconds until r_c* (batched)", color="tab:blue")
        bx.set_ylabel("iterations J", color="tab:red")
        ax.set_title(title)
        return save(fig, path)
    pairs = sorted({tuple(r.pair) for r in result.library.runs})
    for i, pair in enumerate(pairs):
        runs = [r for r in result.library.runs if tuple(r.pair) == pair]
        jitter = np.linspace(-0.15, 0.15, len(runs))
        ax.scatter(i + jitter - 0.05, [r.seconds for r in runs], color="tab:blue", s=14)
        bx.scatter(i + jitter + 0.05, [r.iterations for r in runs], color="tab:red", s=14, marker="x")
    ax.set_xticks(range(len(pairs)), [f"({a},{b})" for a, b in pairs], rotation=30)
    ax.set_xlabel("L̃")
    ax.set_ylabel("seconds until r_c* (batched)", color="tab:blue")
    bx.set_ylabel("iterations J", color="tab:red")
    ax.set_title(title)
    return save(fig, path)


def policy_precision(precision: list[Precision], path: str | Path) -> Path:
    """Fig. 3.5: d_H and d_g of the reproduced trajectories, per r_L, over r_c."""
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    colors = plt.cm.turbo(np.linspace(0, 1, len(precision)))
    for p, c in zip(precision, colors, strict=False):
        style = "--" if p.held_out else "-"
        label = f"r_L = {p.r_L:g}" + (" (held out)" if p.held_out else "")
        ax.plot(p.r_c, 100 * p.d_H, color=c, lw=0.9, ls=style, label=label)
        bx.plot(p.r_c, 100 * p.d_g, color=c, lw=0.9, ls=style)
    for lim in (6.8, -3.4):
        ax.axhline(lim, color="gray", ls=":", lw=1)
    bx.axhline(1.6, color="gray", ls=":", lw=1)
    ax.set(ylabel="d_H (%)", title="Policy precision (dotted: the thesis' extremes, Fig. 3.5)")
    bx.set(xlabel="requested r_c", ylabel="d_g (%)")
    ax.legend(fontsize=7, ncol=5)
    return save(fig, path)


def shape_families(policy: Policy, dmp: DMP, n_borders: int, path: str | Path, *, n: int = 50) -> Path:
    """Fig. 3.6: the trajectories of n uniformly spaced r_c ∈ [0, r_c*] for each of the thesis' ten r_L."""
    values = sorted((steepness(p, n_borders) for p in library_pairs(n_borders)), reverse=True)
    cols = 5
    rows = int(np.ceil(len(values) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), sharex=True, sharey=True, squeeze=False)
    r_c = np.linspace(*policy.rc_range, n)
    for ax, r_L in zip(axes.flat, values, strict=False):
        traj = dmp.rollout(policy.theta(r_c, np.full(n, r_L)))
        # one collection of the n lines, drawn in order as n plots are (the figure in three quarters of the time)
        ax.add_collection(LineCollection(list(traj[:, :, [X, Z]]), colors=plt.cm.viridis(np.linspace(0, 1, n)), lw=0.6))
        ax.autoscale_view()
        pair = pair_for_steepness(r_L, n_borders)
        ax.set_title(f"L̃ = ({pair[0]:g}, {pair[1]:g}), r_L = {r_L:g}", fontsize=9)
    for ax in axes.flat[len(values):]:
        ax.axis("off")
    fig.supxlabel("X (m)")
    fig.supylabel("Z (m)")
    return save(fig, path)


def demonstration_figure(result: TrainingResult, path: str | Path, *, n: int = 8) -> Path:
    """Fig. 2.5 from a recording: (a) each recorded transfer in its vertical plane and the DMP's reproduction,
    (b) the DMP parameters θ in X and Z of the demonstration and of the policy at r_c,min … r_c*, (c) the
    family the policy shapes from it (r_L = 0.1 and 1), in the canonical frame."""
    demo, policy, dmp = result.demonstration, result.policy, result.dmp
    assert demo is not None
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(15, 4.2))
    reproduction = dmp.rollout(demo.theta)
    for k, (tr, fit) in enumerate(zip(demo.transfers, demo.fits, strict=True)):
        scale = fit.length_m / dmp.cfg.demo_length
        along = tr.positions - tr.positions[0]
        flat = np.hypot(along[:, 0], along[:, 1]) * 1000
        ax.plot(flat, along[:, Z] * 1000, ".", ms=2, color=plt.cm.tab10(k % 10),
                label=f"recording {k + 1}: RMS {fit.rms_mm:.2f} mm" if k < 5 else None)
        ax.plot(reproduction[:, X] * scale * 1000, reproduction[:, Z] * scale * 1000, color="k", lw=0.8)
    ax.set(xlabel="along the move (mm)", ylabel="height (mm)", title="(a) recorded transfer, DMP (black)")
    ax.legend(fontsize=7)
    r_c = np.linspace(*policy.rc_range, 3)
    basis = np.arange(1, dmp.cfg.n_basis + 1)
    bx.plot(basis, demo.theta[:, X], "k-", lw=1.2, label="demonstration, X")
    bx.plot(basis, demo.theta[:, Z], "k--", lw=1.2, label="demonstration, Z")
    for value, theta in zip(r_c, policy.theta(r_c, np.full(3, min(policy.r_L_values))), strict=True):
        line = bx.plot(basis, theta[:, X], lw=0.8, label=f"r_c = {value:.2f}, X")[0]
        bx.plot(basis, theta[:, Z], "--", lw=0.8, color=line.get_color(), label=f"r_c = {value:.2f}, Z")
    bx.set(xlabel="basis function i", ylabel="θ_i", title=f"(b) Fig. 2.5: θ, r_L = {min(policy.r_L_values):g}")
    bx.legend(fontsize=6, ncol=2)
    family = np.linspace(*policy.rc_range, n)
    for r_L, style in ((min(policy.r_L_values), "-"), (max(policy.r_L_values), ":")):
        for c, traj in zip(plt.cm.viridis(np.linspace(0, 1, n)), dmp.rollout(policy.theta(family, np.full(n, r_L))),
                           strict=True):
            cx.plot(traj[:, X], traj[:, Z], style, color=c, lw=0.7)
    cx.plot(demo.canonical[:, X], demo.canonical[:, Z], "k", lw=1.5, label="demonstration")
    cx.set(xlabel="X (m)", ylabel="Z (m)", title="(c) shaped from it: r_L = 0.1 (solid), 1 (dotted)")
    cx.legend(fontsize=7)
    return save(fig, path)


def training_figures(result: TrainingResult, directory: str | Path) -> list[Path]:
    directory = Path(directory)
    dmp = result.dmp
    recorded = result.demonstration is not None
    extra = [demonstration_figure(result, directory / "fig2_5_demonstration.png")] if recorded else []
    return extra + [
        optimization_evolution(result, directory / "fig2_3_optimization.png"),
        optimization_effort(result, directory / "fig3_4_pi2_effort.png"),
        policy_precision(result.precision, directory / "fig3_5_precision.png"),
        shape_families(result.policy, dmp, result.config.shaping.n_borders, directory / "fig3_6_shapes.png"),
    ]
