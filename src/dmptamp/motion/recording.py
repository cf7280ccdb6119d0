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

from dmptamp.arrays import BoolArray, FloatArray
from dmptamp.errors import InputError
from dmptamp.motion.dmp import MAX_COORDINATE

SMOOTHING_S = 0.1          # s: the Savitzky–Golay window (cubic) of the positions; tremor (8–12 Hz) is one period
SPEED_WINDOW_S = 0.2       # s: and of the speed that finds the rests (sensor noise differentiated is loud)
REST_FRACTION = 0.1        # a sample moves when its speed is at least this share of the recording's peak speed
FLOOR_FRACTION = 0.01      # a move's ends are widened down to this share of the peak speed at most
SEGMENT_WINDOW_S = 0.5     # s: and of the coarser speed that separates movements by their rests
SPLIT_REST_S = 0.5         # s: rests this long separate movements (no gripper signal) or are cut out of the
                           # transfer (while it is closed); shorter ones are pauses and stay
CLOSED = 0.5               # the gripper signal at and above which the gripper counts as closed
GRIP_GLITCH_S = 0.1        # s: a gripper state held shorter than this is a glitch of the signal, not a grasp
SAMPLES_PER_BASIS = 2      # recorded samples the transfer needs per DMP basis function (eq. 2.2)
MAX_SAMPLES = 10_000_000   # samples of one recording: more is no hand's movement
MAX_RATE = 1000.0          # Hz: resampled no finer than this (time stamps closer than 1 ms are one sample)
MAX_RESAMPLED = 2_000_000  # resampled samples of one recording (33 min at 1 kHz)
TRANSFER_S = (0.2, 600.0)  # s: a hand's transfer lasts longer than 0.2 s and less than 10 min (seconds, not ms?)
MAX_TRANSFER_M = 5.0       # m: and carries the block less far than this (metres, not millimetres?)
MAX_HAND_SPEED = 10.0      # m/s between two samples: faster is a tracker's glitch (or not metres and seconds)


@dataclass(frozen=True)
class Recording:
    """One recorded movement: t (K,) s, pos (K, 3) m, gripper (K,) 0 open … 1 closed or None; checked."""

    t: FloatArray
    pos: FloatArray
    gripper: FloatArray | None = None
    source: str = "the recording"   # the file and episode, for messages and the fit's report

    def __post_init__(self) -> None:
        t, pos = _numbers(self.t, "time stamps", self.source), _numbers(self.pos, "positions", self.source)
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
            grip = _numbers(self.gripper, "the gripper signal", self.source)
            object.__setattr__(self, "gripper", grip)
            if grip.shape != t.shape:
                raise InputError(f"{self.source}: the gripper signal must be one number per sample, got {grip.shape} "
                                 f"for {len(t)} samples")
            if not np.isfinite(grip).all():
                raise InputError(f"{self.source}: the gripper signal at sample {int(np.argmax(~np.isfinite(grip)))} is "
                                 "not a finite number")


def _numbers(values: object, what: str, source: str) -> FloatArray:
    """A read-only float copy of `values` (a recording owns its arrays); InputError for what is not numbers."""
    kind = getattr(getattr(values, "dtype", None), "kind", "f")
    if kind not in "fiub":
        raise InputError(f"{source}: {what} must be plain numbers, got {getattr(values, 'dtype', type(values))}")
    try:
        out = np.array(values, dtype=float)
    except (ValueError, TypeError):
        raise InputError(f"{source}: {what} must be an array of numbers of one shape") from None
    out.setflags(write=False)
    return out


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
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(t)
    if speed.max() > MAX_HAND_SPEED:
        k = int(np.argmax(speed))
        raise InputError(f"{source}: the hand moves {speed[k]:.3g} m/s between samples {k} and {k + 1} "
                         f"(t = {t[k]:g} s), faster than any hand ({MAX_HAND_SPEED:g} m/s): a tracker's glitch to "
                         "drop, or positions not in metres and time stamps not in seconds")


@dataclass(frozen=True)
class Transfer:
    """The transfer of one recording on the DMP's time base: positions (T+1, 3) m at times (T+1,) s."""

    source: str
    times: FloatArray
    positions: FloatArray
    samples: int          # recorded samples within the transfer
    cut: str              # "gripper" (close → open, then the rests) or "rest" (no gripper signal)
    movements: int = 1    # movements that rests of `SPLIT_REST_S` separate: joined (gripper) or the farthest taken
    rests_cut_s: float = 0.0   # s of rests of `SPLIT_REST_S` or longer cut out of the transfer (gripper)

    @property
    def duration(self) -> float:
        """How long the transfer took in the recording (s), its rests of `SPLIT_REST_S` or longer cut out."""
        return float(self.times[-1] - self.times[0])


