"""STRIPS semantics: plan steps, grounding and plan validation, on the thesis' appendix task."""

from __future__ import annotations

import pytest

from dmptamp.errors import InvalidPlanError, PDDLError
from dmptamp.task import Action, domain, grid_problem, validate_plan
from dmptamp.task.strips import ground, successor
from dmptamp.world.grid import GridSpec, State

# Appendix A: the ten actions of the example task, in the thesis' notation.
APPENDIX_PLAN = """\
pickplace cell11 cell19 cube3
pickplace cell12 cell11 cube8
pickplace cell14 cell12 cube1
pickplace cell16 cell14 cube6
pickplace cell15 cell16 cube5
pickplace cell17 cell15 cube7
pickplace cell11 cell17 cube8
pickplace cell18 cell11 cube4
pickplace cell13 cell18 cube2
pickplace cell19 cell13 cube3""".splitlines()

# Its initial state, read off the plan (cell19 is the one free cell) ...
APPENDIX_INITIAL: State = {"cell11": "cube3", "cell12": "cube8", "cell13": "cube2", "cell14": "cube1",
                           "cell15": "cube5", "cell16": "cube6", "cell17": "cube7", "cell18": "cube4", "cell19": None}
# ... and the state it ends in.
APPENDIX_GOAL: State = {"cell11": "cube4", "cell12": "cube1", "cell13": "cube3", "cell14": "cube6",
                        "cell15": "cube7", "cell16": "cube5", "cell17": "cube8", "cell18": "cube2", "cell19": None}


def appendix_problem():
    return grid_problem(GridSpec(3, 3), APPENDIX_INITIAL, APPENDIX_GOAL, "appendix")


def test_action_notation_and_fields():
    action = Action.parse("(PickPlace cell11 cell19 cube3)")
    assert action == Action("pickplace", ("cell11", "cell19", "cube3"))
    assert str(action) == "pickplace cell11 cell19 cube3"
    assert (action.source, action.target, action.cube) == ("cell11", "cell19", "cube3")
    with pytest.raises(AttributeError, match="not a pickplace"):
        _ = Action("slide", ("t1", "p1", "p2")).cube


def test_ground_substitutes_the_schema():
    grounded = ground(domain(), appendix_problem(), Action.parse(APPENDIX_PLAN[0]))
    assert grounded.precondition == {("on", "cell11", "cube3"), ("on", "cell19", "air")}
    state = successor(appendix_problem().init, grounded)
    assert ("on", "cell19", "cube3") in state and ("on", "cell11", "air") in state
    assert ("on", "cell11", "cube3") not in state and ("on", "cell19", "air") not in state


def test_appendix_plan_is_valid():
    final = validate_plan(domain(), appendix_problem(), [Action.parse(line) for line in APPENDIX_PLAN])
    assert final == {("on", cell, cube or "air") for cell, cube in APPENDIX_GOAL.items()}


def test_inapplicable_step_is_named():
    plan = [Action.parse(line) for line in APPENDIX_PLAN[1:]]
    with pytest.raises(InvalidPlanError, match=r"step 1 \(pickplace cell12 cell11 cube8\).*\(on cell11 air\) does not hold"):
        validate_plan(domain(), appendix_problem(), plan)


def test_short_plan_misses_the_goal():
    plan = [Action.parse(line) for line in APPENDIX_PLAN[:-1]]
    with pytest.raises(InvalidPlanError, match="ends after 9 step.*without reaching the goal"):
        validate_plan(domain(), appendix_problem(), plan)


@pytest.mark.parametrize("step, message", [
    ("push cell11 cell19 cube3", "unknown action 'push'.*defines: pickplace"),
    ("pickplace cell11 cell19", "takes 3 argument"),
    ("pickplace cell11 cell99 cube3", "unknown object 'cell99'"),
    ("pickplace cube3 cell19 cell11", "'cube3' is a cube, but \\?from must be a cell"),
])
def test_bad_step_is_an_input_error(step, message):
    with pytest.raises(PDDLError, match=message):
        validate_plan(domain(), appendix_problem(), [Action.parse(step)])
