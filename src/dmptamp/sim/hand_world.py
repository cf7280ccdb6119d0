"""The MuJoCo world an action runs in: blocks, a hand (`sim.hand`), and the steps that move it.

`HandWorld` is what every simulator of dmptamp shares, whatever its scene (the grid's `Simulation`, the
stacks' `StackSimulation`): it compiles a scene with the open hand at its start and lets it settle;
it servoes the TCP along a path (`follow`: the target of each step's start time, the segment's
velocity fed forward), holds, closes and opens the jaws; and every physics step (`step`) feeds the
contact watch and shows the recorder, and lets a subclass move the surroundings on around it.
What an action is and how it is judged is the simulator's (`sim.simulation`).

Sleep (`SimSettings.sleep`, on by default): MuJoCo puts a block whose velocity stays below its sleep
tolerance (`SLEEP_TOLERANCE`) to sleep and skips it (kinematics, collisions between sleeping blocks, the
solver) until an awake body touches it — the hand, a carried block, the intruding forearm — or its position is
written (a fault's `_put`).  The hand is actuated and never sleeps.  Most blocks stand still during most of an
action: the physics step takes well under half the time.  In the seven experiments of docs/results.md every
count of the JSON is the one measured with every body awake; poses, r_c, grasp yaws and the tracking differ in
their last digits.
"""

from __future__ import annotations

import time
from typing import Protocol

import mujoco
import numpy as np

from dmptamp.errors import ExecutionError, InputError
from dmptamp.sim.monitor import ContactWatch
from dmptamp.sim.paths import checked_path, checked_yaws
from dmptamp.sim.settings import SimSettings
from dmptamp.world.observation import CubePose

__all__ = ["HandWorld", "Recorder"]

RESET_SETTLE_TIME = 0.1  # s simulated after a reset so that an action starts from rest
RESET_MOVE = 0.002       # m a block may shift sideways at a reset (a tower's blocks settle down); more: pushed
SLEEP_TOLERANCE = 1e-5   # MuJoCo's weighted velocity under which a block may sleep; its default 1e-3 froze a block
                         # settling on a tower 0.31 mm off (0.001 mm awake, 0.002 mm at 1e-5), as fast (docs/results.md)


class Recorder(Protocol):
    """Anything that wants to see every simulation step (e.g. `render.VideoRecorder`)."""

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None:
        """See the state after one physics step of `model` in `data`, captioned with the action and its phase."""


