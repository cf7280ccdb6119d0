"""Reacting while moving: separation monitoring, a phase that slows and stops, re-grounding at control rate.

Pure numpy, called by the simulator once per control step (2 ms); nothing here knows MuJoCo.

Speed and separation monitoring (ISO/TS 15066 §5.5.4).  The robot may move at full speed while the
separation d between a person and the robot is at least the protective separation distance::

    S_p = S_h + S_r + S_s + C + Z_d + Z_r                                                   (R.1)
    S_h = v_h (T_r + T_s)      the person approaching at v_h while the robot reacts and stops
    S_r = v_r T_r              the robot moving on at v_r during its reaction time T_r
    S_s = v_r T_s / 2          its stopping distance: the phase rate brakes at a constant a, T_s = 1/a
    C                          intrusion distance: how far a body part reaches past where it is detected
    Z_d + Z_r                  uncertainty of the person's (sensing) and the robot's position (tracking)

Defaults: v_h = 1.6 m/s, the walking speed ISO/TS 15066 takes from ISO 13855 (the intruding forearm
of the scenarios moves at 0.2–1.0 m/s, so 60 % to spare on the fastest); v_r = 1.0 m/s, a bound on the
TCP speed of the paths at full rate (the policy's highest, steepest shape, r_c = r_L = 1, across the
3×3 grid's diagonal, 0.36 m in 1.5 s, peaks at 0.97 m/s); T_r = 4 ms, two control periods (a separation
measured at one step acts in the next); a = 20 /s², T_s = 50 ms (the TCP brakes at ≤ v_r a = 20 m/s²);
C = 0, the separation is measured to the forearm's surface, nothing of it is unseen; Z_d = Z_r = 5 mm,
the simulator's path tolerance.  S_p = 1.6·0.054 + 1.0·0.004 + 1.0·0.05/2 + 0 + 0.01 = 0.1254 m.

Allowed phase rate.  Below S_p the hand stands still; above the slowdown separation S_w = S_p + W it
may move at full speed; in between the rate limit rises as a smoothstep (C¹, monotone)::

    s_max(d) = 0 (d ≤ S_p),   σ(x) = 3x² − 2x³ with x = (d − S_p) / W,   1 (d ≥ S_w)         (R.2)

S_p alone is safe (it assumes full speed).  The band W makes the stop a gentle one: σ is at most
3/(2W) steep, so with W = 3 v_h / (2a) = 0.12 m a person approaching at v_h lowers s_max no faster
than the rate may brake, and the rate follows s_max without lag.  S_w = 0.2454 m.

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

An obstacle at rest.  S_h = v_h (T_r + T_s) is the only term of (R.1) that a person's motion adds;
an obstacle whose measured speed has stayed below v_rest = 5 mm/s for T_rest = 0.3 s (`RestWatch`)
has v_h = 0 by measurement.  In ISO/TS 15066, v_r is the robot's speed *towards* the person; with
v_h = 0 it is the rate at which the separation shrinks, v = max(0, −ḋ), measured as
(d_{k−1} − d_k)/Δt.  A path re-grounded around an obstacle at rest (a detour, `grounding`) is
monitored with the thresholds of v_h = 0 (`SeparationMonitoring.at_rest`)::

    S_p⁰(v) = v (T_r + T_s / 2) + C + Z_d + Z_r,    S_w⁰ = S_p⁰ + 1 mm                         (R.12)

so a hand that moves away from the obstacle needs only C + Z_d + Z_r = 0.01 m, and one that approaches
it at the bound v_r = 1 m/s needs 0.039 m (W of (R.2) is zero for v_h = 0; 1 mm keeps s_max
continuous).  Only the directed speed enters, as in the standard: the braking distance v T_s / 2 is
counted along the direction towards the obstacle, so a path that turned towards it while braking would
lose more; a detour (`grounding`) is checked to stay above S_p⁰ everywhere, so it never brakes for
it.  The moment the obstacle moves faster than v_rest again, S_p and S_w of (R.1)–(R.2) apply again
and the phase brakes by (R.3).

A detour's plane.  The policy's shapes bend a move upwards, in the vertical plane through start and
goal (`motion.shaping`); an obstacle that lies across the way at the hand's height is often passed
more easily beside its end than over it.  The same rollout turned rigidly by φ about the line through
y_0 and g (the unit u = (g − y_0)/‖g − y_0‖, Rodrigues' rotation) bends sideways instead::

    y'_j = y_0 + R_u(φ) (y_j − y_0),   R_u(φ) = I + sin φ [u]_× + (1 − cos φ) [u]_×²              (R.13)

R_u(φ) keeps y_0, g and every distance: the turned path has the same length, speed and jerk, still
starts at rest at y_0 and ends at g.  φ = 0 is the rollout itself; ±90° bends it level (for a level
move) to either side.

Separation geometry.  A capsule is the set of points within ρ of a segment a + t(b − a), t ∈ [0, 1].
For one axis-aligned box [l, h] the squared distance of the segment's point::

    δ²(t) = Σ_i (P_i(t) − clamp(P_i(t), l_i, h_i))²                                            (R.10)

is convex, C¹ and piecewise quadratic in t, with knots t_j where some P_i(t) crosses l_i or h_i (at
most six, and the ends 0 and 1).  Its half-derivative g(t) = (P(t) − clamp(P(t))) · (b − a) is
continuous, non-decreasing and linear between knots, so on a piece of length Δ_j::

    δ²(t_j + s) = δ²_j + 2 g_j s + (g_{j+1} − g_j) s² / Δ_j,      s ∈ [0, Δ_j]
    least value, where g changes sign inside:   δ²_j − g_j² Δ_j / (g_{j+1} − g_j)

With g_j⁻ = min(g_j, 0) and g_{j+1}⁺ = max(g_{j+1}, 0) in its place, this gives that value on the piece
where g changes sign and, on every other piece, a value no lower than the piece's least (δ²_j, or
δ²_j + g_j Δ_j ≥ δ²_{j+1} while g ≤ 0).  The least of these and δ²(1) is the exact minimum: no
iteration and no sampling, only rounding (a few ulps of the coordinates; the tests compare it with a
dense sampling of the segment and the exact point–box distance).  The separation from the hand::

    d = max(0, min_k δ_k − ρ)                                                                   (R.11)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import DMPConfig
from dmptamp.errors import InputError
from dmptamp.motion.dmp import DMP, minimum_jerk_profile
from dmptamp.world.obstacles import Box

CONTROL_PERIOD = 0.002        # s, Δt: the simulator's time step (`SimSettings.timestep`)
HUMAN_SPEED = 1.6             # m/s, v_h: ISO 13855's walking speed, as ISO/TS 15066 takes it
ROBOT_SPEED = 1.0             # m/s, v_r: bound on the TCP speed of the paths at full rate
REACTION_TIME = 2 * CONTROL_PERIOD   # s, T_r: measured at one step, acted on at the next
MAX_DECEL = 20.0              # 1/s², a: braking of the phase rate, T_s = 1/a = 50 ms
MAX_ACCEL = 5.0               # 1/s², a⁺: the rate regains full speed 0.2 s after a stop
UNCERTAINTY = 0.01            # m, Z_d + Z_r: 5 mm sensing + 5 mm tracking (the path tolerance)
RESUME_DELAY = 0.1            # s the separation must stay above S_p before a stopped hand moves again
REST_SPEED = 0.005            # m/s, v_rest: an obstacle slower than this has stopped
REST_TIME = 0.3               # s, T_rest: how long it must stay that slow to count as at rest (R.12)
FOREARM_RADIUS = 0.05         # m, ρ of the intruding forearm
FOREARM_LENGTH = 0.35         # m, elbow to wrist
_TINY = 1e-300                # keeps 0/0 of (R.10) at 0 (a piece with g ≡ 0) and changes nothing else


def _finite(values: Sequence[float], what: str) -> None:
    """InputError unless every value is a finite real number (bools are not)."""
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
        raise InputError(f"{what} must be finite numbers, got {list(values)}")


def protective_separation(*, human_speed: float, robot_speed: float, reaction_s: float, stopping_s: float,
                          intrusion_m: float = 0.0, uncertainty_m: float = 0.0) -> float:
    """S_p of (R.1) in m, for a robot that brakes its phase rate linearly to a stop in `stopping_s`."""
    values = [human_speed, robot_speed, reaction_s, stopping_s, intrusion_m, uncertainty_m]
    _finite(values, "speeds, times and distances of the protective separation")
    if min(values) < 0:
        raise InputError(f"speeds, times and distances of the protective separation must be ≥ 0, got {values}")
    s_h = human_speed * (reaction_s + stopping_s)
    s_r = robot_speed * reaction_s
    s_s = robot_speed * stopping_s / 2
    return s_h + s_r + s_s + intrusion_m + uncertainty_m


def slowdown_band(human_speed: float, max_decel: float) -> float:
    """W of (R.2) in m: the band in which σ, at most 3/(2W) steep, never falls faster than the rate may brake."""
    _finite([human_speed, max_decel], "the human speed and the deceleration")
    if human_speed < 0 or max_decel <= 0:
        raise InputError(f"the human speed must be ≥ 0 and the deceleration > 0, got {human_speed}, {max_decel}")
    return 1.5 * human_speed / max_decel


PROTECTIVE = protective_separation(human_speed=HUMAN_SPEED, robot_speed=ROBOT_SPEED, reaction_s=REACTION_TIME,
                                   stopping_s=1 / MAX_DECEL, uncertainty_m=UNCERTAINTY)   # 0.1254 m
SLOWDOWN = PROTECTIVE + slowdown_band(HUMAN_SPEED, MAX_DECEL)                              # 0.2454 m
MIN_BAND = 1e-3               # m: W for v_h = 0, so that s_max stays continuous


@dataclass(frozen=True)
class SeparationMonitoring:
    """Speed and separation monitoring (ISO/TS 15066): when the hand must slow, stop and may resume."""

    protective_m: float = PROTECTIVE     # m, S_p of (R.1): at or below it the hand must stand still
    slowdown_m: float = SLOWDOWN         # m, S_w of (R.2): at or above it full speed is allowed
    max_decel: float = MAX_DECEL         # 1/s², a: the phase rate brakes by at most a Δt per step
    max_accel: float = MAX_ACCEL         # 1/s², a⁺: and speeds up by at most a⁺ Δt
    resume_delay_s: float = RESUME_DELAY  # s above S_p, uninterrupted, before a stopped hand moves again
    floor_m: float = UNCERTAINTY         # m, C + Z_d + Z_r: S_p⁰ of (R.12) for a hand not approaching
    approach_s: float = REACTION_TIME + 1 / (2 * MAX_DECEL)   # s, T_r + T_s/2: S_p⁰ grows by this × v (R.12)

    def __post_init__(self) -> None:
        _finite([getattr(self, f.name) for f in fields(self)], "the separation monitoring's settings")
        if not 0 <= self.protective_m < self.slowdown_m:
            raise InputError(f"separations must satisfy 0 ≤ protective < slowdown, got {self.protective_m} m "
                             f"and {self.slowdown_m} m")
        if self.max_decel <= 0 or self.max_accel <= 0 or self.resume_delay_s < 0:
            raise InputError(f"accelerations must be > 0 and the resume delay ≥ 0, got {self.max_decel}, "
                             f"{self.max_accel} /s² and {self.resume_delay_s} s")
        if not (0 <= self.floor_m <= self.protective_m and self.approach_s >= 1 / (2 * self.max_decel)):
            raise InputError(f"an obstacle at rest needs 0 ≤ C + Z ≤ protective and T_r + T_s/2 ≥ T_s/2 = 1/(2a), "
                             f"got {self.floor_m} m and {self.approach_s} s with a = {self.max_decel} /s²")

    @classmethod
    def from_iso(cls, *, human_speed: float = HUMAN_SPEED, robot_speed: float = ROBOT_SPEED,
                 reaction_s: float = REACTION_TIME, max_decel: float = MAX_DECEL, max_accel: float = MAX_ACCEL,
                 intrusion_m: float = 0.0, uncertainty_m: float = UNCERTAINTY,
                 resume_delay_s: float = RESUME_DELAY) -> SeparationMonitoring:
        """S_p by (R.1) with T_s = 1/a, and S_w = S_p + W by (R.2), for other speeds or times."""
        _finite([max_decel], "the deceleration")
        if max_decel <= 0:
            raise InputError(f"the deceleration must be > 0, got {max_decel} /s²")
        s_p = protective_separation(human_speed=human_speed, robot_speed=robot_speed, reaction_s=reaction_s,
                                    stopping_s=1 / max_decel, intrusion_m=intrusion_m, uncertainty_m=uncertainty_m)
        # W > 0 even for a person standing still, so that the rate limit stays continuous
        band = max(slowdown_band(human_speed, max_decel), MIN_BAND)
        return cls(s_p, s_p + band, max_decel, max_accel, resume_delay_s, intrusion_m + uncertainty_m,
                   reaction_s + 1 / (2 * max_decel))

    def at_rest(self, approach_speed: float) -> float:
        """S_p⁰ of (R.12) in m: the protective separation from an obstacle at rest that the hand approaches
        at `approach_speed` (m/s; ≤ 0: moving away)."""
        return self.floor_m + max(approach_speed, 0.0) * self.approach_s

    def speed_limit(self, separation: float) -> float:
        """s_max(d) of (R.2) in [0, 1]; 0 for a separation that is not a number (nothing measured: stop)."""
        return smoothstep_limit(separation, self.protective_m, self.slowdown_m)


def smoothstep_limit(separation: float, protective: float, slowdown: float) -> float:
    """s_max(d) of (R.2) for S_p = `protective` and S_w = `slowdown` (m); 0 for a separation that is not a number."""
    if not separation > protective:
        return 0.0
    if separation >= slowdown:
        return 1.0
    x = (separation - protective) / (slowdown - protective)
    return x * x * (3.0 - 2.0 * x)


def _checked_path(path: FloatArray) -> FloatArray:
    path = np.array(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise InputError(f"a path must be an (n, 3) array with n >= 2, got shape {path.shape}")
    if not np.isfinite(path).all():
        raise InputError("the path contains NaN or infinite positions")
    return path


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
        self.path = _checked_path(path)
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
        path = _checked_path(path)
        k = self.next_waypoint
        if path.shape != self.path.shape or not np.array_equal(path[:k + 1], self.path[:k + 1]):
            raise InputError(f"a spliced path must keep the shape {self.path.shape} and waypoints 0 … {k}")
        self.path = path

    def switch(self, path: FloatArray, duration: float, *, yaws: FloatArray | None = None) -> ReactivePhase:
        """A phase on a new path from `position` (e.g. by `reroll`), keeping the rate and the resume clock."""
        path = _checked_path(path)
        if np.abs(path[0] - self.position).max() > 1e-9:
            raise InputError(f"a switched path must start at the commanded position "
                             f"{np.round(self.position, 4).tolist()}, got {np.round(path[0], 4).tolist()}")
        phase = ReactivePhase(path, duration, timestep=self.timestep, monitoring=self.monitoring, rate=self._rate,
                              yaws=yaws)
        phase._clear_steps, phase._separation = self._clear_steps, self._separation
        return phase


# -- re-grounding ---------------------------------------------------------------------------------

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
    path = _checked_path(path)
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
    path = _checked_path(path)
    _finite([speed], "the speed")
    if speed <= 0:
        raise InputError(f"the speed must be > 0 m/s, got {speed}")
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).max()) * (len(path) - 1) / speed


@dataclass(frozen=True)
class DetourRequest:
    """A move stopped for an obstacle at rest in its way (R.12): what a detour around it starts from."""

    kind: str                      # "pick" (the open hand) or "place" (carrying `carried`)
    position: FloatArray           # (3,) m, where the hand stands
    goal: FloatArray               # (3,) m, the move's end
    obstacle: Capsule              # as measured now
    monitoring: SeparationMonitoring   # its thresholds for an obstacle at rest (R.12)
    separation: float                  # m, d as the monitoring measures it now
    yaws: tuple[float, float]      # degrees, the hand's yaw now and at the move's end
    carried: str | None = None     # the cube in the hand (a place)

    def __post_init__(self) -> None:
        if self.kind not in ("pick", "place") or (self.kind == "place") != (self.carried is not None):
            raise InputError(f"a detour is of a pick (nothing carried) or a place (a cube carried), got "
                             f"{self.kind!r} carrying {self.carried!r}")
        _finite([*np.ravel(self.position), *np.ravel(self.goal), *self.yaws, self.separation], "a detour's request")


def turned_about_line(path: FloatArray, angles_deg: Sequence[float]) -> FloatArray:
    """(R.13): `path` (T+1, 3) turned rigidly by each angle (degrees) about the line through its first and
    last point; (len(angles), T+1, 3).  A path whose ends coincide has no such line: InputError."""
    path = np.asarray(path, dtype=float)
    chord = path[-1] - path[0]
    length = float(np.linalg.norm(chord))
    if not length > 1e-9:
        raise InputError("a path is turned about the line through its ends, but its ends coincide")
    ux, uy, uz = chord / length
    cross = np.array([[0.0, -uz, uy], [uz, 0.0, -ux], [-uy, ux, 0.0]])            # [u]_×
    phi = np.radians(np.asarray(angles_deg, dtype=float))[:, None, None]
    rotations = np.eye(3) + np.sin(phi) * cross + (1.0 - np.cos(phi)) * (cross @ cross)
    turned: FloatArray = path[0] + np.einsum("kij,tj->kti", rotations, path - path[0])
    return turned


class RestWatch:
    """Whether a moving obstacle has come to rest (R.12): its points' speed, measured step by step.

    `update(points)` once per control step with the obstacle's points as measured (e.g. a capsule's
    ends; None: nothing there); `still_s` is how long every point has moved slower than v_rest."""

    def __init__(self, timestep: float = CONTROL_PERIOD, *, speed: float = REST_SPEED) -> None:
        _finite([timestep, speed], "the time step and the rest speed")
        if timestep <= 0 or speed <= 0:
            raise InputError(f"the time step and the rest speed must be > 0, got {timestep} s and {speed} m/s")
        self.timestep, self.speed = float(timestep), float(speed)
        self.still_s = 0.0
        self._last: FloatArray | None = None

    def update(self, points: FloatArray | None) -> None:
        now = None if points is None else np.array(points, dtype=float)
        if now is None or self._last is None or now.shape != self._last.shape:
            self.still_s = 0.0
        elif np.linalg.norm(now - self._last, axis=-1).max() <= self.speed * self.timestep:
            self.still_s += self.timestep
        else:
            self.still_s = 0.0
        self._last = now

    def at_rest(self, after: float = REST_TIME) -> bool:
        return self.still_s >= after - 1e-9

    @property
    def still(self) -> bool:
        """Slower than v_rest in the last step (the moment it moves, the full thresholds apply again)."""
        return self.still_s > 0.0


# -- separation geometry ------------------------------------------------------------------------

@dataclass(frozen=True)
class Capsule:
    """The points within `radius` of the segment a–b: the intruding forearm, elbow to wrist."""

    a: FloatArray                       # (3,) m, one end of the axis
    b: FloatArray                       # (3,) m, the other end
    radius: float = FOREARM_RADIUS      # m, ρ

    def __post_init__(self) -> None:
        ends = np.array([self.a, self.b], dtype=float)
        if ends.shape != (2, 3) or not np.isfinite(ends).all():
            raise InputError("a capsule's ends must be finite 3-vectors (m)")
        _finite([self.radius], "a capsule's radius")
        if self.radius < 0:
            raise InputError(f"a capsule's radius must be ≥ 0 m, got {self.radius}")
        object.__setattr__(self, "a", ends[0])     # arrays of floats, whatever sequences came in
        object.__setattr__(self, "b", ends[1])

    def axis_distance(self, points: FloatArray) -> FloatArray:
        """Distances (n,) m of points (n, 3) from the capsule's axis segment a–b (its surface: minus ρ)."""
        q = np.asarray(points, dtype=float).reshape(-1, 3) - self.a
        d = self.b - self.a
        dd = float(d @ d)
        along = q @ d
        t = np.clip(along / max(dd, _TINY), 0.0, 1.0)            # ‖q − t d‖² = q·q − 2 t q·d + t² d·d
        squared = np.einsum("ij,ij->i", q, q) - t * (2.0 * along - t * dd)
        distance: FloatArray = np.sqrt(np.maximum(squared, 0.0))
        return distance

    @classmethod
    def forearm(cls, wrist: FloatArray, direction: FloatArray, *, length: float = FOREARM_LENGTH,
                radius: float = FOREARM_RADIUS) -> Capsule:
        """A forearm whose wrist is at `wrist`, the elbow `length` back against `direction`."""
        d = np.asarray(direction, dtype=float)
        norm = math.sqrt(float(d @ d)) if d.shape == (3,) else 0.0
        if not (math.isfinite(norm) and norm > 0):
            raise InputError("a forearm's direction must be a finite, non-zero 3-vector")
        tip = np.asarray(wrist, dtype=float)
        return cls(tip - length / norm * d, tip, radius)


