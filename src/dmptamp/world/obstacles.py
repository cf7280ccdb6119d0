"""The obstacle description of thesis §3.1: from a move and the blocks around it to (r_c, L̃).

Geometry.  A move goes from y_0 to g (both at the grasp height), along u = (g − y_0)/l, l = ‖g − y_0‖;
the DMP keeps the hand in the vertical plane through y_0 and g (its lateral coordinate is zero), and
the hand's orientation is constant.  The hand (and, when placing, the carried block) is a set of
world-aligned boxes relative to the tool-centre point (TCP).  For one such part P and one block O,
both axis-aligned, their footprints overlap iff they overlap on X and on Y; with the TCP at
y_0 + s·u each axis gives an interval of s, so the part is over the block for s in an interval
[s_a, s_b] (the intersection of the two).  This is the exact version of the thesis' observed area A
of width w_A = h_cube + 0.03 m (the combined width of gripper and grasped object): here the width is
the parts' true footprint, and it depends on the move's direction — open jaws straddle a block
across the closing axis (Y), so a move along X slides past a neighbour that a move along Y would hit.

Steepness (§3.1, eq. 3.1, 3.3).  [0, l] is split by B borders at s_b = b·l/(B + 1) into B + 1 areas;
an interval touching area A_{b,b+1} activates borders b and b + 1.  Of all activated borders the one
closest to y_0 or g gives b_1; L̃ = (b_1, B + 1 − b_1) is centred between y_0 and g, r_L by eq. 3.3.

Height (eq. 2.12).  A part whose bottom hangs d below the TCP clears a block of height Ĥ when the TCP
is at Ĥ + d + margin; above the start plane (TCP at z_0) the trajectory must reach
H = max over overlapping (part, block) of (Ĥ + d + margin − z_0) (between stacks of other heights,
above the line from start to goal: `describe`).  With the clearance of Table 3.2,
10 %·l, on top:  r_c = H / l + 0.1.  When nothing is in the way, r_c is the clearance alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.motion.shaping import steepness


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: centre (x, y) of its footprint, half extents (hx, hy), bottom and top Z."""

    centre: tuple[float, float]
    half: tuple[float, float]
    bottom: float
    top: float


@dataclass(frozen=True)
class Obstacles:
    """What a move must clear: the borders L̃, r_L, the height H above the start plane, and r_c."""

    pair: tuple[float, float] | None   # None: nothing in the way
    r_L: float | None
    height: float                      # H (m) above the start plane, 0 when nothing is in the way
    r_c: float                         # H / l + clearance ratio
    blocked: tuple[tuple[float, float], ...]   # the [s_a, s_b] intervals, clipped to [0, l]


def sweep_interval(part: Box, block: Box, start: FloatArray, u: FloatArray) -> tuple[float, float] | None:
    """The s for which `part` (relative to a TCP at start + s·u) overlaps `block`'s footprint, or None."""
    lo, hi = -math.inf, math.inf
    for axis in (0, 1):
        reach = part.half[axis] + block.half[axis]
        gap = block.centre[axis] - (start[axis] + part.centre[axis])   # block relative to the part at s = 0
        if abs(u[axis]) < 1e-12:
            if abs(gap) >= reach:
                return None
            continue
        a, b = (gap - reach) / u[axis], (gap + reach) / u[axis]
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return (lo, hi) if lo < hi else None


def borders_for(intervals: list[tuple[float, float]], length: float, n_borders: int, *,
                continuous: bool = False) -> tuple[float, float]:
    """L̃ from the blocked intervals (§3.1): the activated border closest to y_0 or g, and its mirror.

    With `continuous`, b_1 is real-valued: the blocked span's own edge closest to an end, in units of
    the border spacing (clamped to [1, B/2], i.e. r_L ∈ [2/B, 1]), so the shape is no steeper than the
    obstacle needs; otherwise the border at or outside that edge (the thesis' ten shapes).
    """
    step = length / (n_borders + 1)
    if continuous:
        edge = min(min(a for a, _ in intervals), length - max(b for _, b in intervals))
        b1 = min(max(edge / step, 1.0), n_borders / 2)
        return (b1, n_borders + 1 - b1)
    b_lo = min(max(1, math.floor(a / step)) for a, _ in intervals)
    b_hi = max(min(n_borders, math.floor(b / step) + 1) for _, b in intervals)
    b1 = max(1, min(b_lo, n_borders + 1 - b_hi))
    return (b1, n_borders + 1 - b1)


