"""The robot's reactive controller in the simulator: a path followed step by step while something moves.

The phase slows and stops while an obstacle is near (`control.phase.ReactivePhase`, (R.1)–(R.5)); the
pick's goal follows a target cube that moved, through `GoalFilter` ((R.6)–(R.8)); a place whose target
is taken brakes to rest and asks the loop for a new target (`Reactions.retarget`); a move stopped for an
obstacle at rest asks for a detour around it (`Reactions.detour`, (R.12)–(R.13)).  With
`ReactiveSettings.reactive` off, the same paths are followed open loop (the thesis' execution).  With
nothing near, the commands are bit for bit those of `Simulation.follow`.

The controller knows the world only through `Driven` (what the simulation offers it) and its
`Surroundings` (what moves); it configures itself from `SimSettings.reaction`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from dmptamp.control.detour import DetourRequest, RestWatch
from dmptamp.control.execution import Reactions
from dmptamp.control.phase import ReactivePhase
from dmptamp.control.regrounding import GoalFilter, least_duration, moved_goal
from dmptamp.control.separation import ROBOT_SPEED
from dmptamp.control.settings import ReactiveSettings
from dmptamp.sim.surroundings import Detoured, SimView, Surroundings

TARGET_TOLERANCE = 0.002  # m a cube to be picked may sit off the pick's goal before the goal follows it

FollowResult = tuple[np.ndarray, np.ndarray, np.ndarray]   # TCP at the waypoints' times, errors (m), goal's move


class Driven(SimView, Protocol):
    """What the controller reads of, and commands in, the simulation."""

    @property
    def tcp(self) -> np.ndarray: ...

    @property
    def hand_yaw(self) -> float: ...

    def command(self, position: np.ndarray, velocity: np.ndarray, yaw: float | None = None,
                yaw_rate: float = 0.0) -> None: ...

    def step(self, phase: str) -> None: ...

    def cube_positions(self) -> dict[str, np.ndarray]: ...


@dataclass
class _Rest:
    """A motion's watch on the obstacle: whether it is at rest, and the detour."""

    watch: RestWatch
    tried: bool = False      # a detour was asked for during this rest
    active: bool = False     # the hand follows a detour planned around the obstacle where it rests now


@dataclass
class _Progress:
    """What a followed motion has measured so far; a switched path goes on from where the old one was."""

    reached: list[np.ndarray]
    errors: list[float] = field(default_factory=list)
    progress: list[float] = field(default_factory=lambda: [0.0])
    offset: float = 0.0
    scale: float = 1.0


