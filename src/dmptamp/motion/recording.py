"""A recorded movement and its transfer segment: the raw material of a demonstration (thesis §2.2.1).

A recording is what hand guiding, teleoperation or motion capture gives: time stamps t_k (s, any spacing,
strictly increasing), tool-centre positions p_k (m) and, optionally, a gripper signal c_k (0 open … 1
closed).  The thesis demonstrates one move, the transfer of a block from its grasp to its place; this
module cuts that move out of a recording and brings it onto the DMP's time base:

1. resampled at uniform times t_a + j Δ, Δ the median spacing of the recording (`np.interp`), and smoothed
   by a cubic Savitzky–Golay filter over `SMOOTHING_S`; the speed below is the derivative of one over
   `SPEED_WINDOW_S`, so that tremor and sensor noise are filtered before differentiating;
2. the transfer: while the gripper is closed (c ≥ ½, from the sample where it closes to the last one
   before it opens), from the first sample that moves to the last one (speed ≥ `REST_FRACTION` of the
   peak, a threshold above what noise gives a hand at rest), so that the rests at both ends are cut and a
   pause in the middle stays.  Without a gripper signal, rests of `SPLIT_REST_S` or longer separate the
   recording into movements (reach, transfer, withdrawal) and the transfer is the one whose start and end
   lie farthest apart.  Each end is then widened while the speed stays above what the hand shows at rest
   (twice the median speed of the samples that do not move, and at least `FLOOR_FRACTION` of the peak):
   where the move really starts and stops;
3. in normalised time s = (t − t_a) / (t_b − t_a), resampled at s_k = k / T: the DMP's time base (eq. 2.1
   runs over its own duration τ̂; the recording's duration is kept and reported).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from dmptamp.arrays import FloatArray, IntArray
from dmptamp.errors import InputError
from dmptamp.motion.dmp import MAX_COORDINATE

SMOOTHING_S = 0.1          # s: the Savitzky–Golay window (cubic) of the positions; tremor (8–12 Hz) is one period
SPEED_WINDOW_S = 0.2       # s: and of the speed that finds the rests (sensor noise differentiated is loud)
REST_FRACTION = 0.1        # a sample moves when its speed is at least this share of the recording's peak speed
FLOOR_FRACTION = 0.01      # a move's ends are widened down to this share of the peak speed at most
SPLIT_REST_S = 0.5         # s: without a gripper signal, rests this long separate movements; shorter ones are pauses
CLOSED = 0.5               # the gripper signal at and above which the gripper counts as closed
SAMPLES_PER_BASIS = 2      # recorded samples the transfer needs per DMP basis function (eq. 2.2)
MAX_SAMPLES = 10_000_000   # samples of one recording: more is no hand's movement


@dataclass(frozen=True)
class Recording:
    """One recorded movement: t (K,) s, pos (K, 3) m, gripper (K,) 0 open … 1 closed or None; checked."""

    t: FloatArray
    pos: FloatArray
    gripper: FloatArray | None = None
    source: str = "the recording"   # the file and episode, for messages and the fit's report

    def __post_init__(self) -> None:
        t, pos = np.asarray(self.t, float), np.asarray(self.pos, float)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "pos", pos)
        if t.ndim != 1 or pos.shape != (len(t), 3):
            raise InputError(f"{self.source}: time stamps (K,) and positions (K, 3) must match, got {t.shape} and "
                             f"{pos.shape}")
        if not 3 <= len(t) <= MAX_SAMPLES:
            raise InputError(f"{self.source} holds {len(t)} samples: a recording needs at least 3 "
                             f"(and at most {MAX_SAMPLES:,})")
        _check_values(self.source, t, pos)
        if self.gripper is not None:
            grip = np.asarray(self.gripper, float)
            object.__setattr__(self, "gripper", grip)
            if grip.shape != t.shape or not np.isfinite(grip).all():
                raise InputError(f"{self.source}: the gripper signal must be one finite number per sample")


def _check_values(source: str, t: FloatArray, pos: FloatArray) -> None:
    bad = ~(np.isfinite(t) & np.isfinite(pos).all(axis=1))
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"{source}: sample {k} is not a finite number (t = {t[k]}, position {pos[k].tolist()}); "
                         "drop or fill the samples the tracker lost")
    back = np.diff(t) <= 0.0
    if back.any():
        k = int(np.argmax(back)) + 1
        raise InputError(f"{source}: time does not increase at sample {k} (t = {t[k]:g} s after {t[k - 1]:g} s); "
                         "time stamps must be strictly increasing")
    if np.abs(pos).max() > MAX_COORDINATE:
        raise InputError(f"{source}: positions must lie within ±{MAX_COORDINATE:g} m (metres, not millimetres?)")


@dataclass(frozen=True)
class Transfer:
    """The transfer of one recording on the DMP's time base: positions (T+1, 3) m at times (T+1,) s."""

    source: str
    times: FloatArray
    positions: FloatArray
    samples: int          # recorded samples within the transfer
    cut: str              # "gripper" (close → open, then the rests) or "rest" (no gripper signal)

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])


