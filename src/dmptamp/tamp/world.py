"""What the online loop acts in and observes (`World`), and someone else acting on it meanwhile (`Disturbance`).

`sim.Simulation` is one `World`, a real robot with perception can be another; a `Disturbance` is e.g. fault
injection.
"""

from __future__ import annotations

from typing import Generic, Protocol, TypeVar

from dmptamp.arrays import FloatArray
from dmptamp.control.execution import PickPlace, Reactions
from dmptamp.world.grid import Layout
from dmptamp.world.observation import ActionReport, CubePose, Observation, SuccessCriteria


class World(Protocol):
    """What the online loop needs of the world it acts in (`sim.Simulation` is one)."""

    @property
    def layout(self) -> Layout:
        """The grid and where its cells are."""

    @property
    def criteria(self) -> SuccessCriteria:
        """The thresholds of the success check and the observation."""

    @property
    def tcp(self) -> FloatArray:
        """Where the hand's tool-centre point is now."""

    @property
    def hand_yaw(self) -> float:
        """The hand's yaw about the vertical now (degrees; 0: jaws along Y)."""

    def cube_poses(self) -> dict[str, CubePose]:
        """Every cube's current pose.

        Returns:
            Cube → its `CubePose` (the centre's position in m and the rotation matrix).
        """

    def observe(self) -> Observation:
        """The symbolic state the world shows now (which cube is on which cell).

        Returns:
            The observation: cell → cube (None: air), and the cubes on no cell (`elsewhere`).
        """

    def execute_pickplace(self, move: PickPlace, *, pad_friction: float | None = None,
                          reactions: Reactions | None = None) -> ActionReport:
        """Carry out `move` and report how it went.

        Args:
            move: `pickplace source target cube` along its two paths, the hand turned by its yaws.
            pad_friction: overrides the pads' friction for this grasp (fault injection; None: unchanged).
            reactions: what the robot's controller may ask during the motion: a new target, a detour (a world
                that cannot tell may ignore them).

        Returns:
            The report: the verdict on the action (`ActionVerdict`), the TCP's tracking of the paths, and the
                simulated and wall-clock times it took (s).
        """


W = TypeVar("W", bound=World, contravariant=True)


class Disturbance(Protocol, Generic[W]):
    """Someone else acting on the world while the robot works (`sim.faults.FaultInjector`)."""

    def grasp_friction(self, cube: str) -> float | None:
        """An action on `cube` is about to be executed: the pads' friction for its grasp (None: unchanged)."""

    def after_action(self, world: W, cube: str) -> None:
        """The action on `cube` is over and observed; the hand stands open until the next one."""