class ReactiveFollowing:
    """The controller of one action: follows its pick, lift and place paths (`follow`), and remembers the
    target, which a replan during the motion may change."""

    def __init__(self, sim: Driven, surroundings: Surroundings, target: str, reactions: Reactions | None) -> None:
        self.sim, self.surroundings, self.target = sim, surroundings, target
        self.cfg: ReactiveSettings = sim.settings.reaction
        reactions = reactions or Reactions()
        self.retarget, self.detour = reactions.retarget, reactions.detour

    def follow(self, path: np.ndarray, duration: float, phase: str, yaws: np.ndarray | None, *,
               target: str | None = None, carried: str | None = None) -> FollowResult:
        """`Simulation.follow` step by step with the world moving.  Returns the measured TCP at the
        waypoints' times, the tracking errors, and the goal's move (after a `target` cube that moved)."""
        sim, cfg = self.sim, self.cfg
        geoms = sim.robot_geoms if carried is None else np.append(sim.robot_geoms, sim.model.geom(carried).id)
        near = self.surroundings.separation(sim, geoms) if cfg.reactive else math.inf   # start no faster than allowed
        dt = float(sim.model.opt.timestep)
        run = ReactivePhase(path, duration, timestep=dt, monitoring=cfg.monitoring,
                            rate=cfg.monitoring.speed_limit(near), yaws=yaws)
        goal, applied, smooth = path[-1].copy(), path[-1].copy(), GoalFilter(cfg.goal_filter_s)
        limit = round((duration + cfg.max_wait) / dt)
        done = _Progress([sim.tcp])
        braking, rest, steps, was = False, _Rest(RestWatch(dt)), run.steps, run
        while not run.done and len(done.errors) < limit:
            d = self.surroundings.separation(sim, geoms)
            if target is not None and cfg.reactive:   # open loop (the thesis') follows nothing
                applied = self._follow_target(run, target, goal, applied, smooth)
            if carried is not None and phase == "place" and cfg.reactive and not braking and self._occupied(carried):
                braking = True    # the target is taken: brake to rest (R.3), then replan from there
            if braking and run.rate == 0.0:
                run, braking = self._replan_motion(run, carried or ""), False
            resting = False
            if cfg.reactive and cfg.detour and phase in ("pick", "place"):
                run, resting = self._detour_at_rest(run, rest, d, phase, carried)
            if run is not was:   # re-grounded: its progress counts on from the old path's
                was, done.offset, done.scale = run, done.progress[-1], 1.0 - done.progress[-1]
            self._advance(run, 0.0 if braking else d if cfg.reactive else math.inf, resting, phase, d, done)
        sim.command(*run.final(), run.final_yaw)
        # the steps at which the phase reached each waypoint's time: with nothing near, `follow`'s own
        wanted = np.round(np.linspace(0, steps, len(path))) / steps
        marks = np.searchsorted(np.asarray(done.progress), wanted - 1e-12)
        at_waypoints = np.asarray(done.reached)[np.minimum(marks, len(done.reached) - 1)]
        return at_waypoints, np.asarray(done.errors), applied - goal

    def _advance(self, run: ReactivePhase, separation: float, resting: bool, phase: str, measured: float,
                 done: _Progress) -> None:
        """One control step: command the phase's next target, step the physics, measure."""
        sim = self.sim
        command, velocity = run.advance(separation, resting=resting)
        turn = run.yaw_command()
        sim.command(command, velocity, *(turn if turn is not None else (None, 0.0)))
        sim.step(phase)
        tcp = sim.tcp
        self.surroundings.measure(sim, measured, run.rate,
                                  float(np.linalg.norm(tcp - done.reached[-1])) / float(sim.model.opt.timestep))
        done.reached.append(tcp)
        done.errors.append(float(np.linalg.norm(tcp - run.position)))
        done.progress.append(done.offset + done.scale * run.tau)

    def _detour_at_rest(self, run: ReactivePhase, rest: _Rest, d: float, phase: str,
                        carried: str | None) -> tuple[ReactivePhase, bool]:
        """The obstacle as measured this step: once it has come to rest in the way (R.12: the hand stopped
        for it, slower than v_rest for `detour_after_s`), the rest of the move is re-grounded around it
        (`Detour`, once per rest).  Returns the phase to follow and whether the at-rest thresholds apply:
        on a detour, while the obstacle stays where it rested when the detour was planned.  The moment it
        moves, the detour's thresholds are void (a new rest may get a new detour)."""
        ends = self.surroundings.obstacle_ends(self.sim)
        rest.watch.update(ends)
        if ends is None or not rest.watch.still:
            rest.tried = rest.active = False
            return run, False
        if rest.active:
            return run, True
        ready = rest.watch.at_rest(self.cfg.detour_after_s) and run.rate == 0.0
        if rest.tried or self.detour is None or not ready or d > run.monitoring.protective_m:
            return run, False
        rest.tried = True
        yaw = self._yaw_now(run)
        yaws = (yaw, yaw if run.yaws is None else float(run.yaws[-1]))
        capsule = self.surroundings.obstacle(self.sim)
        assert capsule is not None   # its ends were measured this step
        answer = self.detour(DetourRequest(phase, run.position, run.path[-1], capsule, run.monitoring, d, yaws,
                                           carried))
        if answer is None:
            return run, False
        rest.active = True
        path, path_yaws = answer
        self.surroundings.detoured(Detoured(capsule, np.vstack([run.position, run.path[run.next_waypoint:]]), path))
        # in the time the move had left, as fast as v_r of (R.1) allows at most
        duration = max((1.0 - run.tau) * run.duration, least_duration(path, ROBOT_SPEED))
        return run.switch(path, duration, yaws=None if run.yaws is None else path_yaws), True

    def _yaw_now(self, run: ReactivePhase) -> float:
        turn = run.yaw_command()
        return self.sim.hand_yaw if turn is None else turn[0]

    def _occupied(self, carried: str) -> bool:
        """Whether another cube stands on the target cell now (someone else set it down there)."""
        if self.retarget is None:
            return False
        layout = self.sim.layout
        centre, half = layout.xy(self.target), self.sim.settings.criteria.cell_width / 2
        return any(c != carried and pos[2] < layout.cube.H and np.abs(pos[:2] - centre).max() <= half
                   for c, pos in self.sim.cube_positions().items())

    def _replan_motion(self, run: ReactivePhase, carried: str) -> ReactivePhase:
        """Ask for a new target and the rest of the path from the commanded position, at rest; switch to it."""
        assert self.retarget is not None
        yaw = self._yaw_now(run)
        motion_time = self.sim.settings.motion_time
        answer = self.retarget(carried, run.position, np.zeros(3), yaw, motion_time)
        self.surroundings.replanned()
        if answer is None:   # no plan: carry on; the action fails at the occupied target and the loop replans
            self.retarget = None
            return run
        self.target, path = answer
        yaws = None if run.yaws is None else np.full(len(path), yaw)
        return run.switch(path, motion_time, yaws=yaws)

    def _follow_target(self, run: ReactivePhase, cube: str, goal: np.ndarray, applied: np.ndarray,
                       smooth: GoalFilter) -> np.ndarray:
        """The pick's goal, filtered towards where `cube` is now once it has moved more than the target
        tolerance; the rest of the path bent onto it (returns the goal applied so far)."""
        xy = self.sim.cube_positions()[cube][:2]
        if np.abs(xy - goal[:2]).max() <= TARGET_TOLERANCE and np.array_equal(applied, goal):
            return applied
        wanted = np.array([xy[0], xy[1], goal[2]])
        filtered = smooth.step(applied, wanted, float(self.sim.model.opt.timestep))
        if np.abs(filtered - applied).max() > 1e-9:
            run.splice(moved_goal(run.path, run.next_waypoint, filtered - applied, self.cfg.dmp))
            return filtered
        return applied
