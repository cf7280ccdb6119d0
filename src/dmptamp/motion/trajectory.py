"""A hand path with its time base: time stamps, velocities and accelerations, as the DMP itself gives them.

A DMP rollout (`motion.dmp`) is T + 1 positions of the semi-implicit Euler recurrence

    v_{k+1} = v_k + (1/T) [α(β(g − y_k) − v_k) + f_k],      y_{k+1} = y_k + (1/T) v_{k+1},      v_0 = 0,

whose only time constant is dt/τ = 1/T.  Played over a duration D (τ = D, the DMP's time scaling:
the same path, velocities ∝ 1/τ, accelerations ∝ 1/τ²), the waypoints stand at t_k = k D / T and

    ẏ_k = v_k / τ = (y_k − y_{k−1}) / dt,         ẏ_0 = 0                             (dt = D / T)
    ÿ_k = (ẏ_{k+1} − ẏ_k) / dt = τ⁻² [α(β(g − y_k) − τ ẏ_k) + f_k],      k < T        (eq. 2.1)

— exactly the transformation system's state, read off the positions, so a path bent or prefixed after
the rollout (a detour, a pick's straight rise) gets its own.  The simulator follows the same time base
(`sim.Simulation.follow`: the target moves at ẏ_{k+1} between t_k and t_{k+1}) and holds the goal at
the end, which brings the hand to rest: ÿ_T = −ẏ_T / dt.  The hand's yaw (degrees) has its rate the same
way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.io import JSONObject

MOTION_TIME = 1.5   # s per pick or place path: the simulator's default (`sim.SimSettings.motion_time`)


@dataclass(frozen=True)
class Trajectory:
    """A TCP path in time: T + 1 samples of time (s), position (m), velocity (m/s), acceleration (m/s²), yaw."""

    time: FloatArray            # (T+1,) s, from 0 to `duration`, equally spaced
    positions: FloatArray       # (T+1, 3) m
    velocities: FloatArray      # (T+1, 3) m/s
    accelerations: FloatArray   # (T+1, 3) m/s²
    yaws: FloatArray            # (T+1,) degrees (`world.grasps`: 0 jaws along Y)
    yaw_rates: FloatArray       # (T+1,) degrees/s

    @property
    def duration(self) -> float:
        """How long the motion takes (s); not the time it took to compute."""
        return float(self.time[-1])

    def to_json(self) -> JSONObject:
        """The trajectory as `dmptamp trajectory` and the API write it (SI units, degrees for the yaw)."""
        return {"duration_s": self.duration, "time_s": self.time.round(9).tolist(),
                "positions": self.positions.round(9).tolist(), "velocities": self.velocities.round(9).tolist(),
                "accelerations": self.accelerations.round(9).tolist(), "yaw_deg": self.yaws.round(9).tolist(),
                "yaw_rate_deg_s": self.yaw_rates.round(9).tolist()}


def timed(positions: FloatArray, duration: float, yaws: FloatArray | None = None) -> Trajectory:
    """The path `positions` (T + 1 waypoints, m) played over `duration` s, with the DMP's derivatives.

    Args:
        positions: (T+1, 3) waypoints equally spaced in time, T ≥ 1 (a rollout, or a path made from one).
        duration: how long the path takes (s), positive; the simulator's is `SimSettings.motion_time`.
        yaws: the hand's yaw at each waypoint (degrees); None: 0 throughout.

    Returns:
        The trajectory: time stamps, and velocities and accelerations as the module docstring derives them.

    Raises:
        InputError: positions not (T+1, 3) with T ≥ 1 and finite, yaws not one per waypoint, or a duration that is
            not positive and finite (exit code 2).
    """
    y = np.asarray(positions, dtype=float)
    if y.ndim != 2 or y.shape[0] < 2 or y.shape[1] != 3 or not np.isfinite(y).all():
        raise InputError(f"a trajectory needs at least two finite 3-D waypoints, got shape {y.shape}")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (np.isfinite(duration)
                                                                                  and duration > 0):
        raise InputError(f"a trajectory's duration must be positive and finite (s), got {duration}")
    yaw = np.zeros(len(y)) if yaws is None else np.asarray(yaws, dtype=float)
    if yaw.shape != (len(y),) or not np.isfinite(yaw).all():
        raise InputError(f"a trajectory of {len(y)} waypoints needs {len(y)} finite yaws, got shape {yaw.shape}")
    dt = duration / (len(y) - 1)
    yaw_rate = _derivatives(yaw[:, None], dt)[0][:, 0]
    return Trajectory(np.arange(len(y), dtype=float) * dt, y, *_derivatives(y, dt), yaw, yaw_rate)


def _derivatives(y: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """ẏ_k = (y_k − y_{k−1})/dt from rest, ÿ_k = (ẏ_{k+1} − ẏ_k)/dt, coming to rest after the last sample."""
    velocity = np.zeros_like(y)
    velocity[1:] = np.diff(y, axis=0) / dt
    acceleration = np.diff(velocity, axis=0, append=np.zeros((1, y.shape[1]))) / dt
    return velocity, acceleration


def pick_duration(pick_waypoints: int, place_waypoints: int, motion_time: float = MOTION_TIME) -> float:
    """How long a pick takes beside its place's `motion_time` (s).

    A pick that first rose straight up has more waypoints, and as many more intervals of the same length (the
    simulator's pace).

    Args:
        pick_waypoints: the pick path's number of waypoints.
        place_waypoints: the place path's.
        motion_time: the place path's duration (s).

    Returns:
        The pick's duration (s).

    Raises:
        InputError: a motion time that is not a positive finite number of seconds (exit code 2).
    """
    if isinstance(motion_time, bool) or not isinstance(motion_time, (int, float)) or not (np.isfinite(motion_time)
                                                                                        and motion_time > 0):
        raise InputError(f"a motion's duration must be positive and finite (s), got {motion_time!r}")
    return motion_time * max(1.0, pick_waypoints / place_waypoints)
