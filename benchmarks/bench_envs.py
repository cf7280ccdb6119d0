"""Issue 15: reference agents on the Gymnasium environments, 100 episodes each (`python -m benchmarks envs`).

Rearrange-v0 (the floating gripper, 3 × 3 grid, 8 cubes, 50 steps at most): a random agent (uniform
samples of the action space) against Fast Downward's plan (`PlannerAgent`).  Shape-v0 (both hands):
the thesis' policy against a uniform random θ and the unshaped demonstration θ_D.  The policy is the
default one (`dmptamp train`, seed 0); episode k is reset with seed k.  Prints Markdown tables.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np

import dmptamp  # registers the environments
from dmptamp.config import Config
from dmptamp.envs.agents import Agent, Episode, PlannerAgent, RandomAgent, ThesisPolicyAgent, run_episode
from dmptamp.experiments.training import train

EPISODES = 100


class DemoAgent:
    """The demonstration's θ_D, unshaped: the straight minimum-jerk move."""

    def __init__(self, theta: np.ndarray) -> None:
        self.theta = theta

    def act(self, observation: Any, info: dict[str, Any]) -> np.ndarray:
        return self.theta


def episodes(env: gymnasium.Env[Any, Any], agent: Callable[[int], Agent]) -> tuple[list[Episode], float]:
    start = time.perf_counter()
    return [run_episode(env, agent(seed), seed) for seed in range(EPISODES)], time.perf_counter() - start


def rearrange(policy: dmptamp.Policy) -> None:
    env = gymnasium.make("dmptamp/Rearrange-v0", policy=policy)
    print(f"\nRearrange-v0, floating gripper, 3×3 grid, 8 cubes, {EPISODES} episodes (seeds 0 … {EPISODES - 1}), "
          f"at most {env.unwrapped.max_steps} steps")
    print("\n| agent | success rate | mean actions | mean pickplaces executed | mean return | wall |")
    print("|---|---|---|---|---|---|")
    agents: dict[str, Callable[[int], Agent]] = {
        "random (uniform over the action space)": lambda seed: RandomAgent(env.action_space, seed=seed),
        "Fast Downward (`info[\"plan\"][0]`)": lambda seed: PlannerAgent(env.action_space, seed=seed)}
    for name, agent in agents.items():
        executed: list[int] = []
        counting = _counting(env, executed)
        done, wall = episodes(counting, agent)
        print(f"| {name} | {np.mean([e.success for e in done]):.0%} | {np.mean([e.steps for e in done]):.1f} | "
              f"{np.mean(executed):.1f} | {np.mean([e.reward for e in done]):.1f} | {wall:.0f} s |")
    env.close()


def _counting(env: gymnasium.Env[Any, Any], executed: list[int]) -> gymnasium.Env[Any, Any]:
    """`env`, counting the pickplaces the simulator executed in each episode into `executed`."""

    class Counting(gymnasium.Wrapper[Any, Any, Any, Any]):
        def reset(self, **kwargs: Any) -> Any:
            executed.append(0)
            return self.env.reset(**kwargs)

        def step(self, action: Any) -> Any:
            result = self.env.step(action)
            executed[-1] += int(result[4]["executed"])
            return result

    return Counting(env)


def shape(policy: dmptamp.Policy) -> None:
    print(f"\nShape-v0, {EPISODES} episodes (seeds 0 … {EPISODES - 1}) of each hand; cost = −reward (eq. 2.11, "
          "capped at the asked r_c, + 1 per collision)")
    print("\n| hand | agent | mean cost | collision rate | success rate | mean \\|r_c reached − asked\\| |")
    print("|---|---|---|---|---|---|")
    for robot in ("gripper", "panda"):
        env = gymnasium.make("dmptamp/Shape-v0", policy=policy, robot=robot)
        space, demo = env.action_space, env.unwrapped.dmp.theta_demo
        agents: dict[str, Callable[[int], Agent]] = {
            "thesis policy θ(r_c, r_L)": lambda seed: ThesisPolicyAgent(policy),
            "random θ (uniform over the box)": lambda seed, space=space: RandomAgent(space, seed=seed),
            "demonstration θ_D (unshaped)": lambda seed, demo=demo: DemoAgent(demo)}
        for name, agent in agents.items():
            done, _ = episodes(env, agent)
            asked = [_asked(env, e.seed) for e in done]
            gap = np.mean([abs(e.info["r_c"] - a) for e, a in zip(done, asked, strict=True)])
            print(f"| {robot} | {name} | {np.mean([-e.reward for e in done]):.3f} | "
                  f"{np.mean([e.info['collision'] for e in done]):.0%} | {np.mean([e.success for e in done]):.0%} | "
                  f"{gap:.3f} |")
        env.close()


def shape_situations(policy: dmptamp.Policy) -> None:
    """Shape-v0 with `action="situation"`: the thesis' choice (the observed situation) against a random one.
    The action goes through the policy, so every situation in the box is a shaped, collision-checked move; a
    random agent fails only where its r_c is too low for the blocks (issue 25: documented, not changed)."""
    print(f"\nShape-v0 with action=\"situation\", the floating gripper, {EPISODES} episodes")
    print("\n| agent | mean cost | collision rate | success rate |")
    print("|---|---|---|---|")
    env = gymnasium.make("dmptamp/Shape-v0", policy=policy, action="situation")
    agents: dict[str, Callable[[int], Agent]] = {
        "the observed situation (the thesis' grounding)": lambda seed: ThesisPolicyAgent(policy, action="situation"),
        "random (r_c, r_L), uniform over the box": lambda seed: RandomAgent(env.action_space, seed=seed)}
    for name, agent in agents.items():
        done, _ = episodes(env, agent)
        print(f"| {name} | {np.mean([-e.reward for e in done]):.3f} | "
              f"{np.mean([e.info['collision'] for e in done]):.0%} | {np.mean([e.success for e in done]):.0%} |")
    env.close()


def _asked(env: gymnasium.Env[Any, Any], seed: int) -> float:
    observation, _ = env.reset(seed=seed)
    return float(observation["situation"][0])


def main() -> None:
    start = time.perf_counter()
    policy = train(Config(), seed=0).policy
    print(f"policy: `dmptamp train`, seed 0 ({time.perf_counter() - start:.1f} s)")
    rearrange(policy)
    shape(policy)
    shape_situations(policy)


if __name__ == "__main__":
    main()
