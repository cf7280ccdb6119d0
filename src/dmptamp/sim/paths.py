"""Hand-made TCP paths: the straight up–over–down trapezoid, a reference that needs no learning; and the
place path bent where a grasp did not end where it was planned (`shifted`, `lifted`).

A path is an (n, 3) array of TCP positions sampled at equal time steps (as a DMP rollout is);
`Simulation` executes it over a fixed duration.  The trapezoid rises vertically from `start`
to `height`, moves horizontally, and descends onto `goal`.  Each leg follows a minimum-jerk
profile s(u) = 10u³ − 15u⁴ + 6u⁵ and stops at its corners, so the hand never has to turn at
speed; legs get samples in proportion to their length.
"""

from __future__ import annotations

import numpy as np

from dmptamp.errors import InputError
from dmptamp.motion.dmp import minimum_jerk_profile


def trapezoid_path(start: np.ndarray, goal: np.ndarray, height: float, n: int = 200) -> np.ndarray:
    """Up from `start` to Z = `height`, across, down onto `goal`; shape (n, 3)."""
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    if height < max(start[2], goal[2]):
        raise InputError(f"trapezoid height {height:.3f} m lies below its end points")
    corners = np.array([start, [*start[:2], height], [*goal[:2], height], goal])
    lengths = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    if lengths.sum() == 0:
        return np.repeat(start[None], n, axis=0)
    if n < 8:
        raise InputError(f"a trapezoid path needs at least 8 samples, got {n}")
    # samples per leg (each leg repeats the previous corner, hence n + 2 in total), at least 2
    counts = np.maximum(2, np.floor(lengths / lengths.sum() * (n + 2)).astype(int))
    counts[np.argmax(lengths)] += n + 2 - counts.sum()
    legs = [a + minimum_jerk_profile(k)[:, None] * (b - a)
            for a, b, k in zip(corners[:-1], corners[1:], counts, strict=True)]
    return np.concatenate([legs[0], *(leg[1:] for leg in legs[1:])])


def trapezoid_pickplace(hand: np.ndarray, source: np.ndarray, target: np.ndarray, block_height: float,
                        grasp_height: float, *, clearance: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Pick and place paths that pass `clearance` above every block of height `block_height`.

    The pick path goes from the hand's position to the `source` grasp pose, the place path from
    there to the `target` grasp pose.  While carried, the block hangs `grasp_height` below the
    TCP, so the place path rises that much higher; the open fingertips hang less than
    `grasp_height` below the TCP and clear the blocks on the pick path.
    """
    pick = trapezoid_path(hand, source, max(hand[2], block_height + clearance))
    place = trapezoid_path(source, target, block_height + grasp_height + clearance)
    return pick, place


def shifted(place_path: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """The place path starting `moved` away (a grasp that followed its cube), blended back onto the path
    by a smoothstep over its waypoints: the same from its end."""
    u = np.linspace(0.0, 1.0, len(place_path))
    out: np.ndarray = place_path + np.outer(1.0 - u * u * (3.0 - 2.0 * u), moved)
    return out


def lifted(place_path: np.ndarray, lift: float) -> np.ndarray:
    """The place path starting `lift` above its start, lowered onto it by a smoothstep over its waypoints:
    never below the path (so no less clear of blocks standing on the table), the same from its end."""
    u = np.linspace(0.0, 1.0, len(place_path))
    raised: np.ndarray = place_path + np.outer(lift * (1.0 - u * u * (3.0 - 2.0 * u)), [0.0, 0.0, 1.0])
    return raised


def checked_yaws(yaws: np.ndarray, n: int) -> np.ndarray:
    """`yaws` as n finite degrees, one per waypoint of a path (InputError otherwise)."""
    yaws = np.asarray(yaws, dtype=float)
    if yaws.shape != (n,) or not np.isfinite(yaws).all():
        raise InputError(f"a path of {n} waypoints needs {n} finite yaws (degrees), got shape {yaws.shape}")
    return yaws


def checked_point(p: np.ndarray, what: str) -> np.ndarray:
    """`p` as a finite 3-vector (InputError otherwise)."""
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise InputError(f"{what} must be a finite 3-vector, got shape {p.shape}")
    return p


def checked_path(path: np.ndarray, what: str) -> np.ndarray:
    """`path` as an (n, 3) array of finite positions, n ≥ 2 (InputError otherwise)."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise InputError(f"a {what} must be an (n, 3) array with n >= 2, got shape {path.shape}")
    if not np.isfinite(path).all():
        raise InputError(f"the {what} contains NaN or infinite positions")
    return path
