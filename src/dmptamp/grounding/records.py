"""What grounding gives: hand paths, grounded actions, situations, and the blocks as boxes.

A `Motion` (one hand path and the situation it was asked for), a `GroundedAction` (an action's pick and
place), a `Situation` (a move before the policy is asked), and the blocks as boxes (`block_boxes`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from dmptamp.arrays import FloatArray
from dmptamp.control.execution import PickPlace
from dmptamp.io import JSONObject
from dmptamp.motion.trajectory import MOTION_TIME, Trajectory, pick_duration, timed
from dmptamp.task.strips import Action
from dmptamp.world.grasps import turned, yaw_profile
from dmptamp.world.grid import CubeSize
from dmptamp.world.obstacles import Box, Obstacles, Sweep

TABLE_TOLERANCE = 0.002  # how far (m) the lowest part may press below the table top (contact compliance)


@dataclass(frozen=True)
class Motion:
    """One hand path: the situation the policy was asked for and the T + 1 TCP positions it gave."""

    kind: str                     # "pick" or "place"; "turn": a pick that only turns the hand over its block
    positions: FloatArray         # (T+1, 3)
    r_c: float
    r_L: float
    obstacles: Obstacles
    corrections: int              # how often r_c was raised after the collision check
    seconds: float                # compute time: obstacle description + policy + DMP + check (`trajectory`: duration)
    yaw_start: float = 0.0        # the hand's yaw (degrees, `world.grasps`) at the start and at the end
    yaw_end: float = 0.0
    rise: float = 0.0             # m: a pick that first rose straight up where the hand stood (`MotionCore.motion`)

    @property
    def yaws(self) -> FloatArray:
        """The hand's yaw (degrees) at each waypoint: constant, or turning mid-move (`grasps.yaw_profile`)."""
        return yaw_profile(self.positions, self.positions[0], self.positions[-1], self.yaw_start, self.yaw_end)

    def trajectory(self, duration: float = MOTION_TIME) -> Trajectory:
        """This path in time, played over `duration` s: time stamps, velocities, accelerations (`motion.trajectory`).

        Args:
            duration: how long the hand takes (s); the simulator's `SimSettings.motion_time` by default.

        Returns:
            The TCP trajectory, with the hand's yaw and its rate.
        """
        return timed(self.positions, duration, self.yaws)

    def to_json(self) -> JSONObject:
        """The motion's situation and shape as the run JSON writes them (positions left out)."""
        return {"kind": self.kind, "r_c": self.r_c, "r_L": self.r_L, "corrections": self.corrections,
                "seconds": self.seconds, "yaw": self.yaw_end, "positions": self.positions.tolist()}


@dataclass(frozen=True)
class GroundedAction:
    """A symbolic action with the hand paths that carry it out: its `pick` and its `place` `Motion`."""

    action: Action
    pick: Motion
    place: Motion

    @property
    def seconds(self) -> float:
        """Motion planning of the pick and the place together (s)."""
        return self.pick.seconds + self.place.seconds

    def trajectories(self, motion_time: float = MOTION_TIME) -> tuple[Trajectory, Trajectory]:
        """The pick and the place in time, as the simulator plays them.

        The place takes `motion_time` s, the pick goes at the same pace (longer where it first rose straight up).

        Args:
            motion_time: the place path's duration (s); the simulator's `SimSettings.motion_time` by default.

        Returns:
            The pick's and the place's TCP trajectories.
        """
        n_pick, n_place = len(self.pick.positions), len(self.place.positions)
        return (self.pick.trajectory(pick_duration(n_pick, n_place, motion_time)), self.place.trajectory(motion_time))

    def to_json(self) -> JSONObject:
        """The pick and place motions as the run JSON writes them."""
        return {"action": str(self.action), "pick": self.pick.to_json(), "place": self.place.to_json()}

    def pickplace(self, source: str | None, *, label: str = "") -> PickPlace:
        """What a `tamp.World` executes of it: its paths and yaws, from `source` (None: a cube on no cell).

        Args:
            source: the cell the cube is picked from; None for a cube on no cell.
            label: what goes before the action in a recorder's caption (e.g. the plan step).

        Returns:
            The pick-and-place to execute: both paths (m), the cube, its source and target, and the hand's yaw
            at every waypoint (degrees).
        """
        return PickPlace(self.pick.positions, self.place.positions, self.action.cube, source, self.action.target,
                         pick_yaw=self.pick.yaws, place_yaw=self.place.yaws, label=label)


@dataclass(frozen=True)
class Situation:
    """A move before the policy is asked: its ends, the hand's parts, their sweeps and the description."""

    start: FloatArray
    goal: FloatArray
    parts: list[Box]
    swept: list[Sweep]
    obst: Obstacles
    yaws: tuple[float, float]     # the hand's yaw at the start and at the end (degrees)
    seconds: float                # the sweep and the description
    blocks: tuple[Box, ...] = ()  # every block the move was described among


def block_boxes(positions: dict[str, FloatArray], size: CubeSize, margin: float,
                yaws: dict[str, float] | None = None) -> dict[str, Box]:
    """Each block as a box standing on the table, its footprint grown by `margin` (m).

    A block turned by its yaw (degrees) is bounded by the box of `grasps.turned`.
    """
    yaws = yaws or {}
    return {name: Box((float(p[0]), float(p[1])), _grown_half(size.L, float(yaws.get(name, 0.0)), margin), 0.0,
                      size.H) for name, p in positions.items()}


@functools.lru_cache(maxsize=1024)
def _grown_half(side: float, yaw: float, margin: float) -> tuple[float, float]:
    """The half extents of a block's footprint (`side` square), turned by `yaw` and grown by `margin`.

    Remembered: most blocks stand square to the grid, and share one entry (observed yaws churn through the rest).
    """
    box = turned(Box((0.0, 0.0), (side / 2, side / 2), 0.0, 1.0), yaw)
    return (box.half[0] + margin, box.half[1] + margin)
