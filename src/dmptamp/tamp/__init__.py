"""The online loop of thesis Fig. 2.1 (`loop`), the world it acts in (`world`), and its records (`records`)."""

from dmptamp.tamp.loop import MIN_MOVE, OFF_CELL, LoopLimits, goal_reached, run_task, unreachable
from dmptamp.tamp.records import (
           ActionRecord,
           Anomaly,
           RunRecord,
           cells_json,
           distinct_shapes,
           motion_json,
           tracking_json,
)
from dmptamp.tamp.world import Disturbance, World

__all__ = ["MIN_MOVE", "OFF_CELL", "ActionRecord", "Anomaly", "Disturbance", "LoopLimits", "RunRecord", "World",
           "cells_json", "distinct_shapes", "goal_reached", "motion_json", "run_task", "tracking_json", "unreachable"]