@dataclass(frozen=True)
class Sweep:
    """Part `part` of the hand is over block `block` while the TCP is at start + s·u, s ∈ (s_a, s_b)."""

    part: Box
    block: Box
    s_a: float
    s_b: float


def sweeps(start: FloatArray, goal: FloatArray, parts: list[Box], blocks: list[Box]) -> list[Sweep]:
    """Every (part, block) pair whose footprints meet somewhere on the line through start and goal, block by
    block, part by part: `sweep_interval`'s floats (its plain loop is the reference in the tests).

    On Python floats (a few dozen pairs: numpy's calls cost more than the arithmetic).  Each axis's interval is
    [(gap − reach)/u, (gap + reach)/u], its ends swapped where u < 0: the reach taken with the sign of u gives the
    lower end first (x − (−r) is x + r exactly, and division by u rounds monotonically).  The intersection's ends are a
    max and a min taken as numpy's `maximum` and `minimum` take them (`_larger`, `_smaller`), signed zeros and
    NaN alike, so that these are the floats of the array code before."""
    d = np.asarray(goal, float) - np.asarray(start, float)
    u = d / np.hypot(d[0], d[1])
    if not parts or not blocks:
        return []
    sx, sy = float(start[0]), float(start[1])
    ux, uy = float(u[0]), float(u[1])
    if abs(ux) >= 1e-12 and abs(uy) >= 1e-12:
        return _sweeps_both((sx, sy), (ux, uy), parts, blocks)
    return _sweeps_along((sx, sy), 0 if abs(ux) >= 1e-12 else 1, ux if abs(ux) >= 1e-12 else uy, parts, blocks)


def _sweeps_both(start: tuple[float, float], u: tuple[float, float], parts: list[Box],
                 blocks: list[Box]) -> list[Sweep]:
    """`sweeps` of a move along both axes."""
    (sx, sy), (ux, uy) = start, u
    # each part where the TCP stands at s = 0, and its half extents
    placed = [(part, sx + part.centre[0], sy + part.centre[1], *part.half) for part in parts]
    found = []
    for block in blocks:
        (bx, by), (bhx, bhy) = block.centre, block.half
        for part, px, py, phx, phy in placed:
            rx, ry = phx + bhx, phy + bhy                      # reach
            gx, gy = bx - px, by - py                          # gap: the block relative to the part at s = 0
            rx, ry = (rx if ux > 0 else -rx), (ry if uy > 0 else -ry)
            lo = _larger((gx - rx) / ux, (gy - ry) / uy)
            hi = _smaller((gx + rx) / ux, (gy + ry) / uy)
            if lo < hi:
                found.append(Sweep(part, block, lo, hi))
    return found


def _sweeps_along(start: tuple[float, float], k: int, uk: float, parts: list[Box], blocks: list[Box]) -> list[Sweep]:
    """`sweeps` of a move along axis k only: the other axis's gap must be inside its reach throughout."""
    o = 1 - k
    placed = [(part, start[k] + part.centre[k], start[o] + part.centre[o], part.half[k], part.half[o])
              for part in parts]   # each part where the TCP stands at s = 0, and its half extents
    found = []
    for block in blocks:
        bk, bo, bhk, bho = block.centre[k], block.centre[o], block.half[k], block.half[o]
        for part, pk, po, phk, pho in placed:
            reach_k, gap_k = phk + bhk, bk - pk
            a, b = (gap_k - reach_k) / uk, (gap_k + reach_k) / uk
            lo, hi = _smaller(a, b), _larger(a, b)
            if abs(bo - po) < pho + bho and lo < hi:
                found.append(Sweep(part, block, lo, hi))
    return found


def _larger(a: float, b: float) -> float:
    """numpy's ``maximum(a, b)``: b where they are equal (+0 and −0), NaN where either is."""
    return a if a > b or a != a else b


def _smaller(a: float, b: float) -> float:
    """numpy's ``minimum(a, b)``: b where they are equal (+0 and −0), NaN where either is."""
    return a if a < b or a != a else b


