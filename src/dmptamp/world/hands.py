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

* `PandaGeometry`, the Franka Emika Panda's hand, hand down: boxes measured on the collision
  geometry of the model that `sim.panda` loads (every vertex of its meshes), stored here so that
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


# -- the Franka Emika Panda's hand ----------------------------------------------------------------

# Measured on the collision geometry of the gymnasium-robotics Franka model (`sim.panda`), hand
# down, TCP `PANDA_TCP_OFFSET` below link7's origin: (centre x, y), (half x, y), bottom, top, in m
# relative to the TCP.  Another TCP offset moves every box along Z by the difference (to within
# 0.05 mm: the model's home posture points the hand down to within 2 mrad).
PANDA_TCP_OFFSET = 0.245
PANDA_WRIST = Box((-1.4010729049329651e-05, -0.016895758401535222), (0.0438824597173067, 0.07091355701959498),
                  0.13816603792162363, 0.1930445519737033)
PANDA_PALM = Box((-1.1119893948696724e-05, 0.0018646740659765126), (0.03162533033766185, 0.1022303926613919),
                 0.07197279669993673, 0.16388819272029076)
PANDA_FINGERS_CLOSED = (
    Box((1.0681700386538928e-05, -0.012734098212443014), (0.02000118716714694, 0.013734946015679591),
        -0.014895215745287516, 0.08245406201456462),
    Box((-1.0738287842482208e-05, 0.012792939550164055), (0.02000118716714694, 0.01380637933079014),
        -0.014907170157988925, 0.08245002888127251),
)
PANDA_FINGER_AXIS = (-1.0, 1.0)               # each finger slides along ±Y as its joint opens
PANDA_PAD_INSET = 0.0010134397806260864       # how far the pads reach past a finger's joint origin (m)
PANDA_FINGER_TRAVEL = 0.04                    # each finger's joint range is [0, 0.04] m
PALM_MARGIN = 0.01                            # m between a block's top and the palm at the grasp height


def lowered(box: Box, dz: float) -> Box:
    """`box` moved `dz` along Z (m)."""
    return box if dz == 0.0 else Box(box.centre, box.half, box.bottom + dz, box.top + dz)


@dataclass(frozen=True)
class PandaGeometry:
    """The Panda hand's collision boxes relative to the TCP, hand down (m).

    `finger_closed` are the two fingers' boxes at zero opening; a finger moves by its joint value
    along its slide direction `finger_axis` (±1 in Y).  `pad_inset` is how far the pads' innermost
    points reach past the finger's joint origin towards the centre, so that the gap between the
    pads is 2 q − 2 pad_inset.
    """

    tcp_offset: float = PANDA_TCP_OFFSET   # TCP below link7's origin, along the hand's axis

    def __post_init__(self) -> None:
        if isinstance(self.tcp_offset, bool) or not (np.isfinite(self.tcp_offset) and self.tcp_offset > 0):
            raise InputError(f"the Panda's TCP offset must be a positive distance in m, got {self.tcp_offset!r}")

    @property
    def name(self) -> str:
        """The hand's name, as `--robot` gives it."""
        return "panda"

    @property
    def _dz(self) -> float:
        return self.tcp_offset - PANDA_TCP_OFFSET

    @property
    def wrist(self) -> Box:
        """The wrist's collision box relative to the TCP (m), as measured on the model."""
        return lowered(PANDA_WRIST, self._dz)

    @property
    def palm(self) -> Box:
        """The palm's collision box relative to the TCP (m)."""
        return lowered(PANDA_PALM, self._dz)

    @property
    def finger_closed(self) -> tuple[Box, Box]:
        """The two fingers' collision boxes with the jaws closed, relative to the TCP (m)."""
        return (lowered(PANDA_FINGERS_CLOSED[0], self._dz), lowered(PANDA_FINGERS_CLOSED[1], self._dz))

    @property
    def finger_axis(self) -> tuple[float, float]:
        """Each finger's direction of opening along the hand's Y axis (−1 or +1)."""
        return PANDA_FINGER_AXIS

    @property
    def pad_inset(self) -> float:
        """How far the finger pads stand inside the fingers' collision boxes (m)."""
        return PANDA_PAD_INSET

    @property
    def open_gap(self) -> float:
        """The jaws' gap when fully open (m)."""
        return 2 * (PANDA_FINGER_TRAVEL - self.pad_inset)

    def fingers_at(self, opening: float) -> list[Box]:
        """The two fingers' boxes with each finger joint at `opening` (m) from closed.

        Args:
            opening: each finger joint's value (m), from 0 (closed) to 0.04 m (`PANDA_FINGER_TRAVEL`).

        Returns:
            The two fingers' boxes relative to the TCP (m).
        """
        return [Box((b.centre[0], b.centre[1] + sign * opening), b.half, b.bottom, b.top)
                for b, sign in zip(self.finger_closed, self.finger_axis, strict=True)]

    def finger_opening(self, width: float) -> float:
        """The finger joint value at which the pads touch a block `width` wide.

        Args:
            width: the block's width across the jaws (m).

        Returns:
            The joint value (m): half the width plus `pad_inset`.
        """
        return width / 2 + self.pad_inset

    @property
    def fingertip_reach(self) -> float:
        """How far the open fingertips hang below the TCP (m)."""
        return -min(f.bottom for f in self.fingers_at(PANDA_FINGER_TRAVEL))

    def parts(self, carried: CubeSize | None, grasp_height: float) -> list[Box]:
        """The hand, the wrist link and the two fingers (open, or closed on the carried block), then the block.

        Args:
            carried: the size of the block between the jaws (None: the hand is open and empty).
            grasp_height: how far the carried block's bottom lies below the TCP (m).

        Returns:
            The boxes relative to the TCP (m): the wrist link, the palm, the two fingers, then the carried block
                where there is one.
        """
        opening = PANDA_FINGER_TRAVEL if carried is None else self.finger_opening(carried.L)
        parts = [self.wrist, self.palm, *self.fingers_at(opening)]
        if carried is not None:
            parts.append(carried_box(carried, grasp_height))
        return parts

    def grasp_height(self, cube: CubeSize) -> float:
        """Table 3.2's 0.02 m, raised for blocks so tall that the palm would hit their top.

        The Panda's palm is only `palm.bottom` (≈ 0.072 m) above the TCP.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m).

        Returns:
            The TCP's height above the table (m): 0.02 m, or Ĥ + `PALM_MARGIN` − `palm.bottom` where that is more.
        """
        return max(GRASP_HEIGHT, cube.H + PALM_MARGIN - self.palm.bottom)

    def check_blocks(self, cube: CubeSize, grasp_height: float) -> None:
        """InputError when blocks of this size do not fit the Panda's open jaws, or are too tall for its palm.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m).
            grasp_height: the TCP height above the table at which the hand grasps them (m).

        Raises:
            InputError: the blocks are wider than the open jaws less 10 mm, or so tall at `grasp_height` that the
                palm would come within `PALM_MARGIN` of their top (exit code 2).
        """
        if cube.L > self.open_gap - 0.01:
            raise InputError(f"blocks of {cube.L} m are too wide for the Panda's jaws opening {self.open_gap:.3f} m")
        if cube.H + PALM_MARGIN > grasp_height + self.palm.bottom + 1e-9:
            raise InputError(f"blocks of {cube.H} m are too tall for the Panda at a grasp height of {grasp_height} m: "
                             f"its palm would be {grasp_height + self.palm.bottom:.3f} m above the table")

