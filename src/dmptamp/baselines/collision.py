"""Collision geometry of the hand among the blocks, for the sampling-based baseline and for clearances.

Everything is an axis-aligned box, stored as a (2, 3) array [lo, hi]: the hand keeps its orientation
and the blocks stand upright on their cells.  The hand's parts relative to the TCP are
`HandGeometry.parts` (`world.hands`) — the fingers (open, or closed on the carried block), the palm and
the carried block, with the dimensions `sim.gripper` builds the MuJoCo hand from — and the obstacles are
the other blocks and the table top (`world.grid.table_extent`), so the checker and the simulator share
one geometry.

Two boxes a, b are closer than m on every axis (b grown by m in the L∞ sense meets a) iff

    a_lo < b_hi + m  and  b_lo < a_hi + m      on every axis;

with a a hand part displaced by the TCP p, that is a box of p (`Scene.forbidden`).  Their Euclidean
distance is ‖max(0, b_lo − a_hi, a_lo − b_hi)‖ (per axis, then the norm), exact for axis-aligned boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmptamp.world.grid import TABLE_THICKNESS, Layout, State, cube_cells, table_extent
from dmptamp.world.hands import HandGeometry
from dmptamp.world.obstacles import Box


def box_bounds(box: Box) -> np.ndarray:
    """[lo, hi] of an `obstacles.Box`, shape (2, 3)."""
    (cx, cy), (hx, hy) = box.centre, box.half
    return np.array([[cx - hx, cy - hy, box.bottom], [cx + hx, cy + hy, box.top]])


def block_bounds(layout: Layout, cell: str) -> np.ndarray:
    """A block standing on `cell`."""
    x, y = layout.xy(cell)
    half = layout.cube.L / 2
    return np.array([[x - half, y - half, 0.0], [x + half, y + half, layout.cube.H]])


def table_bounds(layout: Layout) -> np.ndarray:
    """The table top of the simulated scene: its upper face is Z = 0."""
    centre, half = table_extent(layout)
    return np.array([[*(centre - half), -TABLE_THICKNESS], [*(centre + half), 0.0]])


@dataclass(frozen=True)
class Scene:
    """A moving hand (boxes relative to the TCP) among fixed obstacles, `blocks` of them blocks (first)
    and the rest the table."""

    moving: np.ndarray      # (m, 2, 3)
    obstacles: np.ndarray   # (n, 2, 3)
    blocks: int

    def forbidden(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """The TCP positions at which the hand comes closer than `margin` to an obstacle: the open boxes
        (lo, hi), each (k, 3), one for every (part, obstacle) pair — their Minkowski difference, grown by
        `margin`.  A part [a_lo, a_hi] + p meets [b_lo, b_hi] within m iff b_lo − a_hi − m < p < b_hi − a_lo + m."""
        lo = self.obstacles[None, :, 0] - self.moving[:, None, 1] - margin
        hi = self.obstacles[None, :, 1] - self.moving[:, None, 0] + margin
        return lo.reshape(-1, 3), hi.reshape(-1, 3)

    def free(self, tcp: np.ndarray, margin: float) -> bool:
        """No part of the hand at `tcp` comes closer than `margin` to any obstacle."""
        lo, hi = self.forbidden(margin)
        return not ((lo < tcp) & (tcp < hi)).all(axis=1).any()

    def clearance(self, path: np.ndarray, step: float = 0.001) -> float:
        """Smallest Euclidean distance (m) between the hand along the polyline `path` (n, 3), taken at
        most `step` apart, and any block; 0 on contact."""
        if self.blocks == 0:
            return float("inf")
        points = densify(np.asarray(path, float), step)
        lo = self.moving[None, :, None, 0] + points[:, None, None, :]   # (n, m, 1, 3)
        hi = self.moving[None, :, None, 1] + points[:, None, None, :]
        blocks = self.obstacles[: self.blocks]
        gap = np.maximum(0.0, np.maximum(blocks[None, None, :, 0] - hi, lo - blocks[None, None, :, 1]))
        return float(np.sqrt((gap**2).sum(axis=3)).min())


def densify(path: np.ndarray, step: float) -> np.ndarray:
    """The polyline `path` with points inserted so that neighbours are at most `step` apart."""
    pieces = np.maximum(1, np.ceil(np.linalg.norm(np.diff(path, axis=0), axis=1) / step).astype(int))
    segments = [a + np.linspace(0.0, 1.0, k, endpoint=False)[:, None] * (b - a)
                for a, b, k in zip(path[:-1], path[1:], pieces, strict=True)]
    return np.vstack([*segments, path[-1:]])


def pick_scene(layout: Layout, state: State, gripper: HandGeometry, grasp_height: float) -> Scene:
    """The open hand among every block of `state` (the one it is about to grasp included)."""
    return _scene(layout, sorted(cube_cells(state).values()), gripper.parts(None, grasp_height))


def place_scene(layout: Layout, state: State, cube: str, gripper: HandGeometry, grasp_height: float) -> Scene:
    """The hand closed on `cube` (carried along) among the other blocks of `state`."""
    cells = sorted(cell for name, cell in cube_cells(state).items() if name != cube)
    return _scene(layout, cells, gripper.parts(layout.cube, grasp_height))


def _scene(layout: Layout, cells: list[str], parts: list[Box]) -> Scene:
    obstacles = np.array([*(block_bounds(layout, c) for c in cells), table_bounds(layout)])
    return Scene(np.array([box_bounds(p) for p in parts]), obstacles, len(cells))
