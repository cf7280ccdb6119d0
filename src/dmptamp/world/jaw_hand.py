"""A two-finger hand measured on its model, as the world-aligned boxes relative to the TCP that planning clears.

The Franka hand of the Panda and of the built-in arms, or the hand of a user's arm (`MeasuredHand`).

Nothing here needs a simulator: `sim.hand_geometry` measures, this module holds the numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmptamp.errors import InputError
from dmptamp.world.grid import CubeSize
from dmptamp.world.hands import GRASP_HEIGHT, carried_box
from dmptamp.world.obstacles import Box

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
TIP_CLEARANCE = 0.003                         # m between the open fingertips and the table at the grasp height


@dataclass(frozen=True)
class MeasuredHand:
    """A two-finger hand's collision boxes relative to the TCP, hand down, as measured on a compiled model.

    Measured by `sim.hand_geometry`; each finger's joint opens from 0 (closed) to `finger_travel` (m).
    """

    wrist: Box
    palm: Box
    finger_closed: tuple[Box, Box]
    finger_axis: tuple[float, float]
    pad_inset: float
    finger_travel: float = PANDA_FINGER_TRAVEL

    def numbers(self) -> list[float]:
        """The 28 numbers of the hand, as a user arm's measurement is cached beside the policy.

        Returns:
            Each box's centre, half sizes, bottom and top (wrist, palm, the two fingers), then the fingers' axis,
                the pad inset and the travel.
        """
        boxes = (self.wrist, self.palm, *self.finger_closed)
        return [v for b in boxes for v in (*b.centre, *b.half, b.bottom, b.top)] + [
            *self.finger_axis, self.pad_inset, self.finger_travel]

    @classmethod
    def of_numbers(cls, numbers: Sequence[float]) -> MeasuredHand:
        """The hand that `numbers` gave (ValueError for any other count)."""
        if len(numbers) != 28:
            raise ValueError(f"a measured hand is 28 numbers, got {len(numbers)}")
        v = [float(x) for x in numbers]
        wrist, palm, left, right = (Box((v[i], v[i + 1]), (v[i + 2], v[i + 3]), v[i + 4], v[i + 5])
                                    for i in range(0, 24, 6))
        return cls(wrist, palm, (left, right), (v[24], v[25]), v[26], v[27])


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
    measured: MeasuredHand | None = None   # another hand's boxes (a user's arm); None: the Panda's table

    def __post_init__(self) -> None:
        if isinstance(self.tcp_offset, bool) or not (np.isfinite(self.tcp_offset) and self.tcp_offset > 0):
            raise InputError(f"the Panda's TCP offset must be a positive distance in m, got {self.tcp_offset!r}")

    @property
    def name(self) -> str:
        """The hand's name, as `--robot` gives it."""
        return "panda"

    @property
    def label(self) -> str:
        """The robot's name in messages."""
        return "Panda"

    @property
    def _dz(self) -> float:
        return self.tcp_offset - PANDA_TCP_OFFSET

    @property
    def wrist(self) -> Box:
        """The wrist's collision box relative to the TCP (m), as measured on the model."""
        return self.measured.wrist if self.measured else lowered(PANDA_WRIST, self._dz)

    @property
    def palm(self) -> Box:
        """The palm's collision box relative to the TCP (m)."""
        return self.measured.palm if self.measured else lowered(PANDA_PALM, self._dz)

    @property
    def finger_closed(self) -> tuple[Box, Box]:
        """The two fingers' collision boxes with the jaws closed, relative to the TCP (m)."""
        if self.measured:
            return self.measured.finger_closed
        return (lowered(PANDA_FINGERS_CLOSED[0], self._dz), lowered(PANDA_FINGERS_CLOSED[1], self._dz))

    @property
    def finger_axis(self) -> tuple[float, float]:
        """Each finger's direction of opening along the hand's Y axis (−1 or +1)."""
        return self.measured.finger_axis if self.measured else PANDA_FINGER_AXIS

    @property
    def pad_inset(self) -> float:
        """How far the finger pads stand inside the fingers' collision boxes (m)."""
        return self.measured.pad_inset if self.measured else PANDA_PAD_INSET

    @property
    def finger_travel(self) -> float:
        """Each finger joint's range, from 0 (closed) (m)."""
        return self.measured.finger_travel if self.measured else PANDA_FINGER_TRAVEL

    @property
    def open_gap(self) -> float:
        """The jaws' gap when fully open (m)."""
        return 2 * (self.finger_travel - self.pad_inset)

    def fingers_at(self, opening: float) -> list[Box]:
        """The two fingers' boxes with each finger joint at `opening` (m) from closed.

        Args:
            opening: each finger joint's value (m), from 0 (closed) to `finger_travel` (the Panda's 0.04 m).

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
        return -min(f.bottom for f in self.fingers_at(self.finger_travel))

    def parts(self, carried: CubeSize | None, grasp_height: float) -> list[Box]:
        """The hand, the wrist link and the two fingers (open, or closed on the carried block), then the block.

        Args:
            carried: the size of the block between the jaws (None: the hand is open and empty).
            grasp_height: how far the carried block's bottom lies below the TCP (m).

        Returns:
            The boxes relative to the TCP (m): the wrist link, the palm, the two fingers, then the carried block
                where there is one.
        """
        opening = self.finger_travel if carried is None else self.finger_opening(carried.L)
        parts = [self.wrist, self.palm, *self.fingers_at(opening)]
        if carried is not None:
            parts.append(carried_box(carried, grasp_height))
        return parts

    def grasp_height(self, cube: CubeSize) -> float:
        """Table 3.2's 0.02 m, raised where the palm would hit a block's top or the fingertips the table.

        The Panda's palm is only `palm.bottom` (≈ 0.072 m) above the TCP; its fingertips hang 15 mm below it.

        Args:
            cube: the blocks' size (L̂ × Ĥ, m).

        Returns:
            The TCP's height above the table (m): 0.02 m, Ĥ + `PALM_MARGIN` − `palm.bottom`, or `fingertip_reach` +
                `TIP_CLEARANCE`, whichever is most.
        """
        return max(GRASP_HEIGHT, cube.H + PALM_MARGIN - self.palm.bottom, self.fingertip_reach + TIP_CLEARANCE)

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
            raise InputError(f"blocks of {cube.L} m are too wide for the {self.label}'s jaws opening "
                             f"{self.open_gap:.3f} m")
        if cube.L < -2 * self.pad_inset + 0.002:
            raise InputError(f"blocks of {cube.L} m are too narrow for the {self.label}'s jaws, which close only to "
                             f"{-2 * self.pad_inset:.3f} m")
        if cube.H + PALM_MARGIN > grasp_height + self.palm.bottom + 1e-9:
            raise InputError(f"blocks of {cube.H} m are too tall for the {self.label} at a grasp height of "
                             f"{grasp_height} m: "
                             f"its palm would be {grasp_height + self.palm.bottom:.3f} m above the table")

