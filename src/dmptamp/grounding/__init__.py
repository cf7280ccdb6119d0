"""Grounding a symbolic action without search (thesis Fig. 2.1, blue): obstacles → policy → DMP.

- `grounder`: `Grounder`, the action's pick and place (the whole story in its docstring);
- `core`: a move's situation and its path, the collision check after the policy;
- `yaws`: the grasp yaw of an action (thesis ch. 4);
- `detour`: the rest of a move around an obstacle at rest;
- `records`: `Motion`, `GroundedAction`, `Situation`.
"""

from dmptamp.grounding.detour import DETOUR_PLANES, DetourCheck
from dmptamp.grounding.grounder import Grounder
from dmptamp.grounding.records import TABLE_TOLERANCE, GroundedAction, Motion, Situation, block_boxes
from dmptamp.grounding.yaws import TURNED_BIAS

__all__ = ["DETOUR_PLANES", "TABLE_TOLERANCE", "TURNED_BIAS", "DetourCheck", "GroundedAction", "Grounder", "Motion",
           "Situation", "block_boxes"]
