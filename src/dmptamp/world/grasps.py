"""Two grasp orientations (thesis ch. 4): the hand's yaw, and what a grasp in each yaw needs of its neighbours.

The hands of `world.hands` are described with their jaws closing along world Y: yaw 0°.  Turned
about the vertical through the TCP by ψ, a part (a box relative to the TCP, centre c, half extents
h) becomes the box R(ψ)c ± h' with the axis-aligned bound

    h'_x = |cos ψ| h_x + |sin ψ| h_y,    h'_y = |sin ψ| h_x + |cos ψ| h_y,

exact at multiples of 90° (ψ = 90°: jaws along X) and conservative in between.  A block standing
turned by β on the table has the same bound.  The discussion of thesis ch. 4 proposes the second
grasp, rotated by 90°, for layouts too dense for one orientation; it is chosen here from the
observed surroundings (`grounding`), and the task planner is told which neighbours each yaw needs
empty (`GraspRules`).

Neighbour requirements.  At the grasp pose of a cell, the open hand in yaw ψ reaches beside the
block it straddles: along its jaw axis by the fingers' outer faces.  A block on the neighbouring
cell at offset (Δcol · v_X, Δrow · v_Y) is in the way when its footprint — grown by the sweep's
footprint margin and by the cell noise of both cells, 2 e_v per axis (Table 3.4) — meets a part
whose bottom hangs below the block's top.  For the default pitch (0.10, 0.15) neither yaw needs
anything; at v_Y = 0.065 m, yaw 0° needs the cells beside it along Y empty and yaw 90° nothing.
These offsets are computed from each hand's own boxes (`needs`), never tabulated.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import BoolArray, FloatArray
from dmptamp.errors import InputError
from dmptamp.world.grid import CubeSize, GridSpec, Layout, State
from dmptamp.world.hands import HandGeometry, grasp_pose
from dmptamp.world.obstacles import Box

YAWS = (0.0, 90.0)          # degrees: the jaws along Y (the thesis' grasp), along X
YAW_TOLERANCE = 1.0         # degrees: a measured hand yaw this close to a grasp's is that yaw (no turn)
GRASP_MODES = ("auto", "fixed")
NEIGHBOURS = tuple((dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0))


def turned(box: Box, yaw: float) -> Box:
    """`box` (relative to the TCP) with the hand turned by `yaw` degrees about the vertical: its bound."""
    quarter = yaw / 90.0
    if quarter == round(quarter):               # exact for 0°, ±90°, 180°: no rounding of cos and sin
        k = int(round(quarter)) % 4
        (x, y), (hx, hy) = box.centre, box.half
        centre = ((x, y), (-y, x), (-x, -y), (y, -x))[k]
        half = (hx, hy) if k % 2 == 0 else (hy, hx)
        return Box(centre, half, box.bottom, box.top)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    (x, y), (hx, hy) = box.centre, box.half
    return Box((c * x - s * y, s * x + c * y), (abs(c) * hx + abs(s) * hy, abs(s) * hx + abs(c) * hy),
               box.bottom, box.top)


def turned_parts(parts: list[Box], yaw: float) -> list[Box]:
    """`turned` for each part (remembered: a hand has few parts and few yaws)."""
    return parts if yaw == 0.0 else list(_turned_parts(tuple(parts), yaw))


@functools.lru_cache(maxsize=256)
def _turned_parts(parts: tuple[Box, ...], yaw: float) -> tuple[Box, ...]:
    return tuple(turned(p, yaw) for p in parts)


def turning_parts(parts: list[Box], start: float, end: float, step: float = 5.0) -> list[Box]:
    """Boxes that hold each part while the hand turns from `start` to `end` degrees: the union of its
    bounds at angles at most `step` apart, grown by the chord error r (1 − cos(step/2)) of its far corner."""
    if start == end:
        return turned_parts(parts, start)
    return list(_turning_parts(tuple(parts), start, end, step))


@functools.lru_cache(maxsize=256)
def _turning_parts(parts: tuple[Box, ...], start: float, end: float, step: float) -> tuple[Box, ...]:
    n = max(1, math.ceil(abs(end - start) / step))
    angles = [start + (end - start) * i / n for i in range(n + 1)]
    out = []
    for part in parts:
        bounds = [turned(part, a) for a in angles]
        reach = math.hypot(abs(part.centre[0]) + part.half[0], abs(part.centre[1]) + part.half[1])
        grow = reach * (1 - math.cos(math.radians(abs(end - start) / n / 2)))
        lo = [min(b.centre[i] - b.half[i] for b in bounds) - grow for i in (0, 1)]
        hi = [max(b.centre[i] + b.half[i] for b in bounds) + grow for i in (0, 1)]
        out.append(Box(((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2), ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2),
                       part.bottom, part.top))
    return tuple(out)


def square_offset(yaw: float) -> float:
    """A block's yaw (degrees) relative to the nearest square orientation, in [−45°, 45°)."""
    return (yaw + 45.0) % 90.0 - 45.0


