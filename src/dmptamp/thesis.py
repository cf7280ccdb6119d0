"""What the thesis reports, for the tables that print our numbers beside it (§3.2–3.5, Table 3.3,
Fig. 3.4, 3.5, 3.8, 3.9)."""

from __future__ import annotations

# The experiments of §3.4 (equal cubes) and §3.5 (varying sizes), keyed by `vary_sizes`.
RUN = {
    False: {"runs": 20, "actions": 159, "succeeded": 159, "first_attempt": 159, "collisions": 0,
            "tasks_completed": 20, "distinct_shapes": 25},
    True: {"runs": 20, "actions": 159, "succeeded": 159, "first_attempt": 159, "collisions": 0,
           "tasks_completed": 20, "distinct_shapes": 76},
}

# Table 3.3 (seconds on an i7-4790) and Fig. 3.5 (percent).
TRAINING = {"pi2_seconds": 241.0, "policy_seconds": 279.0, "total_seconds": 520.0,
            "d_g mean": 0.27, "d_g max": 1.6, "d_H mean": 0.47, "d_H max": 6.8, "d_H min": -3.4}
PRECISION_KEYS = ("d_g mean", "d_g max", "d_H mean", "d_H max", "d_H min")


def same_setup(runs: object, rows: object, cols: object, cubes: object) -> bool:
    """The thesis' figures hold for its own set-up only: 20 runs on the 3×3 grid with 8 cubes."""
    return (runs, rows, cols, cubes) == (20, 3, 3, 8)
