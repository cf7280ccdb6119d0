"""Gymnasium environments of the thesis' two levels (docs/gymnasium.md).

- ``dmptamp/Rearrange-v0`` (`envs.rearrange.RearrangeEnv`), the task level: one step is one
  ``pickplace`` (source cell, target cell), grounded by the library and executed in MuJoCo; `info`
  carries what Fast Downward would do from here.
- ``dmptamp/Stack-v0`` (`envs.stack.StackEnv`), towers: one step moves a stack's top block onto a
  clear support, grounded and executed in MuJoCo; a given stacking task or random ones.
- ``dmptamp/Shape-v0`` (`envs.shape.ShapeEnv`), the motion level: one episode is one move among
  blocks (the situation of §3.1), one step the DMP weights θ (or the situation (r_c, r_L) given to
  the policy); the reward is the shaping cost of eq. 2.7–2.11 and a collision penalty.

`register` (called when this package is imported, see `dmptamp.registration`) adds them to
Gymnasium's registry with string entry points: the environments' modules, and MuJoCo with them,
load only when `gymnasium.make` builds one.
`envs.agents` holds the reference agents: Fast Downward's plan, the thesis' policy, random actions.
"""

from __future__ import annotations

import gymnasium

ENTRY_POINTS = {
    "dmptamp/Rearrange-v0": "dmptamp.envs.rearrange:RearrangeEnv",
    "dmptamp/Shape-v0": "dmptamp.envs.shape:ShapeEnv",
    "dmptamp/Stack-v0": "dmptamp.envs.stack:StackEnv",
}


def register() -> None:
    """Register the environments with Gymnasium (once: a second call changes nothing)."""
    for env_id, entry_point in ENTRY_POINTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


register()