@dataclass(frozen=True)
class _Signals:
    """A recording on uniform times u (M,) s: smoothed positions and two speeds.

    The smoothed positions (M, 3) m, the speed (M,) m/s that finds a move's ends, and the coarser one that
    separates movements.
    """

    u: FloatArray
    pos: FloatArray
    speed: FloatArray
    coarse: FloatArray

    @property
    def dt(self) -> float:
        return float(self.u[1] - self.u[0])


def _smoothed(rec: Recording) -> _Signals:
    """Step 1 above."""
    dt = max(float(np.median(np.diff(rec.t))), 1.0 / MAX_RATE)
    n = int(np.floor((rec.t[-1] - rec.t[0]) / dt)) + 1
    if n > MAX_RESAMPLED:
        raise InputError(f"{rec.source}: its time stamps span {rec.t[-1] - rec.t[0]:g} s at a spacing of {dt:g} s, "
                         f"more than {MAX_RESAMPLED:,} samples; are the time stamps in seconds?")
    u = rec.t[0] + dt * np.arange(n)
    pos = _at(u, rec.t, rec.pos)
    speeds = []
    for window in (SPEED_WINDOW_S, SEGMENT_WINDOW_S):
        velocity = _savgol(pos, window / dt, 1, dt)
        speeds.append(np.linalg.norm(np.gradient(pos, dt, axis=0) if velocity is None else velocity, axis=1))
    smooth = _savgol(pos, SMOOTHING_S / dt, 0, dt)
    return _Signals(u, pos if smooth is None else smooth, *speeds)


def _at(times: FloatArray, t: FloatArray, pos: FloatArray) -> FloatArray:
    """Positions (K, 3) at times t, linearly interpolated at `times`."""
    return np.column_stack([np.interp(times, t, pos[:, d]) for d in range(3)])


