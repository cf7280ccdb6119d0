"""From recorded transfers to the demonstration y_D of eq. 2.1, its θ_D, and how well the DMP reproduces it.

The thesis' demonstration is generated (Table 3.3); here it may be recorded (`motion.recording` cuts the
transfer out and puts it on the DMP's time base).  Each transfer p(s_k), k = 0 … T, goes into the
canonical frame of `motion.dmp` by the inverse of the roto-dilatation that `Placement.between` applies::

    y_D(s_k) = Rᵀ (p(s_k) − y_0) / s,     R = F(g − y_0),  s = ‖g − y_0‖ / l_D,  y_0 = p(0), g = p(1)

so that every transfer runs from the origin to (l_D, 0, 0).  What that leaves out, reported per recording:

- the heading and pitch of g − y_0 (the rotation R takes out: any move is learned as one along +X);
- the sideways part y_D,Y, out of the vertical plane through y_0 and g: the shape library bends X and Z only
  (§3.2), so it is dropped; its largest value, s·max|y_D,Y|, is the lateral deviation (mm).

Several recordings of one action are combined by their mean: ȳ_D = (1/n) Σ_i y_D,i is the one demonstration,
and its fit is also the least-squares θ over all of them, because Σ_i ‖Aθ + b − y_D,i‖² = n ‖Aθ + b − ȳ_D‖² +
const.  The fit is `DMP.fit` (the least-squares θ of Y = Aθ + b); its reproduction error against each
recording's planar transfer is s·‖Y(θ) − y_D,i‖ per time step, RMS and maximum, in mm in the world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.config import DMPConfig
from dmptamp.errors import InputError
from dmptamp.io import JSONObject
from dmptamp.motion.dmp import DMP, X, Y, Z, frame
from dmptamp.motion.recording import Recording, Transfer, transfer
from dmptamp.motion.recording_files import read_recordings

MM = 1000.0


@dataclass(frozen=True)
class Fit:
    """What one recording became: its transfer, the rotation and scale taken out, what was lost, the fit."""

    source: str
    cut: str                 # "gripper" or "rest" (`motion.recording`)
    samples: int             # recorded samples within the transfer
    duration_s: float        # the transfer's recorded duration (the DMP runs over its own τ̂)
    length_m: float          # ‖g − y_0‖
    heading_deg: float       # of g − y_0 about Z, from +X
    pitch_deg: float         # of g − y_0 above the horizontal
    lateral_max_mm: float    # the largest distance from the vertical plane through y_0 and g: dropped
    rms_mm: float            # the DMP's reproduction error against the planar transfer, RMS
    max_mm: float            # and its maximum
    movements: int = 1       # movements that long rests separate (`motion.recording.transfer`)
    rests_cut_s: float = 0.0   # s of long rests cut out of the transfer

    def to_json(self) -> JSONObject:
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Demonstration:
    """y_D (T+1, 3) in the canonical frame (Y = 0), its θ_D (N, 3), and per recording its `Fit` and transfer."""

    canonical: FloatArray
    theta: FloatArray
    fits: tuple[Fit, ...]
    transfers: tuple[Transfer, ...]

    def summary(self) -> JSONObject:
        """The `demonstration` part of `dmptamp train --json` (a public interface)."""
        return {"recordings": [f.to_json() for f in self.fits],
                "rms_mm": round(max(f.rms_mm for f in self.fits), 6),
                "max_mm": round(max(f.max_mm for f in self.fits), 6),
                "lateral_max_mm": round(max(f.lateral_max_mm for f in self.fits), 6)}


def dmp_of(cfg: DMPConfig, demonstration: Demonstration | None) -> DMP:
    """The DMP of `cfg` with `demonstration` (None: the thesis' generated one)."""
    return DMP(cfg, None if demonstration is None else demonstration.canonical)


def canonical(tr: Transfer, length: float) -> tuple[FloatArray, float, FloatArray]:
    """y_D of the module docstring (Y kept), the scale s, and the frame R."""
    p = tr.positions
    d = p[-1] - p[0]
    if np.linalg.norm(d) < 1e-3:
        raise InputError(f"{tr.source}: the transfer ends {np.linalg.norm(d) * MM:.2f} mm from where it starts; "
                         "a demonstration must carry the block somewhere")
    if math.hypot(d[X], d[Y]) < 1e-3:
        raise InputError(f"{tr.source}: the transfer only rises or sinks; a demonstration must move sideways too")
    rot = frame(d)
    scale = float(np.linalg.norm(d)) / length
    return (p - p[0]) @ rot / scale, scale, rot


def demonstrate(recordings: Sequence[Recording], cfg: DMPConfig) -> Demonstration:
    """The demonstration of `recordings` (one action, each recording once) and the fit of its DMP."""
    if not recordings:
        raise InputError("no recording to learn from")
    transfers = [transfer(r, cfg.n_steps, cfg.n_basis) for r in recordings]
    mapped = [canonical(tr, cfg.demo_length) for tr in transfers]
    planar = [np.column_stack([y[:, X], np.zeros(len(y)), y[:, Z]]) for y, _, _ in mapped]
    mean = np.mean(planar, axis=0)
    dmp = DMP(cfg)
    theta = dmp.fit(mean)
    rollout = dmp.rollout(theta)
    fits = []
    for tr, (y, scale, rot), flat in zip(transfers, mapped, planar, strict=True):
        err = np.linalg.norm(rollout - flat, axis=1) * scale * MM
        along = rot[:, X]
        fits.append(Fit(tr.source, tr.cut, tr.samples, tr.duration, scale * cfg.demo_length,
                        math.degrees(math.atan2(along[Y], along[X])), math.degrees(math.asin(float(along[Z]))),
                        float(np.abs(y[:, Y]).max() * scale * MM), float(np.sqrt(np.mean(err**2))), float(err.max()),
                        tr.movements, tr.rests_cut_s))
    return Demonstration(mean, theta, tuple(fits), tuple(transfers))


def recorded(sources: Sequence[str | Path | Recording], cfg: DMPConfig) -> Demonstration:
    """`demonstrate` of every recording in `sources`: files (`motion.recording_files`) or `Recording`s."""
    recordings = [r for src in sources for r in ([src] if isinstance(src, Recording) else read_recordings(src))]
    return demonstrate(recordings, cfg)