@dataclass(frozen=True)
class HandBoxes:
    """The hand's parts as boxes relative to the TCP: each part's lower and upper corner, (K, 2, 3) m."""

    bounds: FloatArray   # (K, 2, 3) m: (x − hx, y − hy, bottom) and (x + hx, y + hy, top) of each part

    def __post_init__(self) -> None:
        bounds = np.array(self.bounds, dtype=float)
        if bounds.ndim != 3 or bounds.shape[1:] != (2, 3) or len(bounds) == 0:
            raise InputError(f"box bounds must be a (K, 2, 3) array with K ≥ 1, got shape {bounds.shape}")
        if not (np.isfinite(bounds).all() and (bounds[:, 0] <= bounds[:, 1]).all()):
            raise InputError("box bounds must be finite with each lower corner below its upper corner")
        object.__setattr__(self, "bounds", bounds)

    @classmethod
    def of(cls, parts: Sequence[Box]) -> HandBoxes:
        """From `world.hands` parts, e.g. ``GripperGeometry().parts(None, 0.02)``."""
        return cls(np.array([[[p.centre[0] - p.half[0], p.centre[1] - p.half[1], p.bottom],
                              [p.centre[0] + p.half[0], p.centre[1] + p.half[1], p.top]] for p in parts],
                            dtype=float).reshape(-1, 2, 3))

    @property
    def lo(self) -> FloatArray:
        """(K, 3) m: the lower corners."""
        return self.bounds[:, 0]

    @property
    def hi(self) -> FloatArray:
        """(K, 3) m: the upper corners."""
        return self.bounds[:, 1]

    @property
    def samples(self) -> FloatArray:
        """(9K, 3) m: each part's 8 corners and centre, relative to the TCP (points on the hand, for an upper
        bound of the separation)."""
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        corners = [np.where(np.array(pick, bool), hi, lo) for pick in np.ndindex(2, 2, 2)]
        points: FloatArray = np.concatenate([*corners, (lo + hi) / 2])
        return points

    @property
    def reach(self) -> float:
        """m, how far the farthest corner of any part is from the TCP."""
        return float(np.linalg.norm(np.abs(self.bounds).max(axis=1), axis=1).max())

    def at(self, tcp: FloatArray) -> FloatArray:
        """World bounds (K, 2, 3) of the parts with the TCP at `tcp` (m)."""
        world: FloatArray = self.bounds + tcp
        return world


