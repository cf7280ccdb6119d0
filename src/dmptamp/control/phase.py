"""A path played in control steps whose phase slows and stops for a person nearby.

The phase.  A path's n waypoints are equally spaced in time over its duration T, played in K =
round(T/Δt) control steps (as `Simulation.follow` does).  The progress p counts control steps; at step k,
with s* = s_max(d_k) (0 from a stop until d > S_p has held for the resume delay)::

    ṡ_k = clamp(s*, ṡ_{k−1} − a Δt, ṡ_{k−1} + a⁺ Δt)                                        (R.3)
    u_k = min(p_k (n − 1) / K, n − 1 − 10⁻⁹),   i = ⌊u_k⌋                                      (R.4)
    r_k = y_i + (u_k − i)(y_{i+1} − y_i),    ṙ_k = ṡ_k (y_{i+1} − y_i) / (T / (n − 1))           (R.5)
    p_{k+1} = p_k + ṡ_k          (τ = p/K advances by Δt/(KΔt) · ṡ per step)

With ṡ ≡ 1, p_k = k exactly (sums of 1.0 are exact in floating point) and (R.4)–(R.5) are `follow`'s
formulas: the commands are bit for bit the open-loop ones.  The rate changes by at most a Δt per step,
so the commanded velocity by at most a Δt max‖ẏ‖ on top of the path's own changes between segments.
"""

from __future__ import annotations

import math

import numpy as np

from dmptamp.arrays import FloatArray, checked_path
from dmptamp.arrays import check_finite as _finite
from dmptamp.control.separation import CONTROL_PERIOD, MIN_BAND, SeparationMonitoring, smoothstep_limit
from dmptamp.errors import InputError


