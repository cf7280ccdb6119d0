"""Speed and separation monitoring (ISO/TS 15066): how fast the hand may move at a separation d.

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
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from dmptamp.arrays import check_finite as _finite
from dmptamp.errors import InputError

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
