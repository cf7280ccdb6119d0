"""Draw docs/img/pipeline.png: the thesis' pipeline (Fig. 2.1's online loop, §2.2's grounding) in one
picture, each box named by the module that does it.  `python scripts/pipeline_figure.py [OUT]`."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

# (x, y) of each box's centre, its title, its line of detail, and its colour
OFFLINE, PLAN, GROUND, RUN = "#dbe9f6", "#fde9c9", "#e3f1dc", "#f3dcea"
BOXES = {
    "demo": ((1.4, 4.1), "demonstration", "generated (Table 3.3) or\nrecorded (train --demo)", OFFLINE),
    "dmp": ((1.4, 2.75), "DMP", "θ_D, Y = Aθ + b (§2.2.1)\nmotion/dmp.py", OFFLINE),
    "pibb": ((1.4, 1.4), "PI^BB shapes", "θ per (r_c, r_L) (§2.2.2)\nmotion/pi2.py", OFFLINE),
    "policy": ((1.4, 0.05), "policy", "(r_c, r_L) → θ, LM-trained\n(§3.3) motion/policy.py", OFFLINE),
    "task": ((5.0, 4.1), "task planner", "PDDL / SAS, Fast Downward\n(Table 3.1) task/", PLAN),
    "obst": ((5.0, 2.75), "obstacle description", "what lies between y_0 and g\n→ r_c, r_L (§2.2.3)", GROUND),
    "shape": ((5.0, 1.4), "shape", "θ = policy(r_c, r_L); rollout,\nroto-dilatation, check", GROUND),
    "exec": ((8.6, 1.4), "execution", "MuJoCo: gripper or Panda,\nfriction grasps  sim/", RUN),
    "obs": ((8.6, 2.75), "observation", "cube poses → state;\neffects as expected?", RUN),
    "replan": ((8.6, 4.1), "replan", "from the observed state\n(Fig. 2.1) tamp/", RUN),
}
ARROWS = [("demo", "dmp", ""), ("dmp", "pibb", ""), ("pibb", "policy", "training data"),
          ("task", "obst", "each pickplace"), ("obst", "shape", ""), ("policy", "shape", "θ in µs"),
          ("shape", "exec", "hand paths"), ("exec", "obs", ""), ("obs", "replan", "differs"),
          ("replan", "task", ""), ("shape", "task", "refusal → constraint\n(--feedback)")]
W, H = 2.5, 0.95


def draw(out: Path) -> None:
    fig, ax = plt.subplots(figsize=(10.8, 5.6))
    for (x, y), title, detail, colour in BOXES.values():
        ax.add_patch(FancyBboxPatch((x - W / 2, y - H / 2), W, H, boxstyle="round,pad=0.04", fc=colour, ec="#555"))
        ax.text(x, y + 0.2, title, ha="center", va="center", fontsize=11, weight="bold")
        ax.text(x, y - 0.17, detail, ha="center", va="center", fontsize=8.2, linespacing=1.25)
    for a, b, label in ARROWS:
        (xa, ya), (xb, yb) = BOXES[a][0], BOXES[b][0]
        bend = "arc3,rad=-0.35" if (a, b) == ("shape", "task") else "arc3"
        start, end = _edge((xa, ya), (xb, yb)), _edge((xb, yb), (xa, ya))
        if (a, b) == ("shape", "task"):
            start, end = (xa - W / 2, ya + 0.25), (xb - W / 2, yb - 0.25)
        ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=14, connectionstyle=bend,
                                     color="#333", lw=1.2))
        if label:
            lx, ly = (start[0] + end[0]) / 2, (start[1] + end[1]) / 2
            horizontal = abs(end[0] - start[0]) > abs(end[1] - start[1])
            at, ha = ((lx, ly + 0.16), "center") if horizontal else ((lx + 0.08, ly), "left")
            if (a, b) == ("shape", "task"):
                at, ha = (lx - 0.75, ly), "center"
            ax.text(*at, label, fontsize=8, style="italic", va="center", ha=ha, color="#333")
    for x, text in ((1.4, "offline: learn once (dmptamp train, seconds)"),
                    (6.8, "online: the loop of Fig. 2.1 (dmptamp run)")):
        ax.text(x, 4.95, text, ha="center", fontsize=10, color="#333")
    ax.set_xlim(-0.1, 10.0)
    ax.set_ylim(-0.6, 5.2)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def _edge(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """Where the segment from box centre a towards b leaves box a."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    scale = min((W / 2 + 0.05) / abs(dx) if dx else 1e9, (H / 2 + 0.05) / abs(dy) if dy else 1e9)
    return a[0] + dx * scale, a[1] + dy * scale


if __name__ == "__main__":
    draw(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "docs" / "img" / "pipeline.png")
