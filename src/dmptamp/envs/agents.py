"""Reference agents for the environments, and the loop that runs one episode.

An agent is anything with ``act(observation, info) -> action``: it sees what `reset` and `step`
return.  The references:

- `PlannerAgent` (Rearrange-v0): the first action of ``info["plan"]``, Fast Downward's plan from
  the observed state, so it replans after every step (the online loop of Fig. 2.1);
- `ThesisPolicyAgent` (Shape-v0): θ = policy(r_c, r_L) of the observed situation (§2.2.3, §3.3), or
  the situation itself when the environment takes (r_c, r_L);
- `RandomAgent` (either): a uniform sample of the action space, from its own seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium
import numpy as np

from dmptamp.motion.policy import Policy


class Agent(Protocol):
    def act(self, observation: Any, info: dict[str, Any]) -> Any: ...


class PlannerAgent:
    """Follows Fast Downward: the first action of ``info["plan"]`` (a random one when there is no plan)."""

    def __init__(self, action_space: gymnasium.Space[Any], *, seed: int = 0) -> None:
        self.fallback = RandomAgent(action_space, seed=seed)

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        plan = info.get("plan") or []
        return plan[0] if plan else self.fallback.act(observation, info)


class ThesisPolicyAgent:
    """The thesis' policy on Shape-v0: θ for the observed situation (r_c, r_L), without the library's
    collision check and r_c corrections (`grounding.Grounder` adds those)."""

    def __init__(self, policy: Policy, *, action: str = "theta") -> None:
        self.policy, self.action = policy, action

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        r_c, r_L = (float(v) for v in observation["situation"])
        if self.action == "situation":
            return np.array([r_c, r_L])
        return self.policy.theta(r_c, r_L)


class RandomAgent:
    """Uniform samples of the action space, from `seed`."""

    def __init__(self, action_space: gymnasium.Space[Any], *, seed: int = 0) -> None:
        self.action_space = action_space
        self.action_space.seed(seed)

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        return self.action_space.sample()


@dataclass(frozen=True)
class Episode:
    """What one episode gave: its return, steps, whether it succeeded, and the last step's info."""

    seed: int
    reward: float
    steps: int
    success: bool
    info: dict[str, Any]


def run_episode(env: gymnasium.Env[Any, Any], agent: Agent, seed: int) -> Episode:
    """Reset `env` with `seed` and let `agent` act until the episode terminates or is truncated."""
    observation, info = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        observation, reward, terminated, truncated, info = env.step(agent.act(observation, info))
        total, steps, done = total + float(reward), steps + 1, terminated or truncated
    return Episode(seed, total, steps, bool(info.get("is_success", False)), info)
