"""Grounding (§3.4): obstacles → policy → DMP, then the collision check after the policy (README: "A
collision check after the policy"), box by box against the blocks and the table.

The paths are checked here by a geometry of their own (`overlap_depth`: every waypoint, every box of the
hand, every block, in 3D), not by the sweep intervals the grounder uses.  Policies that are wrong on
purpose make the check work: one whose paths rise less than r_c asks for must be corrected, one whose
paths dive into the table must be refused.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dmptamp.config import GroundingConfig
from dmptamp.control.detour import DetourRequest
from dmptamp.control.geometry import Capsule, HandBoxes, separation
from dmptamp.control.separation import SeparationMonitoring
from dmptamp.errors import OutOfRangeError
from dmptamp.grounding import TABLE_TOLERANCE, DetourCheck, Grounder, block_boxes
from dmptamp.motion.dmp import Placement, Z
from dmptamp.motion.policy import Policy
from dmptamp.task.strips import Action
from dmptamp.world.grasps import turned_parts
from dmptamp.world.grid import Layout
from dmptamp.world.obstacles import Box

LAYOUT = Layout()
ACTION = Action("pickplace", ("cell11", "cell13", "cube1"))           # over cube2, which stands on cell12
BLOCKS = {"cube1": LAYOUT.xy("cell11"), "cube2": LAYOUT.xy("cell12"), "cube3": LAYOUT.xy("cell15")}
HAND = np.array([*LAYOUT.xy("cell14"), 0.02])                         # the pick comes from cell14, along Y


class Undershooting(Policy):
    """θ of a situation 0.2 lower than asked: its paths rise 0.2·l less than r_c says."""

    def theta(self, r_c, r_L):
        return super().theta(np.maximum(np.asarray(r_c, float) - 0.2, 0.0), r_L)


class Sinking(Policy):
    """θ with its Z weights negated: every path dives as deep as it should rise."""

    def theta(self, r_c, r_L):
        theta = super().theta(r_c, r_L).copy()
        theta[..., Z] *= -1
        return theta


def variant(cls: type[Policy], policy: Policy) -> Policy:
    return cls(**{f.name: getattr(policy, f.name) for f in dataclasses.fields(policy)})


def overlap_depth(path: np.ndarray, parts: list[Box], blocks: list[Box]) -> float:
    """How deep any box of the hand dips into any block at any waypoint: two boxes overlap when their
    footprints overlap on X and on Y and their Z ranges overlap; 0 when no waypoint overlaps."""
    depth = 0.0
    for part in parts:
        for block in blocks:
            over = np.ones(len(path), bool)
            for axis in (0, 1):
                gap = np.abs(path[:, axis] + part.centre[axis] - block.centre[axis])
                over &= gap < part.half[axis] + block.half[axis]
            bottom, top = path[:, 2] + part.bottom, path[:, 2] + part.top
            hit = over & (bottom < block.top) & (top > block.bottom)
            if hit.any():
                depth = max(depth, float((block.top - bottom[hit]).max()))
    return depth


def clear_of_everything(grounder: Grounder, grounded, blocks=BLOCKS) -> None:
    """The pick clears every block and the place every block but the carried one; neither presses the table."""
    boxes = block_boxes(blocks, LAYOUT.cube, grounder.cfg.footprint_margin)
    others = [b for name, b in boxes.items() if name != grounded.action.cube]
    for motion, parts, obstacles in ((grounded.pick, grounder.open_hand, list(boxes.values())),
                                     (grounded.place, grounder.loaded_hand, others)):
        assert overlap_depth(motion.positions, parts, obstacles) == 0.0, motion.kind
        lowest = motion.positions[:, 2].min() + min(p.bottom for p in parts)
        assert lowest >= -TABLE_TOLERANCE, (motion.kind, lowest)


def test_the_policys_paths_clear_every_block_box_by_box(reduced_policy):
    grounder = Grounder(reduced_policy, LAYOUT)
    g = grounder.ground(ACTION, BLOCKS, HAND)
    assert g.place.obstacles.pair is not None and g.pick.r_L == 1.0   # cube2 lies between cell11 and cell13
    assert g.pick.corrections == g.place.corrections == 0            # the trained policy needs no correction here
    clear_of_everything(grounder, g)


def test_a_policy_that_undershoots_is_corrected_until_its_paths_are_clear(reduced_policy):
    """The first paths dip into the blocks; r_c is raised by the missing height and the policy asked again."""
    low = variant(Undershooting, reduced_policy)
    grounder = Grounder(low, LAYOUT)
    g = grounder.ground(ACTION, BLOCKS, HAND)
    assert g.pick.corrections >= 1 and g.place.corrections >= 1
    assert g.pick.r_c > g.pick.obstacles.r_c and g.place.r_c > g.place.obstacles.r_c
    clear_of_everything(grounder, g)
    # without the correction, the place path (at the r_c of the obstacle description) carries cube1 into cube2
    grasp, target = np.array([*BLOCKS["cube1"], 0.02]), np.array([*LAYOUT.xy("cell13"), 0.02])
    uncorrected = Placement.between(grasp, target, grounder.dmp.cfg.demo_length).apply(
        grounder.dmp.rollout(low.theta(g.place.obstacles.r_c, g.place.r_L)))
    cube2 = block_boxes({"cube2": BLOCKS["cube2"]}, LAYOUT.cube, grounder.cfg.footprint_margin)["cube2"]
    assert overlap_depth(uncorrected, grounder.loaded_hand, [cube2]) > 0.005
    # max_corrections bounds the loop: one correction is enough here (none is refused, below)
    once = Grounder(low, LAYOUT, cfg=GroundingConfig(max_corrections=1)).ground(ACTION, BLOCKS, HAND)
    assert once.pick.corrections == once.place.corrections == 1


def test_a_path_that_cannot_be_made_clear_is_refused_in_one_line(reduced_policy):
    with pytest.raises(OutOfRangeError) as refused:
        Grounder(variant(Undershooting, reduced_policy), LAYOUT, cfg=GroundingConfig(max_corrections=0)).ground(
            ACTION, BLOCKS, HAND)
    assert str(refused.value) == "no collision-free pick path after 0 corrections of r_c"


def test_a_path_into_the_table_is_refused(reduced_policy):
    """Nothing stands in the way of this pick (along X, the open jaws straddle the cube): only the table
    check can see that the path dives under the table top."""
    blocks, hand = {"cube1": LAYOUT.xy("cell11")}, np.array([*LAYOUT.xy("cell12"), 0.02])
    fine = Grounder(reduced_policy, LAYOUT)
    clear_of_everything(fine, fine.ground(ACTION, blocks, hand), blocks)
    sinking = Grounder(variant(Sinking, reduced_policy), LAYOUT)
    with pytest.raises(OutOfRangeError, match="no collision-free pick path after 3 corrections of r_c"):
        sinking.ground(ACTION, blocks, hand)


# -- a detour around an obstacle at rest (control/detour.py R.12–R.13) ----------------------------

AT_REST = SeparationMonitoring()        # its thresholds for an obstacle at rest (R.12)
KEEP = 0.039                            # S_p⁰ at v_r = 1 m/s: 4 ms · 1 m/s + 50 ms / 2 · 1 m/s + 10 mm


def never_stopped(d, path):
    """The monitoring of R.12 lets the hand move at every waypoint: d ≥ S_p⁰(v) + 1 mm of band, with v the
    speed towards the obstacle if the hand moved at v_r = 1 m/s: 0.01 m + v · (4 ms + 25 ms)."""
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    towards = np.clip((d[:-1] - d[1:]) / step, 0.0, 1.0)
    return bool(d[0] > 0.011 and (d[1:] > 0.01 + towards * 0.029 + 0.001).all())


def detour_case(wrist_x, other="cell14"):
    """A place of cube1 (the jaws along X, yaw 90°) to cell17 (Y = 0.3) from a hand stopped at Y = 0.05, 0.08 m
    up, a forearm at rest lying across the way (along X, at Y = 0.175, 0.2 m up: too high to pass over within
    r_c* = 1), its wrist `wrist_x` m beyond the path's line (X = 0), cube3 on `other` (cell14: under the
    forearm, on the way)."""
    hand, goal = np.array([0.0, 0.05, 0.08]), np.array([*LAYOUT.xy("cell17"), 0.02])
    blocks = {"cube1": hand[:2], "cube3": LAYOUT.xy(other)}
    arm = Capsule.forearm(np.array([wrist_x, 0.175, 0.2]), np.array([1.0, 0.0, 0.0]))
    return blocks, hand, goal, arm


def test_a_detour_goes_beside_a_forearm_at_rest_clear_of_it_and_the_blocks(reduced_policy):
    grounder = Grounder(reduced_policy, LAYOUT)
    blocks, hand, goal, arm = detour_case(-0.02)
    motion = grounder.detour(DetourRequest("place", hand, goal, arm, AT_REST, None, (90.0, 90.0), "cube1"), blocks)
    path = motion.positions
    assert motion.kind == "place" and np.array_equal(path[0], hand) and np.allclose(path[-1], goal, atol=1e-3)
    assert motion.r_c <= reduced_policy.rc_range[1] and motion.yaw_start == motion.yaw_end == 90.0
    assert path[:, 0].max() > 0.1 and path[:, 2].max() < 0.15              # beside the wrist, not over the arm
    parts = turned_parts(grounder.loaded_hand, 90.0)
    cube3 = block_boxes({"cube3": blocks["cube3"]}, LAYOUT.cube, grounder.cfg.footprint_margin)["cube3"]
    assert overlap_depth(path, parts, [cube3]) == 0.0
    assert path[:, 2].min() + min(p.bottom for p in parts) >= -TABLE_TOLERANCE
    hand_boxes = HandBoxes.of(parts)
    d = np.array([separation(arm, hand_boxes, tcp) for tcp in path])
    assert never_stopped(d, path) and d[-1] >= KEEP                          # and it ends ≥ S_p⁰(v_r) away
    # the same move, over: no r_c within r_c* = 1 clears the forearm
    over = [grounder.dmp.rollout_between(reduced_policy.theta(r_c, 1.0), hand, goal) for r_c in (0.5, 1.0)]
    assert all(min(separation(arm, hand_boxes, tcp) for tcp in p) < KEEP for p in over)


def test_a_detour_is_refused_in_one_line_where_there_is_no_way_around(reduced_policy):
    grounder = Grounder(reduced_policy, LAYOUT)
    blocks, hand, goal, _ = detour_case(0.0, other="cell18")
    bar = Capsule(np.array([-0.6, 0.175, 0.25]), np.array([0.6, 0.175, 0.25]))   # across the table, 0.25 m up
    with pytest.raises(OutOfRangeError, match="no way around the obstacle to the place's end") as refused:
        grounder.detour(DetourRequest("place", hand, goal, bar, AT_REST, None, (90.0, 90.0), "cube1"), blocks)
    assert "\n" not in str(refused.value)
    over_goal = Capsule.forearm(np.array([0.05, 0.3, 0.1]), np.array([1.0, 0.0, 0.0]))
    with pytest.raises(OutOfRangeError, match=r"the obstacle is \d+ mm from the hand at the place's end"):
        grounder.detour(DetourRequest("place", hand, goal, over_goal, AT_REST, None, (90.0, 90.0), "cube1"), blocks)
    at_hand = Capsule.forearm(hand + [0.0, 0.0, 0.188], np.array([1.0, 0.0, 0.0]))   # 8 mm above the palm
    with pytest.raises(OutOfRangeError, match=r"the obstacle is \d+ mm from the hand, within the 12 mm"):
        grounder.detour(DetourRequest("place", hand, goal, at_hand, AT_REST, None, (90.0, 90.0), "cube1"), blocks)


def test_a_detour_with_nothing_near_is_the_least_shape_over_the_way(reduced_policy):
    grounder = Grounder(reduced_policy, LAYOUT)
    blocks, hand, goal, _ = detour_case(0.0)
    far = Capsule.forearm(np.array([0.6, 0.2, 0.08]), np.array([1.0, 0.0, 0.0]))
    motion = grounder.detour(DetourRequest("place", hand, goal, far, AT_REST, None, (90.0, 90.0), "cube1"), blocks)
    assert motion.r_c == grounder.cfg.clearance and motion.r_L == 1.0
    assert np.array_equal(motion.positions, grounder.dmp.rollout_between(reduced_policy.theta(0.1, 1.0), hand, goal))


def test_a_detour_turns_the_hand_as_a_grounded_move_does(reduced_policy):
    grounder = Grounder(reduced_policy, LAYOUT)
    blocks, hand, goal, _ = detour_case(0.0)
    far = Capsule.forearm(np.array([0.6, 0.2, 0.08]), np.array([1.0, 0.0, 0.0]))
    motion = grounder.detour(DetourRequest("place", hand, goal, far, AT_REST, None, (0.0, 90.0), "cube1"), blocks)
    assert (motion.yaw_start, motion.yaw_end) == (0.0, 90.0)
    assert motion.yaws[0] == 0.0 and motion.yaws[-1] == 90.0 and 0.0 < motion.yaws[len(motion.yaws) // 2] < 90.0
    # checked with the parts at 0° before the turn, at 90° after it, and their bound while turning
    check = DetourCheck.of(grounder.loaded_hand, (0.0, 90.0), [], far, AT_REST, hand)
    stages = check._stages(motion.positions)
    assert stages[0] == 0 and stages[-1] == 1 and (stages == 2).any()
    assert (np.diff(stages[stages != 2]) >= 0).all()                   # before, (while,) after: in that order
    assert (DetourCheck.of(grounder.loaded_hand, (90.0, 90.0), [], far, AT_REST, hand)._stages(motion.positions)
            == 0).all()


def test_a_detour_from_inside_the_floor_of_the_hands_boxes_first_moves_away(reduced_policy):
    """The hand's boxes bound it: 8 mm from the forearm by its boxes may be 20 mm as the monitoring measures
    the hand.  Then the detour's first stretch only moves away from it, and R.12 holds after that."""
    grounder = Grounder(reduced_policy, LAYOUT)
    blocks, hand, goal, _ = detour_case(0.0, other="cell13")   # cube3 out of the way
    above = Capsule.forearm(hand + [0.0, 0.0, 0.188], np.array([1.0, 0.0, 0.0]))   # 8 mm above the palm
    motion = grounder.detour(DetourRequest("place", hand, goal, above, AT_REST, 0.02, (90.0, 90.0), "cube1"), blocks)
    d = np.array([separation(above, HandBoxes.of(turned_parts(grounder.loaded_hand, 90.0)), tcp)
                  for tcp in motion.positions])
    assert d[0] < 0.011 and d[-1] >= KEEP
    first = int(np.argmax(np.diff(d) < 0)) if (np.diff(d) < 0).any() else len(d) - 1   # where it first approaches
    assert d[first] > 0.011 and never_stopped(d[first:], motion.positions[first:])


