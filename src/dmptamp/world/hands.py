"""The hands' geometry that planning and grounding need: collision boxes, grasp height and poses.

Nothing here needs a simulator.  A hand is described relative to its tool-centre point (TCP),
midway between the finger pads, with the jaws closing along world Y and the fingers pointing down.
Its parts are world-aligned boxes (`obstacles.Box`) relative to the TCP: open, or closed on a
carried block, which is then the last part (its bottom `grasp_height` below the TCP).  The
obstacle sweep (`world.obstacles`) and the collision check of `grounding` use exactly these boxes;
the simulator (`sim.gripper`, `sim.panda`) builds its hands from the same numbers.

Two hands are known:

* `GripperGeometry`, the floating parallel-jaw gripper::

              palm  (bottom face at z = +finger_length)
           ┌──────────┐
           │ │      │ │   two fingers, inner faces (the pads) at y = ±q, q = half the jaw gap
           │ │      │ │   the jaws close along world Y (thesis ch. 4)
           │ │  +   │ │   + = TCP
           └─┘      └─┘   fingertips at z = −finger_reach

* `PandaGeometry` (`world.jaw_hand`), the Franka Emika Panda's hand, hand down: boxes measured on the
  collision geometry of the model that `sim.panda` loads (every vertex of its meshes), stored so that
  planning needs no MuJoCo; `tests/test_sim_panda.py` measures them again on the compiled model.

Any object with `name`, `parts`, `grasp_height` and `check_blocks` (the `HandGeometry` protocol)
can stand for another robot's hand.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.world.grid import CubeSize, Layout, State
from dmptamp.world.obstacles import Box

GRASP_HEIGHT = 0.02  # h_grasp: TCP height above the table when grasping and releasing (Table 3.2)


class HandGeometry(Protocol):
    """What the grounding needs of a hand: its boxes and the height at which it grasps."""

    @property
    def name(self) -> str:
        """The hand's name, as `--robot` gives it."""

    def parts(self, carried: CubeSize | None, grasp_height: float) -> list[Box]:
        """The hand as world-aligned boxes relative to the TCP: open, or closed on the carried block.

        Args:
            carried: the size of the block between the jaws (None: the hand is open and empty).
            grasp_height: how far the carried block's bottom lies below the TCP (m).

        Returns:
            The hand's boxes relative to the TCP (m); the carried block, where there is one, is the last part.
        """

    def grasp_height(self, cube: CubeSize) -> float:
        """The TCP height above the table at which this hand grasps and releases blocks of `cube`.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m).

        Returns:
            The TCP's height above the table (m).
        """

    def check_blocks(self, cube: CubeSize, grasp_height: float) -> None:
        """Raise `InputError` when blocks of `cube` do not fit between the open jaws or under the palm.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m).
            grasp_height: the TCP height above the table at which the hand grasps them (m).

        Raises:
            InputError: the blocks are too wide for the open jaws, or too tall for the palm (exit code 2).
        """


def carried_box(carried: CubeSize, grasp_height: float) -> Box:
    """The carried block relative to the TCP: centred between the pads, its bottom `grasp_height` below."""
    return Box((0.0, 0.0), (carried.L / 2, carried.L / 2), -grasp_height, carried.H - grasp_height)


def grasp_pose(layout: Layout, cell: str, grasp_height: float = GRASP_HEIGHT) -> FloatArray:
    """The TCP position for grasping or releasing a block on `cell`.

    Args:
        layout: the task's geometry: where the cells are.
        cell: the cell's name, e.g. ``cell11``.
        grasp_height: the TCP's height above the table (m; default h_grasp = 0.02 m, Table 3.2).

    Returns:
        The TCP position (x, y, z) in m: over the cell's centre, `grasp_height` above the table.

    Raises:
        InputError: `cell` is not a cell of the layout's grid (exit code 2).
    """
    return np.array([*layout.xy(cell), grasp_height])


