"""The simulator: a MuJoCo scene of the grid, a hand (`sim.hand`), and pick-and-place execution.

An action (`Simulation.execute_pickplace`) runs five phases, all physics, no welds and no
teleporting — the cube is carried by friction alone:

    pick     the open hand follows the pick path to the source cell's grasp pose, then settles;
    close    the jaws close on the cube; jaws that closed on nothing or askew (the gap outside the
             grasp tolerance of L̂) end the action here: they open, and nothing has moved sideways;
    lift     the hand rises `lift` straight up and the grasp is checked before any lateral motion:
             a cube that stayed behind (sank more than the slip tolerance between the pads) ends
             the action there, so a bad grasp never drags a block, however short the move;
    place    the hand follows the place path (cube held), raised by the lift at its start and
             lowered onto it by its end (`lifted`: never below the path, so no less clear of the
             blocks), to the target's grasp pose, and settles;
    release  the jaws open; the hand stays there, open, around the released cube.

A path's waypoints are equally spaced in time over `SimSettings.motion_time` (a DMP rollout
is sampled that way), each with the hand's yaw (degrees, `world.grasps`; none: unchanged); between
waypoints the TCP target is interpolated linearly and the
segment's velocity is fed forward to the hand's controller.  The TCP the hand actually reaches
is recorded at every step (`Tracking`).  The next action's pick path starts where the hand
stands.  Throughout, `ContactWatch` records forbidden contacts; at the end `check_action` gives
the verdict.  Every hand of `sim.hand` (the floating gripper, the Panda) runs the same way.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np

from dmptamp.config import DMPConfig
from dmptamp.errors import ExecutionError, InputError
from dmptamp.motion.reactive import (
    ROBOT_SPEED,
    DetourRequest,
    GoalFilter,
    ReactivePhase,
    RestWatch,
    least_duration,
    moved_goal,
)
from dmptamp.sim.dynamic import Detoured, Scenario, intruder_mjcf
from dmptamp.sim.gripper import GripperSpec
from dmptamp.sim.hand import HandSpec
from dmptamp.sim.monitor import ContactWatch
from dmptamp.sim.paths import trapezoid_pickplace
from dmptamp.sim.scene import build_scene, cube_names
from dmptamp.world.grasps import start_grasp
from dmptamp.world.grid import TABLE, Layout, State, check_state, table_extent
from dmptamp.world.hands import GRASP_HEIGHT, grasp_pose, start_pose
from dmptamp.world.observation import (
    ActionReport,
    CubePose,
    Observation,
    SuccessCriteria,
    Tracking,
    check_action,
    observe,
)

__all__ = ["GRASP_HEIGHT", "ActionReport", "Recorder", "SimSettings", "Simulation", "Tracking",
           "grasp_pose", "start_pose"]

RESET_SETTLE_TIME = 0.1  # s simulated after a reset so that an action starts from rest
TARGET_TOLERANCE = 0.002  # m a cube to be picked may sit off the pick's goal before the goal follows it


@dataclass(frozen=True)
class SimSettings:
    """Time steps and phase durations (s), the grasp height (m), the hand and the success criteria.

    The grasp height must suit the hand and the blocks: `HandSpec.grasp_height` gives it."""

    timestep: float = 0.002         # 5 ms lets a 0.2 kg block creep 2–6 mm down the pads
    motion_time: float = 1.5        # per pick or place path
    settle_time: float = 0.1        # holding a path's end before closing or opening
    close_time: float = 0.25
    open_time: float = 0.25
    grasp_height: float = GRASP_HEIGHT
    path_tolerance: float = 0.005   # how far a path may start from where the hand stands
    lift: float = 0.012             # straight up after closing, before the place path (m; > slip tolerance)
    lift_time: float = 0.1          # s for the lift; the grasp is checked after it
    hand: HandSpec = field(default_factory=GripperSpec)
    criteria: SuccessCriteria = field(default_factory=SuccessCriteria)

    def __post_init__(self) -> None:
        times = [self.timestep, self.motion_time, self.settle_time, self.close_time, self.open_time]
        if not all(np.isfinite(times)) or min(times) <= 0:
            raise InputError(f"time step and phase durations must be positive, got {times}")
        if not (self.lift > self.criteria.slip_tolerance and self.lift_time > 0):
            raise InputError(f"the lift before the place path ({self.lift} m in {self.lift_time} s) must rise more "
                             f"than the slip tolerance ({self.criteria.slip_tolerance} m)")
        self.hand.check(self.timestep, self.grasp_height)


# A replan while carrying `cube` (`execute_pickplace`): (cube, commanded position m, velocity m/s, hand yaw °,
# the duration s of the rest) → (new target cell, the rest of the place path from that position), or None.
Retarget = Callable[[str, np.ndarray, np.ndarray, float, float], "tuple[str, np.ndarray] | None"]
# A detour around an obstacle that came to rest in the way (`execute_pickplace`): the stopped move → (the rest
# of its path from where the hand stands, played over the motion time, and its yaws per waypoint), or None
# (no way around: wait for it).
Detour = Callable[[DetourRequest], "tuple[np.ndarray, np.ndarray] | None"]


@dataclass
class _RestState:
    """A motion's watch on the intruder (`Simulation._detour_at_rest`): whether it is at rest, and the detour."""

    watch: RestWatch
    tried: bool = False      # a detour was asked for during this rest
    active: bool = False     # the hand follows a detour planned around the intruder where it rests now