# -- a grasp yaw that keeps the plan groundable (issue 25: §3.5 once refused a pick the yaws before had made) --

def test_looking_ahead_keeps_the_main_random_stream_and_the_choice_where_the_plan_stays_groundable(reduced_policy):
    """The look-ahead grounds the next actions on a copy of the random stream: where the first yaw keeps
    them groundable, the action, its paths and the draws after it are exactly those without looking ahead."""
    nxt = Action("pickplace", ("cell15", "cell16", "cube3"))
    plain = Grounder(reduced_policy, LAYOUT, rng=np.random.default_rng(5))
    looking = Grounder(reduced_policy, LAYOUT, rng=np.random.default_rng(5))
    a = plain.ground(ACTION, BLOCKS, HAND)
    b = looking.ground(ACTION, BLOCKS, HAND, ahead=[nxt, Action("pickplace", ("cell12", "cell11", "cube2"))])
    assert np.array_equal(a.place.positions, b.place.positions) and a.place.yaw_end == b.place.yaw_end
    assert plain.rng.bit_generator.state == looking.rng.bit_generator.state


def test_a_yaw_that_leaves_the_next_action_ungroundable_gives_way_to_one_that_does_not(reduced_policy, monkeypatch):
    """Two yaws ground the first action; after the first of them the next one is refused, after the second it
    grounds: the second is taken, and without look-ahead (or where no yaw helps) the first."""
    grounder = Grounder(reduced_policy, LAYOUT)
    real = grounder.ground(ACTION, BLOCKS, HAND)
    turned = dataclasses.replace(real, place=dataclasses.replace(real.place, yaw_end=90.0))
    nxt = Action("pickplace", ("cell15", "cell16", "cube3"))

    def alternatives(self, action, pose):
        if action == ACTION:
            yield real
            yield turned
        elif pose.hand_yaw == 90.0:
            yield real
        else:
            raise OutOfRangeError("the pick needs r_c = 1.14, beyond the policy's trained r_c* = 1")

    monkeypatch.setattr(Grounder, "_grounded", alternatives)
    assert grounder.ground(ACTION, BLOCKS, HAND, ahead=[nxt]) is turned
    assert grounder.ground(ACTION, BLOCKS, HAND) is real
    monkeypatch.setattr(Grounder, "_grounded", lambda self, action, pose: iter([real]) if action == ACTION
                        else (_ for _ in ()).throw(OutOfRangeError("never")))
    assert grounder.ground(ACTION, BLOCKS, HAND, ahead=[nxt]) is real     # no yaw keeps it: the first, as before


