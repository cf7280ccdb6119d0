"""A MuJoCo world of stacks: places on a table, blocks of their own sizes standing in towers, the same hand.

The grid's `Simulation` with another scene and another judge: the table reaches `TABLE_MARGIN`
beyond the outermost places, each place's w_g square is drawn on it, and every block is a free box of
its own L × W × H, resting on the block below (or the table) at the heights the sizes add up to.  The
hand, its servo, the lift after closing, the contact watch and the times are `Simulation`'s; a grasp
is judged against the block's own width, an action by `world.stack_observation.check_stack_action`,
and `observe` shows stacks (`observe_stacks`).  Friction grasps only: no weld, no teleport.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dmptamp.control.execution import PickPlace
from dmptamp.errors import InputError
from dmptamp.sim.hand import HandSpec
from dmptamp.sim.robots import sim_settings
from dmptamp.sim.scene import block_body, cube_rgba, place_marks, scene_xml
from dmptamp.sim.settings import SimSettings
from dmptamp.sim.simulation import Recorder, Simulation
from dmptamp.world.grid import TABLE, table_extent
from dmptamp.world.observation import ActionVerdict, CubePose, Handling
from dmptamp.world.stack_observation import StackCriteria, StackObservation, check_stack_action, observe_stacks
from dmptamp.world.stacks import Scene, Stacks, as_cube, block_poses, top_height

START_CLEARANCE = 0.05   # m: a hand that starts over the tallest stack keeps this above its top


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
        if any(p.yaw for p in scene.places):
            raise InputError("places with a yaw are planned, not yet simulated: give every place yaw = 0")
        hand = self.settings.hand
        for name, size in scene.blocks.items():
            try:
                hand.check_blocks(as_cube(size), hand.grasp_height(as_cube(size)))
            except InputError as exc:
                raise InputError(f"block {name}: {exc}") from None
        self.scene = scene
        poses = block_poses(scene, stacks)
        bodies = "".join(block_body(b, tuple(poses[b]), (s.L / 2, s.W / 2, s.H / 2), cube_rgba(i))
                         for i, (b, s) in enumerate(scene.blocks.items()))
        xml = scene_xml(hand.mjcf(scene), table_extent(scene),
                        place_marks(scene.cell_xy, self.settings.criteria.cell_width) + bodies, self.settings.timestep)
        self._load(xml, list(scene.blocks), self._start(stacks), 0.0)

    def _start(self, stacks: Stacks) -> np.ndarray:
        empty = [p for p in self.scene.place_names if not stacks[p]]
        tallest = max((top_height(self.scene, stacks, t[-1]) for t in stacks.values() if t), default=0.0)
        over = empty[0] if empty else self.scene.place_names[0]
        return np.array([*self.scene.xy(over), max(self.settings.grasp_height, tallest + START_CLEARANCE)])

    def grasp_height_of(self, block: str) -> float:
        """The TCP's height above `block`'s bottom when grasping it (the hand's, for its size)."""
        return self.settings.hand.grasp_height(as_cube(self.scene.blocks[block]))

    def put_block(self, block: str, centre: np.ndarray, *, clearance: float, settle: float) -> bool:
        """Someone else sets `block` down upright, square, its centre at `centre` (x, y, z), then the world
        settles for `settle` s.  Refused (False, nothing changed) when it would come closer than `clearance`
        to anything but the table and what it stands on."""
        model, data = self.model, self.data
        saved = data.qpos.copy(), data.qvel.copy()
        self._put(block, np.asarray(centre, float), np.array([1.0, 0.0, 0.0, 0.0]))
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

    def _check_ends(self, move: PickPlace) -> None:
        for end in (move.source, move.target):
            if end is not None and end not in self.scene.blocks and not self.scene.is_place(end):
                raise InputError(f"'{end}' is neither a place nor a block of the scene")