class ReactivePhase:
    """A path played in control steps whose phase slows and stops for a person nearby ((R.3)–(R.5)).

    `advance(separation)` gives each step's (target, velocity) command and moves on; with nothing
    near (separation = inf) these are exactly `Simulation.follow`'s.  When `done`, command `final()`.
    `yaws` (degrees, one per waypoint) turn the hand along the path: `yaw_command()` after each
    `advance`, interpolated and scaled by the rate like the position (again exactly `follow`'s).
    """

    def __init__(self, path: FloatArray, duration: float, *, timestep: float = CONTROL_PERIOD,
                 monitoring: SeparationMonitoring | None = None, rate: float = 1.0,
                 yaws: FloatArray | None = None) -> None:
        _finite([duration, timestep, rate], "duration, time step and rate")
        if duration <= 0 or timestep <= 0 or not 0 <= rate <= 1:
            raise InputError(f"duration and time step must be > 0 and the rate in [0, 1], got {duration} s, "
                             f"{timestep} s, {rate}")
        self.path = checked_path(path)
        self.yaws = None if yaws is None else np.array(yaws, dtype=float)
        if self.yaws is not None and (self.yaws.shape != (len(self.path),) or not np.isfinite(self.yaws).all()):
            raise InputError(f"a path of {len(self.path)} waypoints needs as many finite yaws (degrees), got "
                             f"shape {self.yaws.shape}")
        self.duration, self.timestep = float(duration), float(timestep)
        self.monitoring = monitoring or SeparationMonitoring()
        self.steps = max(1, round(duration / timestep))          # K, as `follow` counts them
        self._segment_time = duration / (len(self.path) - 1)      # s between waypoints
        self._resume_steps = math.ceil(self.monitoring.resume_delay_s / timestep - 1e-9)
        self._progress = 0.0                                      # p, in control steps
        self._rate = float(rate)                                  # ṡ
        self._clear_steps = math.inf                              # steps since the separation was ≤ S_p
        self._last = (0.0, 0)                                     # (u, i) of the last command
        self._separation = math.nan                               # d of the last step (m), for ḋ of (R.12)

    @property
    def rate(self) -> float:
        """ṡ ∈ [0, 1], the phase rate of the last step (1: the path's own timing)."""
        return self._rate

    @property
    def tau(self) -> float:
        """τ = p / K ∈ [0, 1]: how far along its duration the path is."""
        return min(self._progress / self.steps, 1.0)

    @property
    def done(self) -> bool:
        return self._progress >= self.steps

    def _u(self) -> float:
        n = len(self.path)
        return min(self._progress / self.steps * (n - 1), n - 1 - 1e-9)

    @property
    def next_waypoint(self) -> int:
        """The end of the current segment: waypoints up to it must stay as they are (see `splice`)."""
        return int(self._u()) + 1

    @property
    def position(self) -> FloatArray:
        """r at the current progress: the next command's target, where a switched path must start (m)."""
        u = self._u()
        i = int(u)
        target: FloatArray = self.path[i] + (u - i) * (self.path[i + 1] - self.path[i])
        return target

    @property
    def path_velocity(self) -> FloatArray:
        """The current segment's velocity at full rate (m/s); the command is ṡ times it."""
        i = int(self._u())
        velocity: FloatArray = (self.path[i + 1] - self.path[i]) / self._segment_time
        return velocity

    def _target_rate(self, separation: float, resting: bool) -> float:
        """s* of (R.3): s_max, held at 0 from a stop until d > S_p has lasted the resume delay; S_p and
        S_w of (R.1)–(R.2), or of (R.12) for an obstacle at rest (v from the change of d since the last step)."""
        m, last = self.monitoring, self._separation
        self._separation = separation
        if resting:
            approach = (last - separation) / self.timestep if math.isfinite(last - separation) else 0.0
            protective = m.at_rest(approach)
            slowdown = protective + MIN_BAND
        else:
            protective, slowdown = m.protective_m, m.slowdown_m
        if not separation > protective:
            self._clear_steps = 0
            return 0.0
        self._clear_steps += 1
        return smoothstep_limit(separation, protective, slowdown) if self._clear_steps > self._resume_steps else 0.0

    def advance(self, separation: float, *, resting: bool = False) -> tuple[FloatArray, FloatArray]:
        """The command (target m, velocity m/s) for this step, given the separation d (m); then one step on.
        `resting`: the obstacle is measured at rest, and the thresholds of (R.12) apply."""
        target_rate = self._target_rate(separation, resting)
        m, rate = self.monitoring, self._rate
        if target_rate < rate:
            rate = max(target_rate, rate - m.max_decel * self.timestep)
        else:
            rate = min(target_rate, rate + m.max_accel * self.timestep)
        self._rate = rate
        n = len(self.path)
        u = min(self._progress / self.steps * (n - 1), n - 1 - 1e-9)          # (R.4), as `follow`
        i = int(u)
        y0, y1 = self.path[i], self.path[i + 1]
        target: FloatArray = y0 + (u - i) * (y1 - y0)                          # (R.5)
        velocity: FloatArray = (y1 - y0) / self._segment_time * rate
        self._progress += rate
        self._last = (u, i)
        return target, velocity

    def yaw_command(self) -> tuple[float, float] | None:
        """(yaw °, yaw rate °/s) that go with the last `advance`'s command; None for a path without yaws."""
        if self.yaws is None:
            return None
        u, i = self._last
        y0, y1 = self.yaws[i], self.yaws[i + 1]
        return float(y0 + (u - i) * (y1 - y0)), float((y1 - y0) / self._segment_time) * self._rate

    def final(self) -> tuple[FloatArray, FloatArray]:
        """The command that holds the path's end, at rest (what `follow` commands after its last step)."""
        return self.path[-1].copy(), np.zeros(3)

    @property
    def final_yaw(self) -> float | None:
        """The yaw (°) that goes with `final()`; None for a path without yaws."""
        return None if self.yaws is None else float(self.yaws[-1])

    def splice(self, path: FloatArray) -> None:
        """Replace the path from the current segment's end on (e.g. by `moved_goal`); the waypoints up to
        and including `next_waypoint` must be unchanged, so the command stays continuous."""
        path = checked_path(path)
        k = self.next_waypoint
        if path.shape != self.path.shape or not np.array_equal(path[:k + 1], self.path[:k + 1]):
            raise InputError(f"a spliced path must keep the shape {self.path.shape} and waypoints 0 … {k}")
        self.path = path

    def switch(self, path: FloatArray, duration: float, *, yaws: FloatArray | None = None) -> ReactivePhase:
        """A phase on a new path from `position` (e.g. by `reroll`), keeping the rate and the resume clock."""
        path = checked_path(path)
        if np.abs(path[0] - self.position).max() > 1e-9:
            raise InputError(f"a switched path must start at the commanded position "
                             f"{np.round(self.position, 4).tolist()}, got {np.round(path[0], 4).tolist()}")
        phase = ReactivePhase(path, duration, timestep=self.timestep, monitoring=self.monitoring, rate=self._rate,
                              yaws=yaws)
        phase._clear_steps, phase._separation = self._clear_steps, self._separation
        return phase
