"""Where the blocks of stacks stand: their centres, their yaws, their footprints and the boxes they fill.

A block stands centred on its support, its bottom on the top of the one below (or the table), turned
by the yaw of its place (`world.stacks.Place`).  What a move between stacks must clear is every block
as the box it fills (`stack_boxes`), in the world's frame or in one turned about the vertical, where a
footprint turned from that frame's axes is bounded by its axis-aligned box (`footprint`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.world.grasps import turned
from dmptamp.world.obstacles import Box
from dmptamp.world.stacks import BlockSize, Scene


def block_poses(scene: Scene, stacks: Mapping[str, tuple[str, ...]]) -> dict[str, FloatArray]:
    """Each block's centre (x, y, z) where it stands centred on its support, its bottom on the one below."""
    poses = {}
    for place, tower in stacks.items():
        x, y = scene.xy(place)
        z = 0.0
        for block in tower:
            height = scene.blocks[block].H
            poses[block] = np.array([x, y, z + height / 2])
            z += height
    return poses


def block_yaws(scene: Scene, stacks: Mapping[str, tuple[str, ...]]) -> dict[str, float]:
    """Each block's yaw (degrees) where it stands square on its stack: its place's."""
    return {block: scene.yaw(place) for place, tower in stacks.items() for block in tower}


def footprint(size: BlockSize, yaw: float, margin: float) -> tuple[float, float]:
    """The half extents (x, y) of the bound of a block's footprint turned by `yaw` degrees, grown by `margin`
    (`grasps.turned`: exact at multiples of 90°)."""
    hx, hy = turned(Box((0.0, 0.0), (size.L / 2, size.W / 2), 0.0, 0.0), yaw).half
    return hx + margin, hy + margin


def rotated_xy(points: FloatArray, deg: float) -> FloatArray:
    """`points` ((2,), (3,) or (n, 3)) turned by `deg` degrees about the vertical through the origin (0: themselves)."""
    if deg == 0.0:
        return points
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    out = np.array(points, dtype=float)
    x, y = out[..., 0].copy(), out[..., 1].copy()
    out[..., 0], out[..., 1] = c * x - s * y, s * x + c * y
    return out


def stack_boxes(scene: Scene, stacks: Mapping[str, tuple[str, ...]], margin: float, *,
                without: str | None = None, frame: float = 0.0) -> dict[str, Box]:
    """Every block (but `without`) as the box it fills where it stands, in the frame turned by `frame` degrees.

    Each footprint, turned by its place's yaw less `frame`, is bounded and grown by `margin`.  These are what
    a move between stacks must clear, towers at their true heights.
    """
    boxes = {}
    yaws = block_yaws(scene, stacks)
    for block, centre in block_poses(scene, stacks).items():
        if block == without:
            continue
        size = scene.blocks[block]
        x, y = rotated_xy(centre[:2], -frame)
        boxes[block] = Box((float(x), float(y)), footprint(size, yaws[block] - frame, margin),
                           float(centre[2] - size.H / 2), float(centre[2] + size.H / 2))
    return boxes


def top_height(scene: Scene, stacks: Mapping[str, tuple[str, ...]], support: str) -> float:
    """The height (m) of the top of `support`: 0 for a place (the table), a block's top otherwise."""
    if scene.is_place(support):
        return 0.0
    pose = block_poses(scene, stacks)[support]
    return float(pose[2] + scene.blocks[support].H / 2)