def start_pose(layout: Layout, state: State, grasp_height: float = GRASP_HEIGHT) -> FloatArray:
    """Where a task's first pick starts: the grasp pose over the first free cell.

    Args:
        layout: the task's geometry: where the cells are.
        state: the initial configuration, cell → cube (None: air).
        grasp_height: the TCP's height above the table (m; default h_grasp = 0.02 m, Table 3.2).

    Returns:
        The TCP position (x, y, z) in m over the first free cell, row-major.

    Raises:
        InputError: every cell holds a cube (exit code 2).
    """
    free = [cell for cell in layout.grid.cells if state[cell] is None]
    if not free:
        raise InputError("every cell holds a cube: there is no free cell for the hand to start over")
    return grasp_pose(layout, free[0], grasp_height)


# -- the floating gripper ------------------------------------------------------------------------

@dataclass(frozen=True)
class GripperGeometry:
    """Dimensions (m) of the floating gripper (see the module docstring).

    finger_length reaches from the TCP up to the palm: at the grasp height 0.02 m the palm is
    0.13 m above the table, clear of the tallest blocks of Table 3.4 (0.112 m).
    finger_reach is how far the fingertips hang below the TCP: 0.008 m above the table at
    the grasp height, so the fingers never touch the table while grasping.
    """

    finger_length: float = 0.11
    finger_reach: float = 0.012
    finger_width: float = 0.02       # along X
    finger_thickness: float = 0.01   # along Y
    open_gap: float = 0.08           # distance between the pads when open
    palm_height: float = 0.02

    def __post_init__(self) -> None:
        values = [getattr(self, f.name) for f in fields(self)]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            raise InputError(f"{type(self).__name__} takes numbers only: {self}")
        if not all(np.isfinite(values)) or min(values) <= 0:
            raise InputError(f"the {self.name}'s dimensions, masses, gains and forces must be positive and finite: "
                             f"{self}")
        if self.finger_reach >= self.finger_length:
            raise InputError("the fingertips must hang below the TCP by less than the finger length")

    @property
    def name(self) -> str:
        """The hand's name, as `--robot` gives it."""
        return "gripper"

    @property
    def max_block_width(self) -> float:
        """Widest block the open jaws straddle with 5 mm to spare on each side."""
        return self.open_gap - 0.01

    @property
    def palm_half_width(self) -> float:
        """Half the palm's extent along the jaw axis (Y)."""
        return self.open_gap / 2 + self.finger_thickness + 0.005

    def parts(self, carried: CubeSize | None, grasp_height: float) -> list[Box]:
        """Two fingers (open, or closed on the carried block), the palm, and the carried block.

        Args:
            carried: the size of the block between the jaws (None: the hand is open and empty).
            grasp_height: how far the carried block's bottom lies below the TCP (m).

        Returns:
            The boxes relative to the TCP (m): the two fingers, the palm, then the carried block where there is one.
        """
        pad = carried.L / 2 if carried is not None else self.open_gap / 2
        finger_y = pad + self.finger_thickness / 2
        fingers = [Box((0.0, sign * finger_y), (self.finger_width / 2, self.finger_thickness / 2),
                       -self.finger_reach, self.finger_length) for sign in (1, -1)]
        palm = Box((0.0, 0.0), (self.finger_width, self.palm_half_width),
                   self.finger_length, self.finger_length + self.palm_height)
        parts = [*fingers, palm]
        if carried is not None:
            parts.append(carried_box(carried, grasp_height))
        return parts

    def grasp_height(self, cube: CubeSize) -> float:
        """Table 3.2's 0.02 m for every block: the palm clears the tallest blocks of Table 3.4.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m); the height is the same for all.

        Returns:
            The TCP's height above the table, 0.02 m (`GRASP_HEIGHT`).
        """
        return GRASP_HEIGHT

    def check_blocks(self, cube: CubeSize, grasp_height: float) -> None:
        """The blocks fit between the jaws and under the palm.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m).
            grasp_height: the TCP height above the table at which the hand grasps them (m).

        Raises:
            InputError: the blocks are wider than `max_block_width`, or at least as tall as the palm stands above
                the table at `grasp_height` (exit code 2).
        """
        if cube.L > self.max_block_width:
            raise InputError(f"blocks of {cube.L} m are too wide for jaws opening {self.open_gap} m")
        if cube.H >= grasp_height + self.finger_length:
            raise InputError(f"blocks of {cube.H} m are too tall: the palm is {grasp_height + self.finger_length} m "
                             "above the table at the grasp height")