def nearest_turn(target: float, current: float) -> float:
    """The hand yaw equivalent to `target` for a two-jaw hand (period 180°) nearest to `current`,
    kept within ±135° of the hand's home (yaw 0°)."""
    yaw = current + ((target - current + 90.0) % 180.0 - 90.0)
    return yaw - 180.0 if yaw > 135.0 else yaw + 180.0 if yaw < -135.0 else yaw


def overlap_matrix(parts: list[Box], blocks: list[Box], at: FloatArray | tuple[float, float, float]) -> FloatArray:
    """Whether each part (relative to a TCP at `at`) and each block (in the table's frame) intersect, open
    intervals on every axis: a (parts, blocks) bool array."""
    if not parts or not blocks:
        return np.zeros((len(parts), len(blocks)), bool)
    x, y, z = (float(v) for v in at)
    pc = np.array([[p.centre[0] + x, p.centre[1] + y] for p in parts])
    ph = np.array([p.half for p in parts])
    pz = np.array([[p.bottom + z, p.top + z] for p in parts])
    bc, bh = np.array([b.centre for b in blocks]), np.array([b.half for b in blocks])
    bz = np.array([[b.bottom, b.top] for b in blocks])
    over = (np.abs(pc[:, None, :] - bc[None, :, :]) < ph[:, None, :] + bh[None, :, :]).all(axis=2)
    hit: FloatArray = over & (pz[:, None, 0] < bz[None, :, 1]) & (bz[None, :, 0] < pz[:, None, 1])
    return hit


def path_overlaps(parts: list[Box], blocks: list[Box], path: FloatArray) -> BoolArray:
    """Whether any part (relative to the TCP) meets any block with the TCP at each waypoint of `path`
    (n, 3): `overlap_matrix` for every waypoint at once, an (n,) bool array.  A part [l, h] meets a block
    [L, H] (open intervals) exactly where the TCP lies in the open box (L − h, H − l) on every axis."""
    path = np.asarray(path, float).reshape(-1, 3)
    if not parts or not blocks:
        return np.zeros(len(path), bool)
    lo = np.array([[p.centre[0] - p.half[0], p.centre[1] - p.half[1], p.bottom] for p in parts])
    hi = np.array([[p.centre[0] + p.half[0], p.centre[1] + p.half[1], p.top] for p in parts])
    b_lo = np.array([[b.centre[0] - b.half[0], b.centre[1] - b.half[1], b.bottom] for b in blocks])
    b_hi = np.array([[b.centre[0] + b.half[0], b.centre[1] + b.half[1], b.top] for b in blocks])
    forbidden_lo = (b_lo[None] - hi[:, None]).reshape(-1, 3)                 # (parts · blocks, 3)
    forbidden_hi = (b_hi[None] - lo[:, None]).reshape(-1, 3)
    inside = (path[:, None] > forbidden_lo) & (path[:, None] < forbidden_hi)
    hit: BoolArray = np.any(inside.all(axis=2), axis=1)
    return hit