def describe(
    start: FloatArray,
    goal: FloatArray,
    swept: list[Sweep],
    n_borders: int,
    *,
    clearance: float,
    margin: float,
    continuous: bool = False,
    sloped: bool = False,
) -> Obstacles:
    """The obstacle description of one move of the TCP from `start` to `goal`.

    On the thesis' grid both are at the grasp height and H is measured above the start plane.  Between
    stacks (`sloped`) the goal may lie higher or lower: H is then measured above the line from start to
    goal, at its lowest point over each block (z_0 + s·Δz/l at the block's near end when rising, its far
    end when falling), which is the start plane when Δz = 0."""
    length = float(np.hypot(goal[0] - start[0], goal[1] - start[1]))
    intervals, height = [], 0.0
    for sw, need in zip(swept, needs(start, goal, swept, margin=margin, sloped=sloped), strict=True):
        if need <= 0.0:   # beside the move, or passing above it anyway
            continue
        intervals.append((max(sw.s_a, 0.0), min(sw.s_b, length)))
        height = max(height, need)
    if not intervals:
        return Obstacles(pair=None, r_L=None, height=0.0, r_c=clearance, blocked=())
    pair = borders_for(intervals, length, n_borders, continuous=continuous)
    return Obstacles(pair=pair, r_L=steepness(pair, n_borders), height=height, r_c=height / length + clearance,
                     blocked=tuple(intervals))


def needs(start: FloatArray, goal: FloatArray, swept: list[Sweep], *, margin: float,
          sloped: bool = False) -> list[float]:
    """For each sweep, how far above the start plane (`sloped`: the line from start to goal, at its lowest point
    over the block) the TCP must pass for the part to clear the block by `margin` (eq. 2.12; `describe`'s H is
    their largest); -inf for a sweep beside the move."""
    length = float(np.hypot(goal[0] - start[0], goal[1] - start[1]))
    z0, rise = float(start[2]), float(goal[2] - start[2]) if sloped else 0.0
    out = []
    for sw in swept:
        if sw.s_b <= 0.0 or sw.s_a >= length:
            out.append(-math.inf)
            continue
        a, b = max(sw.s_a, 0.0), min(sw.s_b, length)
        line = z0 + rise * (a if rise > 0 else b) / length if rise else z0   # the line's lowest point over it
        out.append(sw.block.top + margin - sw.part.bottom - line)   # the part's bottom: TCP + part.bottom
    return out


def penetration(path: FloatArray, start: FloatArray, goal: FloatArray, swept: list[Sweep]) -> float:
    """How far a TCP path in the vertical plane through start and goal dips into a block.

    The path's footprint stays on the line (the DMP's lateral coordinate is zero), so a part is over a
    block exactly while the distance along the line is inside that pair's sweep interval; there the
    two boxes intersect when their Z ranges overlap.  Returns the largest penetration depth in Z,
    0 when the path is free.
    """
    if not swept or not len(path):
        return 0.0
    z = path[:, 2]
    # a sweep whose part passes above its block even at the path's lowest point cannot dip into it (rounding is
    # monotone: exact; the same IEEE sum on Python floats; a NaN waypoint makes the lowest point NaN, which keeps
    # every sweep, as the plain loop measures the others); one row per sweep left: (s_a, s_b, the part's bottom
    # and top, the block's bottom and top)
    lowest = float(z.min())
    rows = np.array([(sw.s_a, sw.s_b, sw.part.bottom, sw.part.top, sw.block.bottom, sw.block.top) for sw in swept
                     if not lowest + sw.part.bottom >= sw.block.top])
    if not len(rows):
        return 0.0
    s_a, s_b, part_bottom, part_top, block_bottom, block_top = rows.T[:, :, None]
    d = np.asarray(goal, float) - np.asarray(start, float)
    along = (path[:, :2] - start[:2]) @ (d[:2] / np.hypot(d[0], d[1]))
    bottom = z + part_bottom                                  # (sweeps, steps): each part's bottom along the path
    hit = (along > s_a) & (along < s_b) & (bottom < block_top) & (z + part_top > block_bottom)
    return float((block_top - bottom)[hit].max()) if hit.any() else 0.0


def clipped(swept: list[Sweep], lo: float, hi: float) -> list[Sweep]:
    """The sweeps restricted to lo < s < hi (a stretch of the move in which the hand keeps one set of parts)."""
    out = []
    for sw in swept:
        a, b = max(sw.s_a, lo), min(sw.s_b, hi)
        if a < b:
            out.append(Sweep(sw.part, sw.block, a, b))
    return out
