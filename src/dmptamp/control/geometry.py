"""The separation between a capsule (a person's forearm) and the hand's boxes, exactly.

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
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.arrays import check_finite as _finite
from dmptamp.errors import InputError
from dmptamp.world.obstacles import Box

FOREARM_RADIUS = 0.05         # m, ρ of the intruding forearm
FOREARM_LENGTH = 0.35         # m, elbow to wrist
_TINY = 1e-300                # keeps 0/0 of (R.10) at 0 (a piece with g ≡ 0) and changes nothing else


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