def needs(hand: HandGeometry, grid: GridSpec, cube: CubeSize, grasp_height: float, yaw: float, *,
          margin: float, noise: float = 0.0) -> tuple[tuple[int, int], ...]:
    """The neighbour offsets (Δrow, Δcol) whose cells must be empty for a grasp or release in `yaw` (see
    the module docstring): the open hand at the grasp pose against a block on each neighbouring cell,
    grown by `margin` and by `noise` (e_v) for each of the two cells."""
    parts = turned_parts(hand.parts(None, grasp_height), yaw)
    grow = cube.L / 2 + margin + 2 * noise
    out = []
    for dr, dc in NEIGHBOURS:
        block = Box((dc * grid.v_x, dr * grid.v_y), (grow, grow), 0.0, cube.H)
        if overlap_matrix(parts, [block], (0.0, 0.0, grasp_height)).any():
            out.append((dr, dc))
    return tuple(out)


@dataclass(frozen=True)
class GraspRules:
    """Which cells must be empty for a grasp or release on each cell, per yaw (degrees): what the task
    planner must know (`task.sas`).  `needs[k]` belongs to `yaws[k]` and holds (Δrow, Δcol) offsets."""

    grid: GridSpec
    yaws: tuple[float, ...]
    needs: tuple[tuple[tuple[int, int], ...], ...]

    def __post_init__(self) -> None:
        if not self.yaws or len(self.yaws) != len(self.needs):
            raise InputError(f"grasp rules need one list of neighbours per yaw, got {self.yaws} and {self.needs}")

    @property
    def free(self) -> bool:
        """Some yaw needs nothing: every grasp can be made as planned without the rules."""
        return any(not n for n in self.needs)

    def neighbours(self, cell: str, k: int) -> list[str]:
        """The cells that yaw `yaws[k]` needs empty around `cell` (those on the grid)."""
        row, col = divmod(self.grid.index(cell) - 1, self.grid.cols)
        out = []
        for dr, dc in self.needs[k]:
            r, c = row + dr, col + dc
            if 0 <= r < self.grid.rows and 0 <= c < self.grid.cols:
                out.append(self.grid.cells[r * self.grid.cols + c])
        return out

    def describe(self) -> str:
        def axis(offsets: tuple[tuple[int, int], ...]) -> str:
            return ", ".join(f"({dr:+d} row, {dc:+d} col)" for dr, dc in offsets) or "nothing"
        return "; ".join(f"yaw {y:g}° needs {axis(n)} empty" for y, n in zip(self.yaws, self.needs, strict=True))


def grasp_rules(hand: HandGeometry, grid: GridSpec, cube: CubeSize, grasp_height: float, *, mode: str = "auto",
                margin: float, noise: float = 0.0) -> GraspRules:
    """The rules for `mode`: "auto" chooses among both yaws, "fixed" keeps the thesis' yaw 0°."""
    if mode not in GRASP_MODES:
        raise InputError(f"unknown grasp mode '{mode}'; choose one of {', '.join(GRASP_MODES)}")
    yaws = YAWS if mode == "auto" else YAWS[:1]
    return GraspRules(grid, yaws, tuple(needs(hand, grid, cube, grasp_height, y, margin=margin, noise=noise)
                                        for y in yaws))


TURN = (0.3, 0.7)   # a move turns the hand while the TCP is between these fractions of the way (high up)
IN_PLACE = 0.005    # m: a pick shorter than this is a turn in place over the block (a regrasp in another yaw)