def _savgol(pos: FloatArray, span: float, deriv: int, dt: float) -> FloatArray | None:
    """The cubic Savitzky–Golay filter (or its derivative) over an odd window of about `span` samples.

    The window holds at most all the samples; None where they are too few for a cubic.
    """
    n = len(pos)
    window = min(2 * (int(round(span)) // 2) + 1, n - 1 + n % 2)
    if window < 5:
        return None
    # imported here: scipy.signal takes ~1 s to import, and only training from a recording needs it
    from scipy.signal import savgol_filter

    out: FloatArray = savgol_filter(pos, window, 3, deriv=deriv, delta=dt, axis=0, mode="interp")
    return out


def _runs(flags: BoolArray) -> list[tuple[int, int]]:
    """(first, last) index of every run of equal flags."""
    edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
    starts = np.concatenate([[0], edges])
    return [(int(a), int(b) - 1) for a, b in zip(starts, np.concatenate([edges, [len(flags)]]), strict=True)]


def _debounced(rec: Recording) -> BoolArray:
    """Closed (c ≥ ½) per sample, states held shorter than `GRIP_GLITCH_S` taken for glitches of the signal."""
    assert rec.gripper is not None
    closed = rec.gripper >= CLOSED
    for a, b in _runs(closed)[1:-1]:
        if rec.t[b + 1] - rec.t[a] < GRIP_GLITCH_S:
            closed[a:b + 1] = not closed[a]
    return closed


def _closed_span(rec: Recording, u: FloatArray) -> tuple[int, int]:
    """Indices into u from where the gripper closes to the last sample before it opens (one grasp)."""
    closed = _debounced(rec)
    grasps = [(a, b) for a, b in _runs(closed) if closed[a]]
    if not grasps:
        raise InputError(f"{rec.source}: the gripper never closes (its signal stays below {CLOSED:g}; 0 is open, "
                         "1 closed), so no transfer can be cut out; give the signal or leave it out to cut at rest")
    if grasps[0][0] == 0:
        raise InputError(f"{rec.source}: the gripper is closed at the recording's first sample; record from before "
                         "the grasp (or is the signal inverted? 0 is open, 1 closed)")
    if len(grasps) > 1:
        raise InputError(f"{rec.source}: the gripper closes {len(grasps)} times (at t = "
                         f"{', '.join(f'{rec.t[a]:g}' for a, _ in grasps[:4])} s); give one pick-and-place per "
                         "recording (several recordings of it are combined)")
    start, end = grasps[0]
    if end == len(closed) - 1:
        raise InputError(f"{rec.source}: the gripper closes at t = {rec.t[start]:g} s and never opens again; "
                         "record until the block is released")
    return int(np.searchsorted(u, rec.t[start])), int(np.searchsorted(u, rec.t[end], side="right")) - 1


def _widened(sig: _Signals, first: int, last: int, span: tuple[int, int], quiet: float) -> tuple[int, int]:
    """`first` … `last` widened while the speed stays above `quiet`, within `span`."""
    while first != span[0] and sig.speed[first - 1] > quiet:
        first -= 1
    while last != span[1] and sig.speed[last + 1] > quiet:
        last += 1
    return first, last


def _movements(sig: _Signals, span: tuple[int, int]) -> list[tuple[int, int]]:
    """The movements within `span`, (first, last) indices, that rests of `SPLIT_REST_S` or longer separate."""
    lo, hi = span
    coarse = sig.coarse[lo:hi + 1]
    moving = np.flatnonzero(coarse >= REST_FRACTION * coarse.max()) + lo
    if coarse.max() == 0.0 or moving[-1] - moving[0] < 2:
        raise InputError("the hand does not move during the transfer")
    breaks = np.flatnonzero(np.diff(moving) > SPLIT_REST_S / sig.dt)
    starts, ends = moving[np.concatenate([[0], breaks + 1])], moving[np.concatenate([breaks, [len(moving) - 1]])]
    speed = sig.speed[lo:hi + 1]
    resting = speed[speed < REST_FRACTION * speed.max()]
    quiet = max(FLOOR_FRACTION * speed.max(), 2.0 * float(np.median(resting)) if resting.size else 0.0)
    return [_widened(sig, int(a), int(b), span, quiet) for a, b in zip(starts, ends, strict=True)]


def _kept(sig: _Signals, parts: list[tuple[int, int]]) -> tuple[FloatArray, FloatArray, float]:
    """The samples of `parts` joined, the rests between them cut out: times from 0 (s), positions, time cut."""
    times, positions, shift = [], [], 0.0
    for k, (a, b) in enumerate(parts):
        if k:
            shift += sig.u[a] - sig.u[parts[k - 1][1]]
        times.append(sig.u[a:b + 1] - sig.u[parts[0][0]] - shift)
        positions.append(sig.pos[a:b + 1])
    t, p = np.concatenate(times), np.concatenate(positions)
    keep = np.concatenate([[True], np.diff(t) > 0.0])   # a joint's two samples at one time: the later one
    return t[keep], p[keep], shift


def transfer(rec: Recording, n_steps: int, n_basis: int) -> Transfer:
    """The transfer of `rec` at T + 1 = `n_steps` + 1 uniform times (steps 1–3 above).

    InputError when the recording holds none, or too few samples for `n_basis` basis functions.
    """
    sig = _smoothed(rec)
    span = _closed_span(rec, sig.u) if rec.gripper is not None else (0, len(sig.u) - 1)
    if span[1] - span[0] < 2:
        raise InputError(f"{rec.source}: the gripper is closed for {sig.u[span[1]] - sig.u[span[0]]:g} s only; "
                         "no transfer to learn")
    try:
        found = _movements(sig, span)
    except InputError as exc:
        raise InputError(f"{rec.source}: {exc}") from None
    if rec.gripper is not None:   # one grasp: all of it, its long rests cut out
        parts = found
    else:                         # the movement that goes farthest
        parts = [max(found, key=lambda m: float(np.linalg.norm(sig.pos[m[1]] - sig.pos[m[0]])))]
    t, pos, cut = _kept(sig, parts)
    _check_transfer(rec, t, pos)
    samples = sum(int(np.count_nonzero((rec.t >= sig.u[a]) & (rec.t <= sig.u[b]))) for a, b in parts)
    need = SAMPLES_PER_BASIS * n_basis
    if samples < need:
        raise InputError(f"{rec.source}: the transfer ({t[-1]:.3g} s) holds {samples} recorded samples; the "
                         f"DMP's {n_basis} basis functions need at least {need}: record faster or move slower")
    times = np.linspace(0.0, float(t[-1]), n_steps + 1)
    out = _at(times, t, pos)
    return Transfer(rec.source, times, out, samples, "gripper" if rec.gripper is not None else "rest",
                    len(found), cut)


def _check_transfer(rec: Recording, t: FloatArray, pos: FloatArray) -> None:
    """A hand's transfer: within `TRANSFER_S` and `MAX_TRANSFER_M` (wrong units say so here)."""
    if not TRANSFER_S[0] <= t[-1] <= TRANSFER_S[1]:
        raise InputError(f"{rec.source}: the transfer lasts {t[-1]:g} s; a hand's lasts {TRANSFER_S[0]:g} s to "
                         f"{TRANSFER_S[1]:g} s: are the time stamps in seconds?")
    extent = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0)))
    if extent > MAX_TRANSFER_M:
        raise InputError(f"{rec.source}: the transfer spans {extent:g} m; a hand's spans less than "
                         f"{MAX_TRANSFER_M:g} m: are the positions in metres (not millimetres)?")
