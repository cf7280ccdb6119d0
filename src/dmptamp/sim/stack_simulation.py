"""A MuJoCo world of stacks: places on a table, blocks of their own sizes standing in towers, the same hand.

The grid's `Simulation` with another scene and another judge: the table reaches `TABLE_MARGIN`
beyond the outermost places, each place's w_g square is drawn on it, and every block is a free box of
its own L × W × H, resting on the block below (or the table) at the heights the sizes add up to.  The
hand, its servo, the lift after closing, the contact watch and the times are `Simulation`'s; a grasp
is judged against the block's own width, an action by `world.stack_observation.check_stack_action`,
and `observe` shows stacks (`observe_stacks`).  Friction grasps only: no weld, no teleport.

A block is set down the way a careful hand sets one on a tower (`_set_down`): the place path ends
`HOVER` above its end, the hand settles there and reads where the block sits in it and where its
support stands now, and comes the last `HOVER` straight down with the TCP shifted by both, so that
the block, not the TCP, lands on the support's centre (a tower's top may have swayed a millimetre or
two since the action was grounded).  A carried block lags about 1 mm in the Panda's pads over a move (0.2 mm in the
gripper's); set down off centre so, each block of a tower moved its centre of mass further out,
the soft contacts gave, and the Panda's ten-block tower leaned 1.5° by its seventh block and fell.
The grid's `Simulation` keeps the thesis' place (the same results).

Towers stand because MuJoCo's solver runs to a tolerance of 1e-12 here (`TOLERANCE`), not its
default 1e-8: at 1e-8 the Newton solver stops after one iteration on a resting tower, and what it
leaves unsolved adds up, so that an eight-block tower of 40 mm cubes set up square and left alone
starts to rock after about 2 s, its top 2.5 mm off within 12 s (1e-10: 0.6 mm, 1e-11: 0.03 mm,
1e-12: 0.006 mm, at the same cost per step).  The grid keeps the default (the thesis' results).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from dmptamp.control.execution import PickPlace
from dmptamp.errors import InputError
from dmptamp.grounding.core import Refusal
from dmptamp.sim.arm_control import ArmController
from dmptamp.sim.arm_reach import ArmReach
from dmptamp.sim.hand import HandSpec
from dmptamp.sim.paths import lifted
from dmptamp.sim.robots import sim_settings
from dmptamp.sim.scene import block_body, cube_rgba, place_marks, scene_xml
from dmptamp.sim.settings import SimSettings
from dmptamp.sim.simulation import Recorder, Simulation
from dmptamp.world.grid import TABLE, table_extent
from dmptamp.world.observation import ActionVerdict, CubePose, Handling
from dmptamp.world.stack_geometry import block_poses, block_yaws, top_height
from dmptamp.world.stack_observation import StackCriteria, StackObservation, check_stack_action, observe_stacks
from dmptamp.world.stacks import Scene, Stacks, as_cube

TOLERANCE = 1e-12        # MuJoCo's solver tolerance here (module docstring); the grid keeps its default 1e-8
START_CLEARANCE = 0.05   # m: a hand that starts over the tallest stack keeps this above its top
HOVER = 0.005            # m: the place path ends this far above its end, where the block in the hand is read
DESCENT_TIME = 0.25      # s: the last HOVER straight down, the block's offset in the hand taken out
ALIGN_LIMIT = 0.005      # m: a larger shift is a slipped block or a pushed tower (the judge's to see), no lead


def stack_settings(hand: HandSpec, scene: Scene) -> SimSettings:
    """The simulator's settings for `hand` among the scene's blocks (`sim.robots.sim_settings` for the widest)."""
    return sim_settings(hand, as_cube(max(scene.blocks.values(), key=lambda size: size.W)))


class StackSimulation(Simulation):
    """A MuJoCo world of one stacking task (module docstring), acted in by `execute_pickplace`."""

    def __init__(self, scene: Scene, stacks: Stacks, *, settings: SimSettings | None = None,
                 recorder: Recorder | None = None, rules: StackCriteria | None = None) -> None:
        self.settings = settings or SimSettings()
        self.recorder = recorder
        self.render_s = 0.0
        self.dynamic = None
        self.rules = rules or StackCriteria()
        self.reset_stacks(scene, stacks)

    def reset_stacks(self, scene: Scene, stacks: Stacks) -> None:
        """Build the scene with the blocks of `stacks` at rest, the open hand `START_CLEARANCE` above the
        tallest stack, over the first empty place (or the first place): an arm at rest clears the towers."""
        stacks = scene.check_stacks(stacks, "state")
        hand = self.settings.hand
        for name, size in scene.blocks.items():
            try:
                hand.check_blocks(as_cube(size), hand.grasp_height(as_cube(size)))
            except InputError as exc:
                raise InputError(f"block {name}: {exc}") from None
        self.scene = scene
        poses, yaws = block_poses(scene, stacks), block_yaws(scene, stacks)
        bodies = "".join(block_body(b, tuple(poses[b]), (s.L / 2, s.W / 2, s.H / 2), cube_rgba(i), yaws[b])
                         for i, (b, s) in enumerate(scene.blocks.items()))
        xml = scene_xml(hand.mjcf(scene), table_extent(scene),
                        place_marks(scene.cell_xy, self.settings.criteria.cell_width) + bodies, self.settings.timestep,
                        tolerance=TOLERANCE)
        self._load(xml, list(scene.blocks), self._start(stacks), 0.0)
        self._reach = ArmReach(self.model, self._hand, list(scene.blocks)) if isinstance(self._hand, ArmController) \
            else None   # a floating hand has no links above it

    def _start(self, stacks: Stacks) -> np.ndarray:
        empty = [p for p in self.scene.place_names if not stacks[p]]
        tallest = max((top_height(self.scene, stacks, t[-1]) for t in stacks.values() if t), default=0.0)
        over = empty[0] if empty else self.scene.place_names[0]
        return np.array([*self.scene.xy(over), max(self.settings.grasp_height, tallest + START_CLEARANCE)])

    def grasp_height_of(self, block: str) -> float:
        """The TCP's height above `block`'s bottom when grasping it (the hand's, for its size)."""
        return self.settings.hand.grasp_height(as_cube(self.scene.blocks[block]))

    def put_block(self, block: str, centre: np.ndarray, *, clearance: float, settle: float, yaw: float = 0.0) -> bool:
        """Someone else sets `block` down upright, turned by `yaw` degrees, its centre at `centre` (x, y, z), then
        the world settles for `settle` s.  Refused (False, nothing changed) when it would come closer than
        `clearance` to anything but the table and what it stands on."""
        model, data = self.model, self.data
        saved = data.qpos.copy(), data.qvel.copy()
        half = math.radians(yaw) / 2
        self._put(block, np.asarray(centre, float), np.array([math.cos(half), 0.0, 0.0, math.sin(half)]))
        mujoco.mj_forward(model, data)
        own = model.geom(block).id
        for g in range(model.ngeom):
            if g == own or not (model.geom_contype[g] or model.geom_conaffinity[g]):
                continue
            gap = mujoco.mj_geomDistance(model, data, own, g, clearance, None)
            below = model.geom(g).name == TABLE or (model.geom(g).name in self.scene.blocks
                                                    and data.geom_xpos[g][2] < centre[2] - 1e-6)
            if gap < (-1e-4 if below else clearance):   # resting on what is below it is no collision
                data.qpos[:], data.qvel[:] = saved
                mujoco.mj_forward(model, data)
                return False
        self.hold(settle, "someone else")
        return True

    def check_reach(self, move: PickPlace) -> None:
        """Refusal when an arm's links above its hand would come within `sim.arm_reach.MARGIN` of a block along
        `move`'s paths (the IK replayed from the arm's posture now); nothing for a floating hand."""
        if self._reach is None:
            return
        pick, place = self._checked(move)
        touch = self._reach.first_touch(self.data, (("pick", pick, move.pick_yaw),
                                                    ("place", lifted(place, self.settings.lift), move.place_yaw)),
                                        move.cube)
        if touch is not None:
            raise Refusal(f"the {self._reach.label}'s {touch.link} would pass within "
                          f"{max(touch.distance, 0.0) * 1000:.0f} mm of {touch.block} on the {touch.path} path "
                          "(the links above the hand, replayed by the IK)", math.inf, (touch.block,))

    def observe_stacks(self) -> StackObservation:
        return observe_stacks(self.cube_poses(), self.scene, self.settings.criteria)

    def _judge(self, cube: str, target: str, poses: tuple[dict[str, CubePose], dict[str, CubePose]],
               handling: Handling) -> ActionVerdict:
        return check_stack_action(self.scene, (cube, target), poses, handling, (self.settings.criteria, self.rules))

    def _supports(self, move: PickPlace) -> tuple[str, ...]:
        """The blocks the carried one rests on before the lift and after the release."""
        return tuple(end for end in (move.source, move.target) if end is not None and end in self.scene.blocks)

    def _width(self, cube: str) -> float:
        return self.scene.blocks[cube].W

    def _set_down(self, ends: tuple[str, str], path: np.ndarray,
                  yaws: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The place path raised to end `HOVER` above its end (never below it), a settle, then straight down
        onto the support as it stands now, less the block's offset in the hand (module docstring)."""
        (cube, support), s, u = ends, self.settings, np.linspace(0.0, 1.0, len(path))
        hovering = path + np.outer(HOVER * u * u * (3.0 - 2.0 * u), [0.0, 0.0, 1.0])
        tracked, errors, _ = self._move(hovering, s.motion_time, "place", yaws, carried=cube)
        self.hold(s.settle_time, "place")
        aim = path[-1].copy()
        drift = self.cube_positions()[support][:2] - aim[:2] if support in self.scene.blocks else np.zeros(2)
        shift = drift - self._grip_offset(cube)[:2]   # where the support stands now, less the block's lead
        if np.linalg.norm(shift) <= ALIGN_LIMIT:
            aim[:2] += shift
        _, descent = self.follow(np.vstack([self.tcp, aim]), DESCENT_TIME, "place",
                                 None if yaws is None else yaws[[-1, -1]])
        self.hold(s.settle_time, "place")
        return tracked, np.concatenate([errors, descent])

    def _check_ends(self, move: PickPlace) -> None:
        for end in (move.source, move.target):
            if end is not None and end not in self.scene.blocks and not self.scene.is_place(end):
                raise InputError(f"'{end}' is neither a place nor a block of the scene")
