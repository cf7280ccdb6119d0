"""The grasp yaw of an action (thesis ch. 4, `world.grasps`): which yaws' picks and places can be made, in the
order of their r_c (the thesis' 0° unless 90° is lower by more than `TURNED_BIAS`), and the regrasp that
turns the open hand in place over the block it just released."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.grounding.core import GroundingCore
from dmptamp.grounding.records import Motion, Situation
from dmptamp.world.grasps import (
    IN_PLACE,
    YAW_TOLERANCE,
    YAWS,
    nearest_turn,
    overlap_matrix,
    turn_in_place_clear,
    turned_parts,
)
from dmptamp.world.obstacles import Box, Obstacles

# r_c (pick + place) by which the turned grasp must do better than the thesis' 0° to be taken: a release
# with the jaws along X leaves the next pick along X to lift a finger over the released block (measured:
# a Panda run at the default pitch refused such a pick of 85 mm blocks, r_c 1.29, beyond the trained 1)
TURNED_BIAS = 0.1


@dataclass(frozen=True)
class Context:
    """What every yaw of one action is grounded from."""

    offset: float                 # the block's yaw from square (degrees; 0 with `grasp="fixed"`)
    tcp: FloatArray               # the TCP now, m
    hand_yaw: float               # degrees
    grasp: FloatArray             # the grasp pose
    target: FloatArray            # the release pose
    boxes: dict[str, Box]         # every block
    others: dict[str, Box]        # every block but the one to move


def rise(pick: Motion | Situation) -> float:
    """The r_c of a pick: described (a situation) or already made (a turn in place)."""
    return pick.obstacles.r_c if isinstance(pick, Motion) else pick.obst.r_c


class Touch(NamedTuple):
    """Why a grasp yaw is refused before any motion: the open hand would touch these neighbouring blocks."""

    why: str
    blocks: tuple[str, ...]


def in_order(core: GroundingCore, context: Context, refusals: list[tuple[float, str, tuple[str, ...] | None]]
              ) -> Iterator[tuple[float, Motion | Situation, Situation]]:
    """The yaws' pick and place situations, lower r_c (pick + place, 0° by `TURNED_BIAS` ahead) first.

    A yaw whose pick alone shows that it cannot be the lower one is described only if the lower ones
    fail to ground; so is every other yaw when 0° is as low as any can be (`_place_floor`)."""
    candidates: list[tuple[float, float, Motion | Situation, Situation]] = []
    floor, later = core.cfg.clearance, []
    yaws = YAWS if core.grasp == "auto" else YAWS[:1]
    for k, yaw in enumerate(yaws):
        bias = 0.0 if yaw == YAWS[0] else TURNED_BIAS
        beat = candidates[0][0] - bias - floor if candidates else math.inf   # what its pick must stay under
        found = candidate(core, yaw, context, beat)
        if isinstance(found, Touch):
            refusals.append((yaw, found.why, found.blocks))
        elif found is None:
            later.append(yaw)
        else:
            candidates.append((rise(found[0]) + found[1].obst.r_c + bias, yaw, *found))
            floor = place_floor(core, found[1]) if yaw == YAWS[0] else floor
            if yaw == YAWS[0] and candidates[0][0] <= core.cfg.clearance + floor + TURNED_BIAS:
                later += yaws[k + 1:]
                break
    for _, yaw, pick, place in sorted(candidates, key=lambda c: c[0]):   # stable: 0° first on a tie
        yield yaw, pick, place
    for yaw in later:
        found = candidate(core, yaw, context, math.inf)
        if isinstance(found, Touch):
            refusals.append((yaw, found.why, found.blocks))
        elif found is not None:
            yield yaw, *found


def candidate(core: GroundingCore, yaw: float, c: Context,
              beat: float) -> tuple[Motion | Situation, Situation] | Touch | None:
    """The pick and place situations of a grasp in `yaw` (+ the block's offset); why not (a refusal);
    or None when its pick's r_c alone reaches `beat`, so that it cannot be the lower one."""
    offset, tcp, hand_yaw, grasp, target, boxes, others = (c.offset, c.tcp, c.hand_yaw, c.grasp, c.target,
                                                            c.boxes, c.others)
    grasp_yaw = nearest_turn(yaw + offset, hand_yaw)
    place_yaw = grasp_yaw - offset
    start_yaw = grasp_yaw if abs(grasp_yaw - hand_yaw) < YAW_TOLERANCE else hand_yaw   # measured: no turn
    blocked = touched_blocks(core, grasp, grasp_yaw, others)
    if blocked:
        return Touch(f"the open hand would touch {', '.join(blocked)}", tuple(blocked))
    pick: Motion | Situation
    if np.hypot(*(grasp - tcp)[:2]) < IN_PLACE:   # a regrasp over the block it just released
        turn = turn_in_place(core, np.asarray(tcp, float), grasp, others, (start_yaw, grasp_yaw))
        if turn is None:
            return Touch("the open hand cannot turn in place between the blocks", tuple(others))
        pick = turn
    else:
        pick = core.situation(np.asarray(tcp, float), grasp, core.open_hand, list(boxes.values()),
                               (start_yaw, grasp_yaw))
    if rise(pick) >= beat:
        return None
    blocked = touched_blocks(core, target, place_yaw, others)
    if blocked:
        return Touch(f"the open hand would touch {', '.join(blocked)}", tuple(blocked))
    return pick, core.situation(grasp, target, core.loaded_hand, list(others.values()), (grasp_yaw, place_yaw))


def turn_in_place(core: GroundingCore, tcp: FloatArray, grasp: FloatArray, others: dict[str, Box],
          yaws: tuple[float, float]) -> Motion | None:
    """A pick that only turns the open hand in place over the block, or stays (None: it would touch a
    neighbour)."""
    start = time.perf_counter()
    low = [p for p in core.open_hand if core.grasp_height + p.bottom < core.layout.cube.H]
    # the block between the jaws reaches its corners' radius (whatever its yaw) from the axis, if centred
    inner = float(np.hypot(*(grasp - tcp)[:2])) + core.layout.cube.L / np.sqrt(2) + core.cfg.footprint_margin
    if yaws[0] != yaws[1] and not turn_in_place_clear(low, inner, list(others.values()), tcp):
        return None
    path = np.linspace(tcp, grasp, core.dmp.cfg.n_steps + 1)
    still = Obstacles(pair=None, r_L=None, height=0.0, r_c=0.0, blocked=())
    return Motion("turn", path, 0.0, 1.0, still, 0, time.perf_counter() - start, *yaws)


def place_floor(core: GroundingCore, place: Situation) -> float:
    """The least r_c any yaw's place can have: the carried block, the lowest part and square (the same
    box in every yaw), must clear what it passes over in every yaw: clearance + H_block / l.  (A pick's
    least r_c is the clearance.)  Without a turn only: a turning place's parts differ by stretch."""
    if place.yaws[0] != place.yaws[1]:
        return core.cfg.clearance
    carried = turned_parts(core.loaded_hand, place.yaws[0])[-1]
    length = float(np.hypot(*(place.goal - place.start)[:2]))
    if length < 1e-9:   # no way across: the place is refused as a zero-length move when its path is made
        return core.cfg.clearance
    needs = [sw.block.top + core.cfg.margin - sw.part.bottom - float(place.start[2]) for sw in place.swept
             if sw.part is carried and sw.s_b > 0.0 and sw.s_a < length]
    return max([0.0, *needs]) / length + core.cfg.clearance


def touched_blocks(core: GroundingCore, pose: FloatArray, yaw: float, others: dict[str, Box]) -> list[str]:
    """The blocks that the open hand, turned by `yaw`, would touch with its TCP at `pose`."""
    x, y = float(pose[0]), float(pose[1])
    near = [(name, b) for name, b in others.items()   # a block farther than the hand reaches is no matter
            if math.hypot(b.centre[0] - x, b.centre[1] - y) < core.reach + math.hypot(*b.half)]
    if not near:
        return []
    parts = turned_parts(core.open_hand, yaw)
    hit = np.asarray(overlap_matrix(parts, [b for _, b in near], pose).any(axis=0))
    return [name for (name, _), touched in zip(near, hit.tolist(), strict=True) if touched]
