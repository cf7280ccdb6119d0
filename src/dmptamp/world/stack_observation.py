"""What a world of stacks shows, and the verdict on an action between stacks (the grid's: `world.observation`).

Observation.  A block that stands upright, its bottom on the table (within `rest_tolerance`) and its
centre within w_g/2 of a place's centre, is that place's bottom block; a block whose bottom rests on
the top of a stack's top block (within `rest_tolerance`), its centre over that block's footprint,
stands on it.  Every other block — tipped, off every place, hanging askew — has fallen
(`StackObservation.fallen`): a fault, never a success.

Success of ``pickplace FROM TO BLOCK`` (the grid's rules 1–3, and a stricter rule 4):

1. the jaws closed on the block (gap within `grasp_tolerance` of its width W) and it did not slip;
2. neither the hand nor the carried block touched another block, and the hand never touched the table;
3. no other block moved more than `moved_tolerance` (a tower that sways and stands is fine, one
   that falls is not);
4. the block is upright, its bottom on its support's top (within `rest_tolerance`), its centre within
   `StackCriteria.offset` (3 mm) of the support's centre and its yaw within `StackCriteria.turn_deg`
   (5°) of the support's (a place's yaw, or the block below's).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.world.observation import ActionVerdict, CubePose, Handling, SuccessCriteria
from dmptamp.world.stacks import Scene, Stacks


@dataclass(frozen=True)
class StackCriteria:
    """How exactly a released block must stand on its support (m, degrees)."""

    offset: float = 0.003     # its centre from the support's centre, in the plane
    turn_deg: float = 5.0     # its yaw from the support's, modulo 90°

    def __post_init__(self) -> None:
        if not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in (self.offset, self.turn_deg)):
            raise InputError(f"stacking criteria must be positive, finite numbers: {self}")


@dataclass(frozen=True)
class StackObservation:
    """The stacks the world shows, and the blocks on no support."""

    stacks: Stacks
    fallen: tuple[str, ...]
    yaws: dict[str, float]
    loose: tuple[str, ...] = ()   # the fallen blocks that lie upright on the table, off every place


def _turn(a: float, b: float) -> float:
    """The angle between two yaws of square blocks, modulo 90° (degrees, in [0, 45])."""
    d = (a - b) % 90.0
    return min(d, 90.0 - d)


def observe_stacks(poses: Mapping[str, CubePose], scene: Scene, criteria: SuccessCriteria) -> StackObservation:
    """The stacks of the module docstring, built from the table up."""
    upright = {b: p for b, p in poses.items() if p.tilt_deg() < criteria.max_tilt_deg}
    stacks: dict[str, list[str]] = {place: [] for place in scene.place_names}
    placed: set[str] = set()
    for block, pose in sorted(upright.items()):
        if abs(pose.pos[2] - scene.blocks[block].H / 2) >= criteria.rest_tolerance:
            continue
        spot = next((p for p in scene.places if max(abs(pose.pos[0] - p.x), abs(pose.pos[1] - p.y))
                     <= criteria.cell_width / 2), None)
        if spot is not None and not stacks[spot.name]:
            stacks[spot.name].append(block)
            placed.add(block)
    grew = True
    while grew:
        grew = False
        for tower in stacks.values():
            if not tower:
                continue
            top = tower[-1]
            above = _resting_on(top, upright, scene, criteria, placed)
            if above is not None:
                tower.append(above)
                placed.add(above)
                grew = True
    fallen = tuple(sorted(set(poses) - placed))
    loose = tuple(b for b in fallen if b in upright and abs(upright[b].pos[2] - scene.blocks[b].H / 2)
                  < criteria.rest_tolerance)
    return StackObservation({p: tuple(t) for p, t in stacks.items()}, fallen,
                            {b: p.yaw_deg() for b, p in poses.items()}, loose)


def _resting_on(below: str, upright: Mapping[str, CubePose], scene: Scene, criteria: SuccessCriteria,
                placed: set[str]) -> str | None:
    """The one upright block whose bottom rests on `below`'s top with its centre over it, or None."""
    base, size = upright[below], scene.blocks[below]
    top = base.pos[2] + size.H / 2
    for block, pose in sorted(upright.items()):
        if block in placed:
            continue
        bottom = pose.pos[2] - scene.blocks[block].H / 2
        over = abs(pose.pos[0] - base.pos[0]) <= size.L / 2 and abs(pose.pos[1] - base.pos[1]) <= size.W / 2
        if over and abs(bottom - top) < criteria.rest_tolerance:
            return block
    return None


