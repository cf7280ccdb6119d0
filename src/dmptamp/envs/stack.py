"""``dmptamp/Stack-v0``: towers as a Gymnasium environment, one ``pickplace`` of the stacking domain a step.

An episode is one stacking task: the one given (``task``: a `StackTask`, or a stacking TOML file or a
blocks-world problem), or a random one (`world.stacks.random_stack_task`: ``blocks`` 0.04 m cubes on
``places`` places, whole arrangements) drawn from the seed of `reset`.  One step moves the top block
of a stack onto a clear support, grounded by the library (`grounding.stacks.StackGrounder`) and
carried in MuJoCo by friction (`sim.StackSimulation`), with the floating gripper or the Panda.

Spaces (blocks in the scene's order, index k; supports the places, then the blocks, index s)::

    action         MultiDiscrete([blocks, places + blocks])   (block, target support)
    observation    Dict:
      observation    Box (7·blocks + 3,): each block's centre (x, y, z, m) and quaternion (w ≥ 0), the TCP
      achieved_goal  MultiDiscrete([places + blocks + 1] · blocks): each block's support now, s + 1 (0: none)
      desired_goal   the same for the goal's facts (0: a block the goal leaves free)

Reward −1 per step, plus `goal_bonus` (10) on the step that reaches the goal (every fact of the goal
holds and no block is off every support).  `terminated` at the goal, or when a block has fallen (the
environment does not put blocks back; the command line's loop does); `truncated` after `max_steps`.
An action that cannot be carried out (a block under another, a support that is not clear, a move
beyond the policy's range) is refused without simulating and costs its −1; a step after termination
earns nothing.  `info`: ``is_success``, ``failure``, ``action`` (the ``pickplace`` in the stacking
domain's notation), ``executed``, ``collision``, ``steps``, and ``plan``: what Fast Downward does from
the stacks observed now, as actions of this space.

Keywords of `gymnasium.make`: ``task``, ``places`` (4), ``blocks`` (6), ``robot``, ``policy``,
``planner`` ("fd" or "fd-lama"; default "fd"), ``plan_time_limit`` (10 s), ``max_steps`` (50),
``goal_bonus``, ``render_mode``, ``width``, ``height``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from dmptamp.envs.common import RENDER_FPS, RENDER_MODES, Screen, Screened, check_robot, index_pair, resolve_policy
from dmptamp.envs.rearrange import POSITION_BOUND, quaternion
from dmptamp.errors import DmptampError, InputError, OutOfRangeError
from dmptamp.experiments.stacking import STACK_PLANNERS
from dmptamp.grounding.stacks import StackGrounder
from dmptamp.motion.policy import Policy
from dmptamp.sim.robots import hand_spec
from dmptamp.sim.stack_simulation import StackSimulation, stack_settings
from dmptamp.task.planner import MAX_TIME_LIMIT, searched
from dmptamp.task.stacking import plan_stacks
from dmptamp.task.strips import Action
from dmptamp.world.grid import TABLE
from dmptamp.world.stack_observation import StackObservation
from dmptamp.world.stacks import (
    MAX_BLOCKS,
    StackTask,
    cube_scene,
    random_stack_task,
    supports,
)

ObsDict = dict[str, Any]


class StackEnv(Screened, gymnasium.Env[ObsDict, np.ndarray]):
    """Stacking blocks, one pickplace a step (see the module docstring)."""

    metadata = {"render_modes": RENDER_MODES, "render_fps": RENDER_FPS}

    def __init__(self, render_mode: str | None = None, *, task: StackTask | str | Path | None = None,  # noqa: PLR0913
                 places: int = 4, blocks: int = 6, robot: str = "gripper", policy: Policy | str | Path | None = None,
                 planner: str = "fd", plan_time_limit: float = 10.0, max_steps: int = 50, goal_bonus: float = 10.0,
                 width: int = 640, height: int = 480) -> None:
        self.task = _task_of(task)
        if self.task is None and not (2 <= places <= 16 and 1 <= blocks <= MAX_BLOCKS):
            raise InputError(f"random towers take 2 to 16 places and 1 to {MAX_BLOCKS} blocks, got {places}, {blocks}")
        scene = self.task.scene if self.task is not None else cube_scene(places, blocks)
        if searched(planner) not in STACK_PLANNERS:
            raise InputError(f"towers are planned by {' or '.join(STACK_PLANNERS)}, got {planner!r}")
        if not 0 < plan_time_limit <= MAX_TIME_LIMIT or max_steps < 1 or not np.isfinite(goal_bonus):
            raise InputError(f"plan_time_limit must be positive seconds up to {MAX_TIME_LIMIT:,.0f}, max_steps at "
                             "least 1, goal_bonus finite; got "
                             f"{plan_time_limit}, {max_steps}, {goal_bonus}")
        self.scene, self.planner, self.plan_time_limit = scene, planner, plan_time_limit
        self.max_steps, self.goal_bonus, self.robot = max_steps, goal_bonus, check_robot(robot)
        self.hand = hand_spec(robot)
        self.policy = resolve_policy(policy)
        self.blocks, self.supports = list(scene.blocks), [*scene.place_names, *scene.blocks]
        n, s = len(self.blocks), len(self.supports)
        self.action_space = spaces.MultiDiscrete([n, s])
        high = np.concatenate([np.tile([POSITION_BOUND] * 3 + [1.0] * 4, n), [POSITION_BOUND] * 3])
        self._bounds = (-high, high)
        self.observation_space = spaces.Dict({"observation": spaces.Box(-high, high, dtype=np.float64),
                                              "achieved_goal": spaces.MultiDiscrete([s + 1] * n),
                                              "desired_goal": spaces.MultiDiscrete([s + 1] * n)})
        self.render_mode = render_mode
        self._screen = Screen(render_mode, robot, width=width, height=height)
        self._sim: StackSimulation | None = None
        self._grounder: StackGrounder | None = None
        self._current: StackTask | None = None
        self._steps, self._caption = 0, ""
        self._ended: tuple[ObsDict, dict[str, Any]] | None = None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[ObsDict, dict[str, Any]]:
        """The given task, or a random one from `seed`, in a fresh simulation."""
        super().reset(seed=seed)
        self._current = self.task or random_stack_task(self.scene, self.np_random)
        rng = np.random.default_rng(int(self.np_random.integers(2**63 - 1)))   # r_L of free moves (§3.4.2)
        self._sim = StackSimulation(self.scene, self._current.initial, settings=stack_settings(self.hand, self.scene),
                                    recorder=self._screen.recorder)
        self._grounder = StackGrounder(self.policy, self.scene, hand=self.hand, rng=rng)
        self._steps, self._caption, self._ended = 0, "reset", None
        seen = self._sim.observe_stacks()
        if self.render_mode == "human":
            self.render()
        return self._observation(seen), self._info(seen, None, executed=False, collision=False)

    def step(self, action: np.ndarray) -> tuple[ObsDict, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._sim is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if self._ended is not None:
            last, info = self._ended
            return last, 0.0, True, False, {**info, "failure": "the episode has ended; call reset()"}
        self._steps += 1
        move, failure, executed, collision = self._act(action)
        seen = self._sim.observe_stacks()
        info = self._info(seen, failure, executed=executed, collision=collision, move=move)
        terminated = info["is_success"] or bool(seen.fallen)
        obs = self._observation(seen)
        self._ended = (obs, info) if terminated else None
        self._caption = f"{move or 'no action'}: {failure or 'succeeded'}"
        if self.render_mode == "human":
            self.render()
        reward = -1.0 + (self.goal_bonus if info["is_success"] else 0.0)
        return obs, reward, bool(terminated), not terminated and self._steps >= self.max_steps, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: object = None) -> np.ndarray:
        """The step reward from the goals (gymnasium-robotics' convention): a desired 0 matches anything."""
        desired = np.asarray(desired_goal)
        reached = np.all((desired == 0) | (np.asarray(achieved_goal) == desired), axis=-1)
        reward: np.ndarray = -1.0 + self.goal_bonus * reached
        return reward

    # -- acting ---------------------------------------------------------------------------------------

    def _act(self, action: object) -> tuple[str | None, str | None, bool, bool]:
        """(the pickplace, why it failed or None, whether it was simulated, whether it collided)."""
        assert self._sim is not None and self._grounder is not None
        n, s = len(self.blocks), len(self.supports)
        decoded = index_pair(action, (n, s), "(block, support) indices",
                             f"block indices lie in 0 … {n - 1}, supports in 0 … {s - 1}")
        if isinstance(decoded, str):
            return None, f"refused: {decoded}", False, False
        block, target = self.blocks[decoded[0]], self.supports[decoded[1]]
        stacks = self._sim.observe_stacks().stacks
        below = supports(stacks).get(block)
        move = f"pickplace {below or 'off-place'} {target} {block}"
        why = _why_not(stacks, block, target)
        if why is not None:
            return move, f"refused: {why}", False, False
        poses = self._sim.cube_poses()
        try:
            grounded = self._grounder.ground(Action("pickplace", (str(below), target, block)), stacks, self._sim.tcp,
                                             observed={b: p.pos for b, p in poses.items()},
                                             hand_yaw=self._sim.hand_yaw)
            report = self._sim.execute_pickplace(grounded.pickplace(below, label=f"step {self._steps}"))
        except OutOfRangeError as exc:
            return move, f"refused: {exc}", False, False
        except DmptampError as exc:   # the simulation became unstable
            return move, str(exc), True, False
        return move, report.failure, True, bool(report.verdict.touches)

    # -- observing ------------------------------------------------------------------------------------

    def _observation(self, seen: StackObservation) -> ObsDict:
        assert self._sim is not None and self._current is not None
        poses = self._sim.cube_poses()
        parts = [np.concatenate([poses[b].pos, quaternion(poses[b].rot)]) for b in self.blocks]
        vector = np.clip(np.concatenate([*parts, self._sim.tcp]), *self._bounds)
        below = supports(seen.stacks)
        achieved = [self.supports.index(below[b]) + 1 if b in below else 0 for b in self.blocks]
        wanted = {f.block: f.support for f in self._current.goal}
        desired = [0 if wanted.get(b) in (None, TABLE) else self.supports.index(wanted[b]) + 1 for b in self.blocks]
        return {"observation": vector.astype(np.float64), "achieved_goal": np.array(achieved, dtype=np.int64),
                "desired_goal": np.array(desired, dtype=np.int64)}

    def _info(self, seen: StackObservation, failure: str | None, *, executed: bool, collision: bool,
              move: str | None = None) -> dict[str, Any]:
        assert self._current is not None
        success = not seen.fallen and self._current.satisfied(seen.stacks)
        if failure is None and seen.fallen:
            failure = f"{', '.join(seen.fallen)} fell: the episode ends"
        plan = [] if success or seen.fallen else self._plan(seen)
        return {"is_success": success, "failure": failure, "action": move, "executed": executed,
                "collision": collision, "steps": self._steps, "plan": plan}

    def _plan(self, seen: StackObservation) -> list[np.ndarray]:
        assert self._current is not None
        try:
            actions = plan_stacks(self._current, self.planner, time_limit=self.plan_time_limit,
                                  initial=seen.stacks).actions
        except DmptampError:   # no plan, or none in time
            return []
        return [np.array([self.blocks.index(a.cube), self.supports.index(a.target)], dtype=np.int64) for a in actions]


def _task_of(task: StackTask | str | Path | None) -> StackTask | None:
    if task is None or isinstance(task, StackTask):
        return task
    from dmptamp.task.files import read_any_task

    found = read_any_task(task)
    if not isinstance(found, StackTask):
        raise InputError(f"{task} is a grid task: dmptamp/Rearrange-v0 runs those")
    return found


def _why_not(stacks: dict[str, tuple[str, ...]], block: str, target: str) -> str | None:
    """Why moving `block` onto `target` is no action of the stacking domain now, or None."""
    tops = {tower[-1] for tower in stacks.values() if tower}
    if block not in tops:
        return f"{block} is not clear (or lies on no support)"
    if target == block:
        return f"{block} cannot go onto itself"
    if target in stacks and stacks[target] or target not in stacks and target not in tops:
        return f"{target} is not clear"
    if supports(stacks).get(block) == target:
        return f"{block} is on {target} already"
    return None