class HandWorld:
    """A compiled scene of blocks and one hand, stepped and servoed (module docstring); `model` and `data` are
    MuJoCo's, for reading.  A subclass sets `settings`, `recorder`, `render_s` and `dynamic`, then `_load`s a scene.
    """

    settings: SimSettings
    recorder: Recorder | None
    render_s: float                # s of wall clock in the recorder (video, viewer): no action's, no run's time
    model: mujoco.MjModel
    data: mujoco.MjData
    cubes: list[str]
    caption: str

    def _load(self, xml: str, cubes: list[str], tcp: np.ndarray, yaw: float) -> None:
        """Compile the scene `xml` holding `cubes`, put the open hand at `tcp` turned by `yaw`, let it settle."""
        s = self.settings
        self.model = mujoco.MjModel.from_xml_string(xml)
        if s.sleep:
            self.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
            self.model.opt.sleep_tolerance = SLEEP_TOLERANCE
        self.data = mujoco.MjData(self.model)
        self._unstable = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC]   # a live view: read every step
        self.cubes = cubes
        self._cube_body = {c: self.model.body(c).id for c in self.cubes}
        self._hand = s.hand.controller(self.model, s.timestep)
        self._hand.place(self.data, tcp, yaw)
        self._watch: ContactWatch | None = None
        self.caption = ""
        placed = {c: self.model.body_pos[b] for c, b in self._cube_body.items()}   # where the scene put them
        self.hold(RESET_SETTLE_TIME, "reset")  # the cubes sink into their contacts (≈ 0.1 mm)
        moved = sorted(c for c, p in self.cube_positions().items() if np.linalg.norm((p - placed[c])[:2]) > RESET_MOVE)
        if moved:   # an arm too large for the grid, or standing too close: it sweeps the blocks away
            raise InputError(f"the robot's starting posture moves {', '.join(moved)}: use a smaller arm, or one "
                             "whose base stands farther from the grid")

    @property
    def tcp(self) -> np.ndarray:
        """Where the hand's tool-centre point is now."""
        return self._hand.tcp(self.data)

    @property
    def robot_geoms(self) -> np.ndarray:
        """Every geom of the robot that the contact watch watches (for the Panda, every link)."""
        geoms: np.ndarray = self._hand.geoms
        return geoms

    @property
    def hand_yaw(self) -> float:
        """The hand's yaw about the vertical now (degrees; 0: jaws along Y)."""
        return self._hand.yaw(self.data)

    @property
    def jaw_gap(self) -> float:
        """The gap between the jaws now (m)."""
        return self._hand.gap(self.data)

    def cube_poses(self) -> dict[str, CubePose]:
        """Every cube's current pose."""
        mujoco.mj_kinematics(self.model, self.data)
        return {c: CubePose(self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy())
                for c, b in self._cube_body.items()}

    def _put(self, cube: str, pos: np.ndarray, quat: np.ndarray | None = None) -> None:
        """Write the position of `cube`'s free joint (its orientation kept, or `quat`) and stop it."""
        if cube not in self._cube_body:
            raise InputError(f"unknown cube '{cube}'; the scene holds {', '.join(self.cubes)}")
        joint = self.model.joint(cube).id
        q, v = self.model.jnt_qposadr[joint], self.model.jnt_dofadr[joint]
        self.data.qpos[q:q + 3] = pos
        if quat is not None:
            self.data.qpos[q + 3:q + 7] = quat
        self.data.qvel[v:v + 6] = 0.0

    def follow(self, path: np.ndarray, duration: float, phase: str = "move",
               yaws: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Servo the TCP along `path`, its waypoints equally spaced over `duration` s.

        Each step commands the target of the step's start time, where the hand should be now (the
        servo law τ(t) = k_p (r(t) − q(t)) + k_v (ṙ(t) − q̇(t)) of the controllers).

        Args:
            path: the TCP's waypoints, (n, 3) m with n ≥ 2.
            duration: the time the path takes (s).
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
            yaws: the hand's yaw at each waypoint (degrees, one per waypoint); None: as it is.

        Returns:
            The measured TCP at the waypoint times, shaped like `path` (m), and the distance between the
            measured and the commanded TCP at the end of every step (m).

        Raises:
            InputError: a path or yaws that are not finite or not of those shapes (exit code 2).
            ExecutionError: the simulation became unstable (exit code 1).
        """
        path = checked_path(path, "path")
        steps = max(1, round(duration / self.model.opt.timestep))
        u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)  # along the waypoints
        i = u.astype(int)
        period = duration / (len(path) - 1)
        targets = path[i] + (u - i)[:, None] * (path[i + 1] - path[i])
        velocities = (path[i + 1] - path[i]) / period
        turn = None if yaws is None else checked_yaws(yaws, len(path))
        reached = np.empty((steps + 1, 3))
        reached[0] = self.tcp
        for k in range(steps):
            if turn is None:
                self._hand.command(self.data, targets[k], velocities[k])
            else:
                self._hand.command(self.data, targets[k], velocities[k], float(turn[i[k]] + (u[k] - i[k])
                                   * (turn[i[k] + 1] - turn[i[k]])), float((turn[i[k] + 1] - turn[i[k]]) / period))
            self.step(phase)
            reached[k + 1] = self.tcp
        self._hand.command(self.data, path[-1], np.zeros(3), None if turn is None else float(turn[-1]))
        at_waypoints = np.round(np.linspace(0, steps, len(path))).astype(int)
        return reached[at_waypoints], np.linalg.norm(reached[1:] - targets[1:], axis=1)

    def command(self, position: np.ndarray, velocity: np.ndarray, yaw: float | None = None,
                yaw_rate: float = 0.0) -> None:
        """Command the hand's TCP towards `position` moving at `velocity` (and its yaw, unless None).

        Args:
            position: the TCP's target, (3,) m.
            velocity: how fast the target moves, (3,) m/s (fed forward).
            yaw: the hand's target yaw (degrees); None: the yaw is not commanded.
            yaw_rate: how fast the target yaw turns (degrees/s).
        """
        self._hand.command(self.data, position, velocity, yaw, yaw_rate)

    def cube_positions(self) -> dict[str, np.ndarray]:
        """Every cube's centre as the last physics step left it (no kinematics recomputed): views, for reading."""
        return {c: self.data.xpos[b] for c, b in self._cube_body.items()}

    def hold(self, duration: float, phase: str = "hold") -> None:
        """Keep the current commands for `duration` s.

        Args:
            duration: how long (s), at least one physics step.
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
        """
        for _ in range(max(1, round(duration / self.model.opt.timestep))):
            self.step(phase)

    def close_jaws(self, phase: str = "close") -> None:
        """Close the jaws and hold for the settings' close time.

        Args:
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
        """
        self._hand.close(self.data)
        self.hold(self.settings.close_time, phase)

    def open_jaws(self, phase: str = "release") -> None:
        """Open the jaws and hold for the settings' open time.

        Args:
            phase: the phase the steps belong to, for the contact watch and the recorder's caption.
        """
        self._hand.open(self.data)
        self.hold(self.settings.open_time, phase)

    def step(self, phase: str) -> None:
        """One physics step: the surroundings move on, the contacts are watched, the recorder sees it.

        Args:
            phase: the phase the step belongs to, for the contact watch and the recorder's caption.

        Raises:
            ExecutionError: the simulation became unstable (exit code 1).
        """
        tcp = self._surroundings_move()
        mujoco.mj_step(self.model, self.data)
        self._surroundings_measure(tcp)
        if self._unstable.number:
            raise ExecutionError(f"the simulation became unstable at t = {self.data.time:.3f} s ({phase})")
        if self._watch is not None:
            self._watch.update(self.data, phase)
        if self.recorder is not None:
            started = time.perf_counter()
            self.recorder.capture(self.model, self.data, f"{self.caption}  ({phase})" if self.caption else phase)
            self.render_s += time.perf_counter() - started

    def _surroundings_move(self) -> np.ndarray | None:
        """Before a physics step: what moves around the hand moves on (nothing here); the TCP where the
        step's separation is to be measured, or None."""
        return None

    def _surroundings_measure(self, tcp: np.ndarray | None) -> None:
        """After a physics step: the separation from what moves around, from the TCP before it (nothing here)."""

    def _grip_offset(self, cube: str) -> np.ndarray:
        """Where `cube` sits relative to the TCP (m).

        A carried cube runs slightly ahead of the fingers while moving (about 0.2 mm, see `ActionVerdict.slip`),
        so the slip is measured with the hand at rest; the grasp check early in the place path reads it in
        motion, where that lead is far below its tolerance of a cube left behind.
        """
        offset: np.ndarray = self.cube_poses()[cube].pos - self.tcp
        return offset