def support_centre(scene: Scene, poses: Mapping[str, CubePose], support: str) -> tuple[FloatArray, float, float]:
    """A support's centre (x, y, z), the height of its top and its yaw: a place's, or a block's where it stands."""
    if scene.is_place(support):
        return np.array([*scene.xy(support), 0.0]), 0.0, next(p.yaw for p in scene.places if p.name == support)
    base = poses[support]
    return base.pos, float(base.pos[2] + scene.blocks[support].H / 2), base.yaw_deg()


def release_offset(scene: Scene, poses: Mapping[str, CubePose], block: str, support: str) -> float:
    """How far (m, in the plane) `block`'s centre lies from `support`'s centre."""
    centre, _, _ = support_centre(scene, poses, support)
    return float(np.hypot(*(poses[block].pos[:2] - centre[:2])))


def check_stack_action(scene: Scene, move: tuple[str, str], poses: tuple[dict[str, CubePose], dict[str, CubePose]],
                       handling: Handling, criteria: tuple[SuccessCriteria, StackCriteria]) -> ActionVerdict:
    """Judge a finished pick-and-place of `move` = (block, support) from the poses before and after
    (module docstring)."""
    (block, support), (before, after), (grid_rules, rules) = move, poses, criteria
    failures = _grasp_failures(block, scene.blocks[block].W, handling, grid_rules)
    failures += [t.describe() for t in handling.touches]
    moved = {b: float(np.linalg.norm(after[b].pos - before[b].pos)) for b in before if b != block}
    failures += [f"{b} moved {d * 1000:.0f} mm" for b, d in moved.items() if d > grid_rules.moved_tolerance]
    pose = after[block]
    tilt = pose.tilt_deg()
    _, top, yaw = support_centre(scene, after, support)
    offset = release_offset(scene, after, block, support)
    bottom = float(pose.pos[2] - scene.blocks[block].H / 2)
    if tilt >= grid_rules.max_tilt_deg:
        failures.append(f"{block} tilted {tilt:.0f}°")
    elif abs(bottom - top) >= grid_rules.rest_tolerance:
        failures.append(f"{block} not resting on {support} (its bottom at {bottom * 1000:.0f} mm, the top at "
                        f"{top * 1000:.0f} mm)")
    elif _turn(pose.yaw_deg(), yaw) >= rules.turn_deg:
        failures.append(f"{block} turned {_turn(pose.yaw_deg(), yaw):.0f}° from {support}")
    if offset > rules.offset:
        failures.append(f"{block} {offset * 1000:.1f} mm off {support}'s centre")
    return ActionVerdict(tuple(failures), tuple(handling.touches), handling.grip_gap, handling.slip,
                         offset - rules.offset, tilt, moved)


def _grasp_failures(block: str, width: float, handling: Handling, criteria: SuccessCriteria) -> list[str]:
    gap, tolerance = handling.grip_gap, criteria.grasp_tolerance
    if gap < width - tolerance:
        return [f"{block} not grasped (jaws closed to {gap * 1000:.0f} mm)"]
    if gap > width + tolerance:
        return [f"{block} grasped askew (jaw gap {gap * 1000:.0f} mm for a {width * 1000:.0f} mm block)"]
    if handling.slip > criteria.slip_tolerance:
        return [f"{block} slipped from the grasp ({handling.slip * 1000:.0f} mm)"]
    return []
