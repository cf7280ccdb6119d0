"""A detour (`Grounder.detour`, thesis ch. 4): the rest of a pick or place from where the hand stands still,
around an obstacle that came to rest in the way (a forearm, `control.separation` R.12).  No obstacle
description, since the obstacle hangs in the air across the way; instead the steepest shape (r_L = 1)
from rest at rising r_c, each rollout turned about the start–goal line (R.13) to go over it or beside it,
checked waypoint by waypoint against the blocks, the table and the obstacle's separation (`DetourCheck`)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray, IntArray
from dmptamp.control.detour import DetourRequest, turned_about_line
from dmptamp.control.geometry import Capsule, HandBoxes, path_separations
from dmptamp.control.separation import ROBOT_SPEED, SeparationMonitoring
from dmptamp.errors import OutOfRangeError
from dmptamp.grounding.core import GroundingCore
from dmptamp.grounding.records import TABLE_TOLERANCE, Motion, block_boxes
from dmptamp.world.grasps import path_overlaps, turned_parts, turning_parts, yaw_profile
from dmptamp.world.obstacles import Box, Obstacles

# the planes a detour's bump is tried in, turned about the start–goal line (R.13), in this order (over
# first, then ever further to either side), and the r_c between two tries
DETOUR_PLANES = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0)
DETOUR_STEP = 0.05
DETOUR_CLEAR = 0.002       # m a detour keeps above S_p⁰ (R.12): the 1 mm band to full speed, 1 mm to spare
DETOUR_SLOW = 0.05         # m/s towards the obstacle at most on a detour's first stretch (S_p⁰ + 1.5 mm at most)
DETOUR_SAMPLING = 8        # every how many waypoints the quick upper bound of the separation looks first


@dataclass(frozen=True)
class DetourCheck:
    """What each candidate path of one detour must pass (`Grounder.detour`): at every waypoint no part of
    the hand meets a block or presses into the table, and the monitoring of an obstacle at rest never
    stops the hand on it: d ≥ S_p⁰(v) + `DETOUR_CLEAR` of (R.12), with v the speed towards the obstacle at
    full rate, v_r Δd/‖Δy‖ between waypoints (the path moves no faster than v_r, and d changes by at most
    ‖Δy‖).  The parts turn as `yaw_profile` turns the hand: before, after and (their bound) while."""

    yaws: tuple[float, float]
    stages: tuple[tuple[list[Box], HandBoxes], ...]   # the parts at yaws[0], at yaws[1], while turning
    boxes: list[Box]
    obstacle: Capsule
    monitoring: SeparationMonitoring
    at_start: float               # m, d at the start, from the hand's boxes

    @classmethod
    def of(cls, parts: list[Box], yaws: tuple[float, float], boxes: list[Box], obstacle: Capsule,
           monitoring: SeparationMonitoring, start: FloatArray) -> DetourCheck:
        stages = tuple((p, HandBoxes.of(p)) for p in (turned_parts(parts, yaws[0]), turned_parts(parts, yaws[1]),
                                                       turning_parts(parts, *yaws)))
        at_start = float(path_separations(obstacle, stages[0][1], np.asarray(start, float)[None])[0])
        return cls(yaws, stages, boxes, obstacle, monitoring, at_start)

    @property
    def floor(self) -> float:
        """m, the least d on a detour past its first stretch: S_p⁰ of a hand that does not approach, +
        `DETOUR_CLEAR`."""
        return self.monitoring.at_rest(0.0) + DETOUR_CLEAR

    @property
    def lowest(self) -> float:
        """m, the least d anywhere on a passing path (the quick bound's threshold): the floor, or 1 mm short
        of the start on the first stretch (`_keeps_away`)."""
        return min(self.floor, self.at_start - DETOUR_CLEAR / 2)

    def at_end(self, goal: FloatArray) -> float:
        """m, d with the TCP at the move's end `goal`, the hand at its end yaw."""
        return float(path_separations(self.obstacle, self.stages[1][1], np.asarray(goal, float)[None])[0])

    def first_clear(self, paths: FloatArray) -> int | None:
        """The index of the first of `paths` (k, n, 3) that passes, or None: the blocks, the table and a quick
        upper bound of d (points on the hand, every `DETOUR_SAMPLING` waypoints) for all at once, then the
        exact d (R.10) of those left, in order."""
        k, n = paths.shape[:2]
        stage = np.stack([self._stages(p) for p in paths])                        # (k, n): 0, 1 or 2
        ok = paths[..., 2].min(axis=1) + min(p.bottom for p in self.stages[0][0]) >= -TABLE_TOLERANCE
        flat, sampled = paths.reshape(-1, 3), paths[:, ::DETOUR_SAMPLING]
        for s, (parts, hand) in enumerate(self.stages):
            mask = (stage == s) & ok[:, None]
            if not mask.any():
                continue
            ok &= ~(path_overlaps(parts, self.boxes, flat).reshape(k, n) & mask).any(axis=1)
            points = (sampled[:, :, None, :] + hand.samples).reshape(-1, 3)
            near = (self.obstacle.axis_distance(points) - self.obstacle.radius).reshape(k, sampled.shape[1], -1)
            ok &= ~((np.maximum(near.min(axis=2), 0.0) < self.lowest) & mask[:, ::DETOUR_SAMPLING]).any(axis=1)
        return next((int(i) for i in np.flatnonzero(ok) if self._keeps_away(paths[i], stage[i])), None)

    def _keeps_away(self, path: FloatArray, stage: IntArray) -> bool:
        """d ≥ S_p⁰(v) + `DETOUR_CLEAR` at every waypoint (the class docstring), but for a first stretch that
        approaches the obstacle no faster than `DETOUR_SLOW` and comes no closer than 1 mm short of where it
        starts: the hand's boxes bound it, so near the obstacle their d is less than the monitoring
        measures, and a hand moving away from it is not stopped.  Waypoints farther than
        S_p⁰(v_r) + `DETOUR_CLEAR` + the longest step get a lower bound of d (`path_separations`), at least
        that much: they pass, and so do their neighbours, whose d differs by at most a step."""
        step = np.linalg.norm(np.diff(path, axis=0), axis=1)
        far = self.monitoring.at_rest(ROBOT_SPEED) + DETOUR_CLEAR + float(step.max())
        d = np.empty(len(path))
        for s, (_, hand) in enumerate(self.stages):
            at = stage == s
            if at.any():
                d[at] = path_separations(self.obstacle, hand, path[at], beyond=far)
        towards = np.minimum(ROBOT_SPEED * np.maximum(d[:-1] - d[1:], 0.0) / np.maximum(step, 1e-12), ROBOT_SPEED)
        least = self.monitoring.floor_m + towards * self.monitoring.approach_s + DETOUR_CLEAR
        # the boxes bound the hand, so they are closer to the obstacle than the hand the monitoring measures
        leaving = np.logical_and.accumulate(towards <= DETOUR_SLOW) & (d[1:] >= self.at_start - DETOUR_CLEAR / 2)
        return bool(((d[1:] >= least) | leaving).all())

    def _stages(self, path: FloatArray) -> IntArray:
        yaw = yaw_profile(path, path[0], path[-1], *self.yaws)
        stage: IntArray = np.where(yaw == self.yaws[0], 0, np.where(yaw == self.yaws[1], 1, 2))
        return stage


def plan_detour(core: GroundingCore, request: DetourRequest, blocks: dict[str, FloatArray],
                block_yaws: dict[str, float] | None = None) -> Motion:
    """The rest of a pick (the open hand, to the grasp pose) or a place (carrying `request.carried`) from
    where the hand stands still, `request.position`, to `request.goal`, around `request.obstacle` (e.g. a
    forearm that came to rest in the way), on which the monitoring's thresholds of an obstacle at rest
    (`control.separation` R.12) never stop the hand, clear of the blocks, and ending no closer to the
    obstacle than S_p⁰ at v_r plus the vertical margin.

    The steepest shape (r_L = 1) from rest, r_c raised from the clearance by 2 `DETOUR_STEP` and then
    tried one step lower, each turned into the `DETOUR_PLANES` about the start–goal line (R.13): the
    first that `DetourCheck` passes, i.e. the lowest r_c of that scan, over rather than beside on a
    tie.  OutOfRangeError where none within r_c* does, at once where the obstacle is too close to the
    hand (its separation as measured, m; None: from the hand's boxes) or to the move's end."""
    started = time.perf_counter()
    start, goal = np.asarray(request.position, float), np.asarray(request.goal, float)
    cube, kind, yaws = request.carried, request.kind, request.yaws
    length = float(np.linalg.norm(goal - start))
    if length < 1e-6:
        raise OutOfRangeError(f"the {kind}'s detour has zero length: the hand stands at its end")
    boxes = list(block_boxes({n: xy for n, xy in blocks.items() if n != cube}, core.layout.cube,
                             core.cfg.footprint_margin, block_yaws).values())
    check = DetourCheck.of(core.open_hand if cube is None else core.loaded_hand, yaws, boxes, request.obstacle,
                           request.monitoring, start)
    refuse_detour(core, check, goal, kind, request.separation)
    lowest = max(core.cfg.clearance, core.policy.rc_range[0])
    for r_c in np.arange(lowest, core.policy.rc_range[1] + 1e-9, 2 * DETOUR_STEP):   # coarse first
        path = detour_at(core, r_c, start, goal, check)
        if path is not None:
            if r_c > lowest:   # the half step below
                finer = detour_at(core, r_c - DETOUR_STEP, start, goal, check)
                r_c, path = (r_c, path) if finer is None else (r_c - DETOUR_STEP, finer)
            obst = Obstacles(pair=None, r_L=1.0, height=r_c * length, r_c=r_c, blocked=())
            return Motion(kind, path, float(r_c), 1.0, obst, 0, time.perf_counter() - started, *yaws)
    raise OutOfRangeError(f"no way around the obstacle to the {kind}'s end within the policy's trained "
                          f"r_c* = {core.policy.rc_range[1]:g}, over it or beside it")


def refuse_detour(core: GroundingCore, check: DetourCheck, goal: FloatArray, kind: str,
                  separation: float | None) -> None:
    """OutOfRangeError where the obstacle is too close to the hand (within S_p⁰ + `DETOUR_CLEAR` of a hand
    that does not approach: it cannot move at all) or to the move's end (within S_p⁰ at v_r + margin)."""
    at_start = check.at_start if separation is None else separation
    at_end = check.at_end(goal)
    keep = check.monitoring.at_rest(ROBOT_SPEED) + core.cfg.margin
    if at_start < check.floor:
        raise OutOfRangeError(f"the obstacle is {at_start * 1000:.0f} mm from the hand, within the "
                              f"{check.floor * 1000:.0f} mm a hand keeps from an obstacle at rest: no way round")
    if at_end < keep:
        raise OutOfRangeError(f"the obstacle is {at_end * 1000:.0f} mm from the hand at the {kind}'s end, "
                              f"within the {keep * 1000:.0f} mm to keep: no way around it")


def detour_at(core: GroundingCore, r_c: float, start: FloatArray, goal: FloatArray,
              check: DetourCheck) -> FloatArray | None:
    """The steepest shape at `r_c` from rest, in the first of the `DETOUR_PLANES` that `check` passes."""
    paths = turned_about_line(core.dmp.rollout_between(core.policy.theta(r_c, 1.0), start, goal), DETOUR_PLANES)
    first = check.first_clear(paths)
    return None if first is None else paths[first]