def turn_in_place_clear(parts: list[Box], inner: float, others: list[Box], tcp: FloatArray) -> bool:
    """Whether the open hand can turn about the vertical through `tcp` without touching anything: each low
    part sweeps the ring between its nearest and farthest points from the axis, so the block between the
    jaws must lie within `inner` m of the axis, inside every part's nearest radius, and every other block
    outside every farthest one."""
    x, y = float(tcp[0]), float(tcp[1])
    near = min(_distance(p, 0.0, 0.0) for p in parts)
    far = max(math.hypot(abs(p.centre[0]) + p.half[0], abs(p.centre[1]) + p.half[1]) for p in parts)
    moved = [Box((b.centre[0] - x, b.centre[1] - y), b.half, b.bottom, b.top) for b in others]
    return inner < near and all(_distance(b, 0.0, 0.0) > far for b in moved)


def _distance(box: Box, x: float, y: float) -> float:
    """The distance from (x, y) to the box's footprint (0 inside)."""
    dx = max(abs(x - box.centre[0]) - box.half[0], 0.0)
    dy = max(abs(y - box.centre[1]) - box.half[1], 0.0)
    return math.hypot(dx, dy)


def turn_stretches(length: float) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """The distances along a move of `length` before, during and after the hand's turn."""
    return ((-math.inf, TURN[0] * length), (TURN[0] * length, TURN[1] * length), (TURN[1] * length, math.inf))


def yaw_profile(positions: FloatArray, start: FloatArray, goal: FloatArray, yaw_start: float,
                yaw_end: float) -> FloatArray:
    """The hand's yaw (degrees) at each waypoint of a move: `yaw_start` until the TCP is `TURN[0]` of the
    way along the line from start to goal, `yaw_end` after `TURN[1]`, a smoothstep in between."""
    if yaw_start == yaw_end:
        return np.full(len(positions), float(yaw_start))
    d = np.asarray(goal, float)[:2] - np.asarray(start, float)[:2]
    length = float(np.hypot(*d))
    if length < IN_PLACE:   # a turn in place: over the waypoints, i.e. over time
        along = np.linspace(0.0, 1.0, len(positions))
    else:
        along = (np.asarray(positions, float)[:, :2] - np.asarray(start, float)[:2]) @ (d / length) / length
    w = np.clip((along - TURN[0]) / (TURN[1] - TURN[0]), 0.0, 1.0)
    yaws: FloatArray = yaw_start + (yaw_end - yaw_start) * w * w * (3.0 - 2.0 * w)
    return yaws


def start_grasp(hand: HandGeometry, layout: Layout, state: State, grasp_height: float, *,
                margin: float = 0.003) -> tuple[FloatArray, float]:
    """Where and in which yaw the hand starts a task: over the first free cell whose blocks around leave
    the open hand clear, at yaw 0° if it can (the thesis' start, `hands.start_pose`), else at 90°; where
    no free cell is clear (dense layouts), one pitch beyond the grid's last column, then its first row."""
    if all(cube is not None for cube in state.values()):
        raise InputError("every cell holds a cube: there is no free cell for the hand to start over")
    block = Box((0.0, 0.0), (layout.cube.L / 2 + margin, layout.cube.L / 2 + margin), 0.0, layout.cube.H)
    blocks = [Box((float(x), float(y)), block.half, 0.0, block.top)
              for cell, cube in state.items() if cube is not None for x, y in [layout.xy(cell)]]
    grid = layout.grid
    spots = [grasp_pose(layout, cell, grasp_height) for cell in grid.cells if state[cell] is None]
    beside = ((grid.cells[grid.cols - 1::grid.cols], (grid.v_x, 0.0)), (grid.cells[:grid.cols], (0.0, -grid.v_y)))
    for cells, step in beside:
        spots += [grasp_pose(layout, cell, grasp_height) + [*step, 0.0] for cell in cells]
    for spot in spots:
        for yaw in YAWS:
            if not overlap_matrix(turned_parts(hand.parts(None, grasp_height), yaw), blocks, spot).any():
                return spot, yaw
    raise InputError(f"no place beside the blocks leaves the open {hand.name} clear in either yaw; use a larger pitch")