def point_box_distance(points: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Exact distances (...) of points (..., 3) to the boxes [lo, hi] (broadcast against them), 0 inside."""
    gap = points - np.minimum(np.maximum(points, lo), hi)
    distance: FloatArray = np.sqrt(np.einsum("...i,...i->...", gap, gap))
    return distance


def _squared_candidates(a: FloatArray, b: FloatArray, bounds: FloatArray) -> FloatArray:
    """(K, 9) values of δ² per box (bounds (K, 2, 3)), none below the least over the segment, and that least
    among them (R.10)."""
    d = b - a
    safe = d + (d == 0.0)                                   # no break on a constant axis; extra breaks are harmless
    k = len(bounds)
    slots = np.empty((k, 3, 3))
    slots[:, 2] = (0.0, 1.0, 1.0)
    np.divide(bounds - a, safe, out=slots[:, :2])
    t = slots.reshape(k, 9)
    np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
    t.sort(axis=1)                                          # the knots t_j, from 0 to 1
    p = a + t[:, :, None] * d
    gap = p - np.minimum(np.maximum(p, bounds[:, None, 0]), bounds[:, None, 1])
    g = gap @ d                                             # g_j = δ²'(t_j) / 2
    sq: FloatArray = (gap * gap).sum(axis=2)                # δ²_j
    g0, g1 = np.minimum(g[:, :-1], 0.0), np.maximum(g[:, 1:], 0.0)
    sq[:, :-1] -= g0 * g0 * (t[:, 1:] - t[:, :-1]) / (g1 - g0 + _TINY)
    return sq


def segment_box_distance(a: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Exact distances (K,) from the segment a–b (each (3,) m) to K boxes [lo, hi] ((K, 3) m), by (R.10)."""
    bounds = np.stack([np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)], axis=1)
    distance: FloatArray = np.sqrt(np.maximum(_squared_candidates(np.asarray(a, float), np.asarray(b, float),
                                                                  bounds).min(axis=1), 0.0))
    return distance