class Recorder(Protocol):
    """Anything that wants to see every simulation step (e.g. `render.VideoRecorder`)."""

    def capture(self, model: mujoco.MjModel, data: mujoco.MjData, caption: str) -> None: ...


def shifted(place_path: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """The place path starting `moved` away (a grasp that followed its cube), blended back onto the path
    by a smoothstep over its waypoints: the same from its end."""
    u = np.linspace(0.0, 1.0, len(place_path))
    out: np.ndarray = place_path + np.outer(1.0 - u * u * (3.0 - 2.0 * u), moved)
    return out


def lifted(place_path: np.ndarray, lift: float) -> np.ndarray:
    """The place path starting `lift` above its start, lowered onto it by a smoothstep over its waypoints:
    never below the path (so no less clear of blocks standing on the table), the same from its end."""
    u = np.linspace(0.0, 1.0, len(place_path))
    raised: np.ndarray = place_path + np.outer(lift * (1.0 - u * u * (3.0 - 2.0 * u)), [0.0, 0.0, 1.0])
    return raised


class Simulation:
    """A MuJoCo world of one task: built from a layout and a state (again by `reset`),
    acted in by `execute_pickplace`.  `model` and `data` are MuJoCo's, for reading."""

    def __init__(self, layout: Layout, state: State, *, settings: SimSettings | None = None,
                 recorder: Recorder | None = None, tcp: np.ndarray | None = None,
                 dynamic: Scenario | None = None) -> None:
        self.settings = settings or SimSettings()
        self.recorder = recorder
        self.dynamic = dynamic     # people and things moving during actions (`sim.dynamic`); None: nothing moves
        self.reset(layout, state, tcp)

    # -- world -----------------------------------------------------------------------------------

    def reset(self, layout: Layout, state: State, tcp: np.ndarray | None = None, yaw: float = 0.0) -> None:
        """Build the scene of `layout` with the cubes of `state` at rest on their cells and the
        open hand at `tcp`, turned by `yaw` degrees (default: `grasps.start_grasp`, the first free
        cell whose neighbours leave the open hand clear, and its yaw)."""
        check_state(layout.grid, state)
        self.settings.hand.check_layout(layout, self.settings.grasp_height)
        if tcp is None:
            tcp, yaw = start_grasp(self.settings.hand, layout, state, self.settings.grasp_height)
        tcp = self._point(tcp, "tcp")
        s = self.settings
        extra = intruder_mjcf() if self.dynamic is not None and "intruder" in self.dynamic.settings.kinds else ""
        xml = build_scene(layout, state, s.hand, s.timestep, s.criteria.cell_width, extra)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.layout = layout
        self.cubes = cube_names(state)
        self._cube_body = {c: self.model.body(c).id for c in self.cubes}
        self._hand = s.hand.controller(self.model, s.timestep)
        self._hand.place(self.data, tcp, yaw)
        self._watch: ContactWatch | None = None
        self._target: str = ""                      # the current action's target (a replan may change it)
        self._retarget: Retarget | None = None
        self._detour: Detour | None = None
        self._reacting = False                      # inside `follow_reactive`, which measures for itself
        self.caption = ""
        self.hold(RESET_SETTLE_TIME, "reset")  # the cubes sink into their contacts (≈ 0.1 mm)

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
        return self._hand.gap(self.data)

    @property
    def criteria(self) -> SuccessCriteria:
        """The thresholds of the success check and the observation."""
        return self.settings.criteria

    def grasp_pose(self, cell: str) -> np.ndarray:
        return grasp_pose(self.layout, cell, self.settings.grasp_height)

    def cube_poses(self) -> dict[str, CubePose]:
        """Every cube's current pose."""
        mujoco.mj_kinematics(self.model, self.data)
        return {c: CubePose(self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy())
                for c, b in self._cube_body.items()}

    def observe(self) -> Observation:
        """The symbolic state the simulator shows now (see `monitor.observe`)."""
        return observe(self.cube_poses(), self.layout, self.settings.criteria)

    # -- someone else acting on the world (fault injection, `experiments.faults`) ----------------

    def set_cube_down(self, cube: str, xy: np.ndarray, *, clearance: float, settle: float,
                      yaw: float | None = None) -> bool:
        """Set `cube` down at rest, upright on the table with its centre over `xy`, keeping its
        orientation (or upright and turned by `yaw` degrees about the vertical), then let the world
        settle for `settle` s.  Refused (False, nothing changed) when it would come closer than
        `clearance` to anything but the table."""
        model, data = self.model, self.data
        saved = data.qpos.copy(), data.qvel.copy()
        quat = None if yaw is None else np.array([np.cos(np.radians(yaw) / 2), 0.0, 0.0, np.sin(np.radians(yaw) / 2)])
        self._put(cube, np.array([xy[0], xy[1], self.layout.cube.H / 2]), quat)
        mujoco.mj_forward(model, data)
        own, table = model.body(cube).id, model.geom(TABLE).id
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == own or g == table or not (model.geom_contype[g] or model.geom_conaffinity[g]):
                continue
            if mujoco.mj_geomDistance(model, data, model.geom(cube).id, g, clearance, None) < clearance:
                data.qpos[:], data.qvel[:] = saved
                mujoco.mj_forward(model, data)
                return False
        self.hold(settle, "someone else")
        return True

    def take_off_table(self, cube: str, *, settle: float) -> None:
        """Take `cube` off the table (1 m beside it, 1 m below its top), then settle for `settle` s."""
        centre, half = table_extent(self.layout)
        self._put(cube, np.array([centre[0] + half[0] + 1.0, centre[1], -1.0]))
        self.hold(settle, "someone else")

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

    # -- motion ----------------------------------------------------------------------------------

    def follow(self, path: np.ndarray, duration: float, phase: str = "move",
               yaws: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Servo the TCP along `path` (waypoints equally spaced over `duration` s), the hand turned by
        `yaws` (degrees, one per waypoint; None: as it is).

        Each step commands the target of the step's start time, where the hand should be now (the
        servo law τ(t) = k_p (r(t) − q(t)) + k_v (ṙ(t) − q̇(t)) of the controllers).  Returns the
        measured TCP at the waypoint times, shaped like `path`, and the distance between the measured
        and the commanded TCP at the end of every step (m)."""
        path = self._path(path, "path")
        steps = max(1, round(duration / self.model.opt.timestep))
        u = np.minimum(np.arange(steps + 1) / steps * (len(path) - 1), len(path) - 1 - 1e-9)  # along the waypoints
        i = u.astype(int)
        period = duration / (len(path) - 1)
        targets = path[i] + (u - i)[:, None] * (path[i + 1] - path[i])
        velocities = (path[i + 1] - path[i]) / period
        turn = None if yaws is None else self._yaws(yaws, len(path))
        reached = np.empty((steps + 1, 3))
        reached[0] = self.tcp
        for k in range(steps):
            if turn is None:
                self._hand.command(self.data, targets[k], velocities[k])
            else:
                self._hand.command(self.data, targets[k], velocities[k], float(turn[i[k]] + (u[k] - i[k])
                                   * (turn[i[k] + 1] - turn[i[k]])), float((turn[i[k] + 1] - turn[i[k]]) / period))
            self._step(phase)
            reached[k + 1] = self.tcp
        self._hand.command(self.data, path[-1], np.zeros(3), None if turn is None else float(turn[-1]))
        at_waypoints = np.round(np.linspace(0, steps, len(path))).astype(int)
        return reached[at_waypoints], np.linalg.norm(reached[1:] - targets[1:], axis=1)

    def _move(self, path: np.ndarray, duration: float, phase: str, yaws: np.ndarray | None, *,
              target: str | None = None, carried: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`follow`, or with something moving (`dynamic`) `follow_reactive`; also how far the path's goal
        moved after a target that moved (zero for `follow`)."""
        if self.dynamic is None:
            return (*self.follow(path, duration, phase, yaws), np.zeros(3))
        return self.follow_reactive(path, duration, phase, yaws, target=target, carried=carried)

    def follow_reactive(self, path: np.ndarray, duration: float, phase: str = "move",
                        yaws: np.ndarray | None = None, *, target: str | None = None,
                        carried: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`follow` step by step with the world moving (`dynamic.Scenario`): the phase slows and stops
        while the intruder is near (`motion.reactive.ReactivePhase`; open loop with `reactive` off), and
        the goal follows a `target` cube that moved, through `GoalFilter` (`moved_goal` bends the rest).

        Returns the measured TCP at the waypoints' times, the tracking errors, and the goal's move."""
        dyn = self.dynamic
        assert dyn is not None
        cfg = dyn.settings
        path = self._path(path, "path")
        geoms = self._hand.geoms if carried is None else np.append(self._hand.geoms, self.model.geom(carried).id)
        near = dyn.separation(self, geoms) if cfg.reactive else math.inf   # a motion starts no faster than allowed
        run = ReactivePhase(path, duration, timestep=self.model.opt.timestep, monitoring=cfg.monitoring,
                            rate=cfg.monitoring.speed_limit(near),
                            yaws=None if yaws is None else self._yaws(yaws, len(path)))
        goal, applied, smooth = path[-1].copy(), path[-1].copy(), GoalFilter(cfg.goal_filter_s)
        dt, limit = self.model.opt.timestep, round((duration + cfg.max_wait) / self.model.opt.timestep)
        reached, errors, progress = [self.tcp], list[float](), [0.0]
        braking, rest = False, _RestState(RestWatch(dt))
        steps, was, (offset, scale) = run.steps, run, (0.0, 1.0)   # a switched path goes on from where it was
        self._reacting = True
        while not run.done and len(errors) < limit:
            d = dyn.separation(self, geoms)
            if target is not None and cfg.reactive:   # open loop (the thesis') follows nothing
                applied = self._follow_target(run, target, goal, applied, smooth, cfg.dmp)
            if carried is not None and phase == "place" and cfg.reactive and not braking and self._occupied(carried):
                braking = True    # the target is taken: brake to rest (R.3), then replan from there
            if braking and run.rate == 0.0:
                run, braking = self._replan_motion(run, carried or ""), False
            resting = False
            if cfg.reactive and cfg.detour and phase in ("pick", "place"):
                run, resting = self._detour_at_rest(run, rest, d, phase, carried)
            if run is not was:   # re-grounded: its progress counts on from the old path's
                was, offset, scale = run, progress[-1], 1.0 - progress[-1]
            command, velocity = run.advance(0.0 if braking else d if cfg.reactive else math.inf, resting=resting)
            turn = run.yaw_command()
            self._hand.command(self.data, command, velocity, *(turn if turn is not None else (None, 0.0)))
            self._step(phase)
            tcp = self.tcp
            dyn.measure(self, d, run.rate, float(np.linalg.norm(tcp - reached[-1])) / dt)
            reached.append(tcp)
            errors.append(float(np.linalg.norm(tcp - run.position)))
            progress.append(offset + scale * run.tau)
        self._reacting = False
        self._hand.command(self.data, *run.final(), run.final_yaw)
        # the steps at which the phase reached each waypoint's time: with nothing near, `follow`'s own
        wanted = np.round(np.linspace(0, steps, len(path))) / steps
        marks = np.searchsorted(np.asarray(progress), wanted - 1e-12)
        at_waypoints = np.asarray(reached)[np.minimum(marks, len(reached) - 1)]
        return at_waypoints, np.asarray(errors), applied - goal

    def _detour_at_rest(self, run: ReactivePhase, rest: _RestState, d: float, phase: str,
                        carried: str | None) -> tuple[ReactivePhase, bool]:
        """The intruder as measured this step: once it has come to rest in the way (R.12: the hand stopped
        for it, slower than v_rest for `detour_after_s`), the rest of the move is re-grounded around it
        (`Detour`, once per rest).  Returns the phase to follow and whether the at-rest thresholds apply:
        on a detour, while the intruder stays where it rested when the detour was planned.  The moment it
        moves, the detour's thresholds are void (a new rest may get a new detour)."""
        dyn = self.dynamic
        assert dyn is not None
        ends = dyn.obstacle_ends(self)
        rest.watch.update(ends)
        if ends is None or not rest.watch.still:
            rest.tried = rest.active = False
            return run, False
        if rest.active:
            return run, True
        ready = rest.watch.at_rest(dyn.settings.detour_after_s) and run.rate == 0.0
        if rest.tried or self._detour is None or not ready or d > run.monitoring.protective_m:
            return run, False
        rest.tried = True
        turn = run.yaw_command()
        yaw = self.hand_yaw if turn is None else turn[0]
        yaws = (yaw, yaw if run.yaws is None else float(run.yaws[-1]))
        capsule = dyn.obstacle(self)
        assert capsule is not None   # its ends were measured this step
        request = DetourRequest(phase, run.position, run.path[-1], capsule, run.monitoring, d, yaws, carried)
        answer = self._detour(request)
        if answer is None:
            return run, False
        rest.active = True
        path, path_yaws = answer
        dyn.detoured(Detoured(capsule, np.vstack([run.position, run.path[run.next_waypoint:]]), path))
        # in the time the move had left, as fast as v_r of (R.1) allows at most
        duration = max((1.0 - run.tau) * run.duration, least_duration(path, ROBOT_SPEED))
        return run.switch(path, duration, yaws=None if run.yaws is None else path_yaws), True

    def _occupied(self, carried: str) -> bool:
        """Whether another cube stands on the target cell now (someone else set it down there)."""
        if self._retarget is None:
            return False
        centre, half = self.layout.xy(self._target), self.settings.criteria.cell_width / 2
        return any(c != carried and self.data.xpos[b][2] < self.layout.cube.H
                   and np.abs(self.data.xpos[b][:2] - centre).max() <= half for c, b in self._cube_body.items())

    def _replan_motion(self, run: ReactivePhase, carried: str) -> ReactivePhase:
        """Ask for a new target and the rest of the path from the commanded position, at rest; switch to it."""
        assert self._retarget is not None and self.dynamic is not None
        turn = run.yaw_command()
        yaw = self.hand_yaw if turn is None else turn[0]
        answer = self._retarget(carried, run.position, np.zeros(3), yaw, self.settings.motion_time)
        self.dynamic.replanned()
        if answer is None:   # no plan: carry on; the action fails at the occupied target and the loop replans
            self._retarget = None
            return run
        self._target, path = answer
        yaws = None if run.yaws is None else np.full(len(path), yaw)
        return run.switch(path, self.settings.motion_time, yaws=yaws)

    def _follow_target(self, run: ReactivePhase, cube: str, goal: np.ndarray, applied: np.ndarray,
                       smooth: GoalFilter, dmp: DMPConfig) -> np.ndarray:
        """The pick's goal, filtered towards where `cube` is now once it has moved more than the target
        tolerance; the rest of the path bent onto it (returns the goal applied so far)."""
        xy = self.data.xpos[self._cube_body[cube]][:2]
        if np.abs(xy - goal[:2]).max() <= TARGET_TOLERANCE and np.array_equal(applied, goal):
            return applied
        wanted = np.array([xy[0], xy[1], goal[2]])
        filtered = smooth.step(applied, wanted, self.model.opt.timestep)
        if np.abs(filtered - applied).max() > 1e-9:
            run.splice(moved_goal(run.path, run.next_waypoint, filtered - applied, dmp))
            return filtered
        return applied

    def hold(self, duration: float, phase: str = "hold") -> None:
        """Keep the current commands for `duration` s."""
        for _ in range(max(1, round(duration / self.model.opt.timestep))):
            self._step(phase)

    def close_jaws(self, phase: str = "close") -> None:
        self._hand.close(self.data)
        self.hold(self.settings.close_time, phase)

    def open_jaws(self, phase: str = "release") -> None:
        self._hand.open(self.data)
        self.hold(self.settings.open_time, phase)

    def execute_pickplace(self, pick_path: np.ndarray, place_path: np.ndarray, cube: str, source: str | None,
                          target: str, *, pad_friction: float | None = None, label: str = "",
                          pick_yaw: np.ndarray | None = None, place_yaw: np.ndarray | None = None,
                          retarget: Retarget | None = None, detour: Detour | None = None) -> ActionReport:
        """Carry out `pickplace source target cube` along the two paths and judge it.

        `source` is None when the cube lies on no cell (putting a displaced cube back).
        `pick_path` must start where the hand stands and `place_path` where `pick_path` ends;
        `pick_yaw` and `place_yaw` give the hand's yaw at their waypoints (degrees; None: unchanged).
        `pad_friction` overrides the pads' friction for this grasp only (fault injection).
        `label` goes before the action in the recorder's caption (e.g. the plan step).
        `retarget` (with `dynamic`): asked for a new target and the rest of the place path when someone
        else sets a cube down on the target while the hand carries its own there (`Retarget`); the
        report's `target` is then the new one.  `detour` (with `dynamic`): asked for the rest of a pick or
        place path around an intruder that came to rest in the way (`Detour`); without it the hand waits.
        """
        s = self.settings
        pick, place = self._checked(pick_path, place_path, cube, source, target)
        pick_yaws = None if pick_yaw is None else self._yaws(pick_yaw, len(pick))
        place_yaws = None if place_yaw is None else self._yaws(place_yaw, len(place))
        wall0, sim0 = time.perf_counter(), self.data.time
        self.caption = f"{label + '  ' if label else ''}pickplace {source or 'off-cell'} {target} {cube}"
        before = self.cube_poses()
        self._watch = ContactWatch(self.model, self._hand.geoms, self.cubes, cube)
        if pad_friction is not None:
            self._hand.set_pad_friction(self.model, pad_friction)
        if self.dynamic is not None:
            nominal = 2 * (s.motion_time + s.settle_time) + s.close_time + s.lift_time + s.open_time
            self.dynamic.begin(self, cube, target, pick, place, nominal)
        self._target, self._retarget, self._detour = target, retarget, detour
        try:
            tracked_pick, pick_errors, moved = self._move(pick, s.motion_time, "pick", pick_yaws, target=cube)
            if moved.any():   # the target moved: the place path starts where the grasp ended up
                place = shifted(place, moved)
            self.hold(s.settle_time, "pick")
            self.close_jaws()
            grip_gap = self.jaw_gap
            tracked_place, place_errors, slip = self._carry(cube, place, place_yaws, grip_gap)
            self.open_jaws()
        finally:
            self._hand.set_pad_friction(self.model, s.hand.pad_friction)
            touches, self._watch = self._watch.touches, None
            if self.dynamic is not None:
                self.dynamic.end(self, touched=bool(touches))
        target = self._target   # where the cube went: the target, or the one a replan during the motion gave
        if self.dynamic is not None:   # a cube someone else set down moved by their hand, not by this action
            before.update(self.dynamic.displaced)
        outcome = check_action(self.layout, cube, target, before, self.cube_poses(), touches, grip_gap, slip,
                               s.criteria)
        tracking = Tracking(tracked_pick, tracked_place, np.concatenate([pick_errors, place_errors]))
        return ActionReport(cube, source, target, outcome, self.data.time - sim0, time.perf_counter() - wall0, tracking)

    def _checked(self, pick_path: np.ndarray, place_path: np.ndarray, cube: str, source: str | None,
                 target: str) -> tuple[np.ndarray, np.ndarray]:
        """The two paths as arrays, once the cube, the cells and where the paths start are checked."""
        if cube not in self._cube_body:
            raise InputError(f"unknown cube '{cube}'; the scene holds {', '.join(self.cubes)}")
        for cell in (target,) if source is None else (source, target):
            self.layout.grid.index(cell)  # raises InputError for an unknown cell
        pick, place = self._path(pick_path, "pick path"), self._path(place_path, "place path")
        for name, start, expected in (("pick", pick[0], self.tcp), ("place", place[0], pick[-1])):
            if np.linalg.norm(start - expected) > self.settings.path_tolerance:
                raise InputError(f"the {name} path starts at {np.round(start, 3).tolist()}, "
                                 f"{np.linalg.norm(start - expected) * 1000:.0f} mm away from the hand's "
                                 f"position {np.round(expected, 3).tolist()}")
        return pick, place

    def _carry(self, cube: str, place: np.ndarray, yaws: np.ndarray | None,
               grip_gap: float) -> tuple[np.ndarray, np.ndarray, float]:
        """After closing: check the jaws, lift and check the grasp, then follow the place path raised by
        the lift (see the module docstring).  Returns the measured TCP at the waypoints that were
        followed, the tracking errors, and the slip (m)."""
        s = self.settings
        held = self._grip_offset(cube)
        if abs(grip_gap - self.layout.cube.L) > s.criteria.grasp_tolerance:   # on nothing, or askew: never carry
            return self.tcp[None], np.zeros(0), 0.0
        up = np.vstack([place[0], place[0] + [0.0, 0.0, s.lift]])
        lifted_at, errors, _ = self._move(up, s.lift_time, "lift", None if yaws is None else yaws[[0, 0]], carried=cube)
        tracked = lifted_at[-1:]
        if held[2] - self._grip_offset(cube)[2] <= s.criteria.slip_tolerance:   # it came along
            tracked, place_errors, _ = self._move(lifted(place, s.lift), s.motion_time, "place", yaws, carried=cube)
            errors = np.concatenate([errors, place_errors])
            self.hold(s.settle_time, "place")
        return tracked, errors, float(np.linalg.norm(self._grip_offset(cube) - held))

    def execute_trapezoid(self, cube: str, source: str, target: str, *, clearance: float = 0.03,
                          pad_friction: float | None = None) -> ActionReport:
        """`execute_pickplace` along `paths.trapezoid_pickplace`: straight up, across and down,
        `clearance` above every block, the cube carried too — the reference motion needing no learning."""
        pick, place = trapezoid_pickplace(self.tcp, self.grasp_pose(source), self.grasp_pose(target),
                                          self.layout.cube.H, self.settings.grasp_height, clearance=clearance)
        return self.execute_pickplace(pick, place, cube, source, target, pad_friction=pad_friction)

    # -- internals -------------------------------------------------------------------------------

    def _step(self, phase: str) -> None:
        if self.dynamic is not None:
            self.dynamic.step(self)   # the world moves on, whatever the robot does (holding, closing, moving)
            if not self._reacting:    # a step outside a path (settling, closing, opening): watched all the same
                before = self.tcp
        mujoco.mj_step(self.model, self.data)
        if self.dynamic is not None and not self._reacting:
            d = self.dynamic.separation(self, self._hand.geoms)
            self.dynamic.measure(self, d, None, float(np.linalg.norm(self.tcp - before)) / self.model.opt.timestep)
        if self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise ExecutionError(f"the simulation became unstable at t = {self.data.time:.3f} s ({phase})")
        if self._watch is not None:
            self._watch.update(self.data, phase)
        if self.recorder is not None:
            self.recorder.capture(self.model, self.data, f"{self.caption}  ({phase})" if self.caption else phase)

    def _grip_offset(self, cube: str) -> np.ndarray:
        """Where `cube` sits relative to the TCP.  A carried cube runs slightly ahead of the fingers
        while moving (about 0.2 mm, see `ActionOutcome.slip`), so the slip is measured with the hand
        at rest; the grasp check early in the place path reads it in motion, where that lead is far
        below its tolerance of a cube left behind."""
        offset: np.ndarray = self.cube_poses()[cube].pos - self.tcp
        return offset

    @staticmethod
    def _yaws(yaws: np.ndarray, n: int) -> np.ndarray:
        yaws = np.asarray(yaws, dtype=float)
        if yaws.shape != (n,) or not np.isfinite(yaws).all():
            raise InputError(f"a path of {n} waypoints needs {n} finite yaws (degrees), got shape {yaws.shape}")
        return yaws

    @staticmethod
    def _point(p: np.ndarray, what: str) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise InputError(f"{what} must be a finite 3-vector, got shape {p.shape}")
        return p

    @staticmethod
    def _path(path: np.ndarray, what: str) -> np.ndarray:
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
            raise InputError(f"a {what} must be an (n, 3) array with n >= 2, got shape {path.shape}")
        if not np.isfinite(path).all():
            raise InputError(f"the {what} contains NaN or infinite positions")
        return path
