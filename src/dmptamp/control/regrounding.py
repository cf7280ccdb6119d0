"""Re-grounding at control rate: a moved goal bent into the rest of a DMP rollout, a new rollout from
the commanded state, and the least duration of a path.

Re-grounding.  The DMP of `motion.dmp` is linear: from the state (y_k, v_k) at waypoint k of a rollout
(v_k = T (y_k − y_{k−1}) by the semi-implicit Euler step), moving the goal by Δg changes the rest by
the unforced response H_g to a unit goal step (superposition; the forcing term cancels)::

    y'_{k+j} = y_{k+j} + H_g[j] Δg,      H_g[0] = 0,  H_g rising monotonically                  (R.6)

With J = T − k steps left the DMP gets only H_g[J] < 1 of the way (0.96 for J = T, 0.72 for J = T/2),
so the rest is bent onto the goal by the minimum-jerk profile m (m(0) = m'(0) = m'(1) = 0, m(1) = 1)::

    y'_{k+j} = y_{k+j} + D_J[j] Δg,      D_J[j] = H_g[j] + (1 − H_g[J]) m(j/J)                    (R.7)

D_J rises monotonically from 0 to 1: the path moves towards the new goal, never past it.  A goal that
moved is filtered, never jumped to: first order with time constant T_g, discretised exactly::

    ġ_f = (g − g_f) / T_g     →     g_f ← g_f + (1 − e^{−Δt/T_g}) (g − g_f)                       (R.8)

(per axis a convex combination of g_f and g: monotone, never past g).  A new rollout of θ for the rest
(e.g. around a block that came to rest in the way) starts at the commanded position r, at rest; the
DMP started with the velocity ṙ over the new duration T' (v_0 = T' ṙ) adds H_v v_0, H_v the unforced
response to a unit initial velocity, bent back so that the path still ends at g::

    y_j = P(θ; r, g)_j + (H_v[j] − H_v[T] m(j/T)) T' ṙ                                          (R.9)

y_0 = r exactly, and the first segment's velocity is v_1/T' with v_1 the DMP's next velocity: the
switch changes the velocity by one DMP step, as between any two waypoints of a rollout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from dmptamp.arrays import FloatArray, checked_path
from dmptamp.arrays import check_finite as _finite
from dmptamp.config import DMPConfig
from dmptamp.errors import InputError
from dmptamp.motion.dmp import DMP, minimum_jerk_profile


@dataclass(frozen=True)
class GoalFilter:
    """The first-order filter (R.8) through which a moved goal reaches the path: never a jump."""

    time_constant_s: float = 0.1   # s, T_g: 95 % of a goal change after 3 T_g; the DMP's own lag, τ̂/√(αβ) on
                                   # the simulator's 1.5 s, is 0.3 s

    def __post_init__(self) -> None:
        _finite([self.time_constant_s], "the goal filter's time constant")
        if self.time_constant_s <= 0:
            raise InputError(f"the goal filter's time constant must be > 0 s, got {self.time_constant_s}")

    def step(self, filtered: FloatArray, goal: FloatArray, dt: float) -> FloatArray:
        """g_f after `dt` s of (R.8) towards `goal` (both (3,) m)."""
        if not dt >= 0:
            raise InputError(f"the goal filter steps forward in time: dt must be ≥ 0 s, got {dt}")
        gain = -math.expm1(-dt / self.time_constant_s)                          # 1 − e^{−Δt/T_g} ∈ [0, 1)
        moved: FloatArray = filtered + gain * (goal - filtered)
        return moved


@lru_cache(maxsize=16)
def unforced_responses(cfg: DMPConfig) -> tuple[FloatArray, FloatArray]:
    """(H_g, H_v), each (T+1,): the DMP recurrence from y = 0 after a unit goal (v_0 = 0), and after a
    unit initial velocity v_0 = 1 (g = 0), without forcing: the responses of (R.6)–(R.9)."""
    a, al, be = 1.0 / cfg.n_steps, cfg.alpha, cfg.beta
    g = np.array([1.0, 0.0])
    y, v = np.zeros(2), np.array([0.0, 1.0])
    rows = [y.copy()]
    for _ in range(cfg.n_steps):
        v = v + a * (al * (be * (g - y) - v))
        y = y + a * v
        rows.append(y.copy())
    m = np.array(rows)
    m.setflags(write=False)
    return m[:, 0], m[:, 1]


@lru_cache(maxsize=4096)
def _goal_bend(cfg: DMPConfig, rest: int) -> FloatArray:
    """D_J of (R.7) for J = `rest` steps left: (J+1,), from 0 to 1."""
    h_g, _ = unforced_responses(cfg)
    bend: FloatArray = h_g[:rest + 1] + (1.0 - h_g[rest]) * minimum_jerk_profile(rest + 1)
    bend.setflags(write=False)
    return bend


@lru_cache(maxsize=16)
def _velocity_drift(cfg: DMPConfig) -> FloatArray:
    """H_v[j] − H_v[T] m(j/T) of (R.9): (T+1,), 0 at both ends."""
    _, h_v = unforced_responses(cfg)
    drift: FloatArray = h_v - h_v[-1] * minimum_jerk_profile(len(h_v))
    drift.setflags(write=False)
    return drift


def moved_goal(path: FloatArray, start: int, delta: FloatArray, cfg: DMPConfig) -> FloatArray:
    """The DMP rollout `path` with its goal moved by `delta` (m) from waypoint `start` on (R.7).

    `path` is a rollout of `cfg` (T+1, 3), or its tail (the last n ≤ T+1 waypoints, e.g. the part of a
    place path after the grasp check): it must end at the goal.  Waypoints up to `start` stay bit for
    bit, the last one moves by `delta` (to rounding).  With `start` the last waypoint nothing is left to
    bend: the path comes back unchanged.
    """
    path = checked_path(path)
    if len(path) > cfg.n_steps + 1 or not 0 <= start < len(path):
        raise InputError(f"a DMP rollout of T = {cfg.n_steps} steps has at most {cfg.n_steps + 1} waypoints, and "
                         f"the goal moves at one of them: got {len(path)} waypoints and start {start}")
    delta = np.asarray(delta, dtype=float)
    if delta.shape != (3,) or not np.isfinite(delta).all():
        raise InputError("a goal change must be a finite 3-vector (m)")
    rest = len(path) - 1 - start
    if rest == 0:
        return path
    path[start:] += _goal_bend(cfg, rest)[:, None] * delta
    return path


def reroll(dmp: DMP, theta: FloatArray, start: FloatArray, velocity: FloatArray, goal: FloatArray,
           duration: float) -> FloatArray:
    """The rest of a move as a new DMP rollout (R.9): canonical θ (N, 3) placed from `start` to `goal`,
    started with the commanded `velocity` (m/s) and played over `duration` s.  Returns (T+1, 3) m."""
    velocity = np.asarray(velocity, dtype=float)
    _finite([duration], "the duration")
    if velocity.shape != (3,) or not np.isfinite(velocity).all() or duration <= 0:
        raise InputError("a re-rolled move needs a finite 3-vector velocity (m/s) and a duration > 0 s")
    placed = dmp.rollout_between(theta, start, goal)                          # starts at rest, exactly at `start`
    path: FloatArray = placed + _velocity_drift(dmp.cfg)[:, None] * (duration * velocity)
    return path


def least_duration(path: FloatArray, speed: float) -> float:
    """The shortest duration (s) over which `path`'s waypoints, equally spaced in time, move no faster than
    `speed` (m/s) at full rate: max_i ‖y_{i+1} − y_i‖ (n − 1) / v."""
    path = checked_path(path)
    _finite([speed], "the speed")
    if speed <= 0:
        raise InputError(f"the speed must be > 0 m/s, got {speed}")
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).max()) * (len(path) - 1) / speed