def separation(capsule: Capsule, hand: HandBoxes, tcp: FloatArray) -> float:
    """d of (R.11) in m: how far the capsule's surface is from the nearest of the hand's boxes (0 on contact)."""
    least = float(_squared_candidates(capsule.a, capsule.b, hand.at(tcp)).min())
    return max(0.0, math.sqrt(max(least, 0.0)) - capsule.radius)


def path_separations(capsule: Capsule, hand: HandBoxes, path: FloatArray, *, beyond: float = math.inf) -> FloatArray:
    """d of (R.11) with the TCP at each waypoint of `path` (n, 3): (n,) m, in one evaluation of (R.10).

    Waypoints whose TCP is farther than ρ + the hand's reach + `beyond` from the axis get that lower bound
    of d instead (the triangle inequality, ≥ `beyond`), without evaluating (R.10) there."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    bound = capsule.axis_distance(path) - capsule.radius - hand.reach
    distance: FloatArray = np.maximum(bound, 0.0)
    near = np.flatnonzero(bound < beyond)
    if near.size:
        bounds = (hand.bounds[None] + path[near, None, None, :]).reshape(-1, 2, 3)
        least = _squared_candidates(capsule.a, capsule.b, bounds).min(axis=1).reshape(near.size, -1).min(axis=1)
        distance[near] = np.maximum(0.0, np.sqrt(np.maximum(least, 0.0)) - capsule.radius)
    return distance


__all__ = ["CONTROL_PERIOD", "FOREARM_LENGTH", "FOREARM_RADIUS", "PROTECTIVE", "REST_SPEED", "REST_TIME",
           "ROBOT_SPEED", "SLOWDOWN", "Capsule", "DetourRequest", "GoalFilter", "HandBoxes", "ReactivePhase",
           "RestWatch", "SeparationMonitoring", "least_duration", "moved_goal", "path_separations",
           "point_box_distance", "protective_separation", "reroll", "segment_box_distance", "separation",
           "slowdown_band", "smoothstep_limit", "turned_about_line", "unforced_responses"]