def _overlaps(part: Box, tcp: np.ndarray, block: Box) -> bool:
    """Whether the hand's part at this TCP and the block intersect in 3D (an independent check, box by box)."""
    return all(abs(tcp[k] + part.centre[k] - block.centre[k]) < part.half[k] + block.half[k] for k in (0, 1)) and \
        tcp[2] + part.bottom < block.top and tcp[2] + part.top > block.bottom


def test_a_pick_refused_where_the_hand_stands_low_rises_first_and_clears_every_block(reduced_policy):
    """The open hand stands at the table 70 mm from a 3-block tower, the block to pick behind it: from there
    the pick needs more than r_c*; the hand rises straight up, then picks from above, touching nothing."""
    from dmptamp.grounding.stacks import StackGrounder
    from dmptamp.world.stack_geometry import stack_boxes
    from dmptamp.world.stacks import BlockSize, Place, Scene

    scene = Scene((Place("p1", 0.0, 0.0), Place("p2", 0.0, 0.10), Place("p3", 0.14, 0.0)),
                  {b: BlockSize() for b in "abcx"})
    stacks = {"p1": ("a", "b", "c"), "p2": ("x",), "p3": ()}
    grounder = StackGrounder(reduced_policy, scene)
    tcp = np.array([0.0, -0.07, grounder.grasp_height["x"]])
    situation = grounder.situation(tcp, grounder.grasp_pose(stacks, "x"), grounder.hand.parts(None, tcp[2]),
                                   list(stack_boxes(scene, stacks, grounder.cfg.footprint_margin).values()),
                                   (0.0, 0.0))
    with pytest.raises(OutOfRangeError):
        grounder._shaped("pick", situation)   # from where the hand stands: beyond the trained range
    pick = grounder.ground(Action("pickplace", ("p2", "p3", "x")), stacks, tcp).pick
    up = int(np.argmax(pick.positions[:, 2] >= tcp[2] + pick.rise - 1e-9))
    assert pick.rise > 0.1 and np.allclose(pick.positions[:up + 1, :2], tcp[:2])   # straight up first
    assert np.all(np.diff(pick.positions[:up + 1, 2]) > 0)
    others = [b for name, b in stack_boxes(scene, stacks, 0.0).items() if name != "x"]
    parts = grounder.hand.parts(None, tcp[2])
    assert not any(_overlaps(p, q, b) for q in pick.positions for p in parts for b in others)
    assert np.allclose(pick.positions[-1], grounder.grasp_pose(stacks, "x"), atol=1e-3)