def _smoothed(rec: Recording) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Uniform times u (M,), smoothed positions (M, 3) and speeds (M,) m/s (steps 1 above)."""
    dt = float(np.median(np.diff(rec.t)))
    n = int(np.floor((rec.t[-1] - rec.t[0]) / dt)) + 1
    if n > MAX_SAMPLES:
        raise InputError(f"{rec.source}: its time stamps span {rec.t[-1] - rec.t[0]:g} s at a median spacing of "
                         f"{dt:g} s, more than {MAX_SAMPLES:,} samples; are the time stamps in seconds?")
    u = rec.t[0] + dt * np.arange(n)
    pos = np.column_stack([np.interp(u, rec.t, rec.pos[:, d]) for d in range(3)])
    velocity = _savgol(pos, SPEED_WINDOW_S / dt, 1, dt)
    speed = np.linalg.norm(np.gradient(pos, dt, axis=0) if velocity is None else velocity, axis=1)
    smooth = _savgol(pos, SMOOTHING_S / dt, 0, dt)
    return u, pos if smooth is None else smooth, speed


def _savgol(pos: FloatArray, span: float, deriv: int, dt: float) -> FloatArray | None:
    """The cubic Savitzky–Golay filter (or its derivative) over an odd window of about `span` samples, at most
    all of them; None where they are too few for a cubic."""
    n = len(pos)
    window = min(2 * (int(round(span)) // 2) + 1, n - 1 + n % 2)
    if window < 5:
        return None
    out: FloatArray = savgol_filter(pos, window, 3, deriv=deriv, delta=dt, axis=0, mode="interp")
    return out


def _closed_span(rec: Recording, u: FloatArray) -> tuple[int, int]:
    """Indices into u from where the gripper closes to the last sample before it opens."""
    assert rec.gripper is not None
    closed = rec.gripper >= CLOSED
    if not closed.any():
        raise InputError(f"{rec.source}: the gripper never closes (its signal stays below {CLOSED:g}; 0 is open, "
                         "1 closed), so no transfer can be cut out; give the signal or leave it out to cut at rest")
    start = int(np.argmax(closed))
    opened = ~closed[start:]
    if not opened.any():
        raise InputError(f"{rec.source}: the gripper closes at t = {rec.t[start]:g} s and never opens again; "
                         "record until the block is released")
    end = start + int(np.argmax(opened)) - 1
    return int(np.searchsorted(u, rec.t[start])), int(np.searchsorted(u, rec.t[end], side="right")) - 1


def _quiet(speed: FloatArray, i: int, step: int, bound: int, quiet: float) -> int:
    """From sample i, walk by `step` while the speed stays above `quiet`, not past `bound`."""
    while i != bound and speed[i + step] > quiet:
        i += step
    return i


def _movement(pos: FloatArray, moving: IntArray, split: int) -> tuple[int, int]:
    """First and last index of the movement, among those that rests of `split` samples or more separate,
    whose start and end lie farthest apart."""
    breaks = np.flatnonzero(np.diff(moving) > split)
    starts, ends = moving[np.concatenate([[0], breaks + 1])], moving[np.concatenate([breaks, [len(moving) - 1]])]
    best = int(np.argmax(np.linalg.norm(pos[ends] - pos[starts], axis=1)))
    return int(starts[best]), int(ends[best])


def transfer(rec: Recording, n_steps: int, n_basis: int) -> Transfer:
    """The transfer of `rec` at T + 1 = `n_steps` + 1 uniform times (steps 1–3 above); InputError when the
    recording holds none, or too few samples for `n_basis` basis functions."""
    u, pos, speed = _smoothed(rec)
    lo, hi = _closed_span(rec, u) if rec.gripper is not None else (0, len(u) - 1)
    if hi - lo < 2:
        raise InputError(f"{rec.source}: the gripper is closed for {u[hi] - u[lo]:g} s only; no transfer to learn")
    peak = float(speed[lo:hi + 1].max())
    moving = np.flatnonzero(speed[lo:hi + 1] >= REST_FRACTION * peak) + lo
    if peak == 0.0 or moving[-1] - moving[0] < 2:
        raise InputError(f"{rec.source}: the hand does not move during the transfer")
    split = len(u) if rec.gripper is not None else int(SPLIT_REST_S / (u[1] - u[0]))
    first, last = _movement(pos, moving, split)
    resting = speed[lo:hi + 1][speed[lo:hi + 1] < REST_FRACTION * peak]
    quiet = max(FLOOR_FRACTION * peak, 2.0 * float(np.median(resting)) if resting.size else 0.0)
    t_a, t_b = float(u[_quiet(speed, first, -1, lo, quiet)]), float(u[_quiet(speed, last, 1, hi, quiet)])
    samples = int(np.count_nonzero((rec.t >= t_a) & (rec.t <= t_b)))
    need = SAMPLES_PER_BASIS * n_basis
    if samples < need:
        raise InputError(f"{rec.source}: the transfer ({t_b - t_a:.3g} s) holds {samples} recorded samples; the "
                         f"DMP's {n_basis} basis functions need at least {need}: record faster or move slower")
    times = np.linspace(t_a, t_b, n_steps + 1)
    out = np.column_stack([np.interp(times, u, pos[:, d]) for d in range(3)])
    return Transfer(rec.source, times, out, samples, "gripper" if rec.gripper is not None else "rest")
