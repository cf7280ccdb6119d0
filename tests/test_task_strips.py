"""STRIPS semantics: plan steps, instantiation and plan validation, on the thesis' appendix task and on
competition domains with negative preconditions and (in)equalities (tests/data/ipc)."""

from __future__ import annotations

import pytest

from dmptamp.errors import InvalidPlanError, PDDLError
from dmptamp.task import Action, domain, grid_problem, validate_plan
from dmptamp.task.strips import instantiate, successor
from dmptamp.world.grid import GridSpec, State
from test_task_pddl import ipc_task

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


def test_instantiate_substitutes_the_schema():
    instantiated = instantiate(domain(), appendix_problem(), Action.parse(APPENDIX_PLAN[0]))
    assert instantiated.precondition == {("on", "cell11", "cube3"), ("on", "cell19", "air")}
    assert instantiated.violated(appendix_problem().init) is None
    state = successor(appendix_problem().init, instantiated)
    assert ("on", "cell19", "cube3") in state and ("on", "cell11", "air") in state
    assert ("on", "cell11", "cube3") not in state and ("on", "cell19", "air") not in state


def test_appendix_plan_is_valid():
    final = validate_plan(domain(), appendix_problem(), [Action.parse(line) for line in APPENDIX_PLAN])
    assert final == {("on", cell, cube or "air") for cell, cube in APPENDIX_GOAL.items()}


def test_inapplicable_step_is_named():
    plan = [Action.parse(line) for line in APPENDIX_PLAN[1:]]
    with pytest.raises(InvalidPlanError,
                       match=r"step 1 \(pickplace cell12 cell11 cube8\).*\(on cell11 air\) does not hold"):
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


def steps(*lines: str) -> list[Action]:
    return [Action.parse(line) for line in lines]


def test_instantiate_binds_negative_preconditions_and_inequalities():
    satellite, problem = ipc_task("satellite")
    turn = instantiate(satellite, problem, Action.parse("turn_to satellite0 star0 phenomenon6"))
    assert turn.distinct == (("star0", "phenomenon6"),) and turn.equal == ()
    assert turn.violated(problem.init) is None
    termes, problem = ipc_task("termes")
    place = instantiate(termes, problem, Action.parse("place-block pos-0-0 pos-1-0 n0 n1"))
    assert place.negative_precondition == {("is-depot", "pos-1-0")}


@pytest.mark.parametrize("task, plan, message", [
    # (not (= ?d_new ?d_prev)): turning to where the satellite already points
    ("satellite", ["turn_to satellite0 phenomenon6 phenomenon6"],
     r"step 1 \(turn_to satellite0 phenomenon6 phenomenon6\) is not applicable: "
     r"\(not \(= phenomenon6 phenomenon6\)\) does not hold"),
    # (not (= ?b ?x)): a block moved off itself; the inequality is named before the missing (on c c)
    ("blocksworld-aima", ["move_to_table c a", "move a table b", "move_to_table b b"],
     r"step 3 \(move_to_table b b\) is not applicable: \(not \(= b b\)\) does not hold"),
    # (not (has-block)): the robot carries one block at a time
    ("termes", ["create-block pos-0-0", "create-block pos-0-0"],
     r"step 2 \(create-block pos-0-0\) is not applicable: \(not \(has-block\)\) does not hold"),
    # (not (IS-DEPOT ?bpos)): no block is placed on the depot
    ("termes", ["create-block pos-0-0", "move pos-0-0 pos-1-0 n0", "place-block pos-1-0 pos-0-0 n0 n1"],
     r"step 3 \(place-block pos-1-0 pos-0-0 n0 n1\) is not applicable: \(not \(is-depot pos-0-0\)\) does not hold"),
    # (not (= ?n1 ?n2)) of mprime's drink
    ("mprime", ["drink rice rice bosnia kentucky kentucky bosnia surrey"],
     r"step 1 \(drink rice rice .*\) is not applicable: \(not \(= rice rice\)\) does not hold"),
])
def test_violated_literal_is_named(task, plan, message):
    with pytest.raises(InvalidPlanError, match=message):
        validate_plan(*ipc_task(task), steps(*plan))


def test_negative_goal_is_checked():
    # the termes goal ends with (not (has-block)): a plan that builds the tower but keeps a block fails
    termes, problem = ipc_task("termes", "problem-2.pddl")
    assert problem.goal_negative == (("has-block",),)
    plan = steps("create-block pos-0-0", "move pos-0-0 pos-1-0 n0", "place-block pos-1-0 pos-1-1 n0 n1",
                 "move pos-1-0 pos-0-0 n0", "create-block pos-0-0", "move pos-0-0 pos-1-0 n0",
                 "move pos-1-0 pos-2-0 n0", "place-block pos-2-0 pos-2-1 n0 n1")
    final = validate_plan(termes, problem, plan)
    assert ("height", "pos-2-1", "n1") in final and ("has-block",) not in final
    keeps_a_block = plan + steps("move pos-2-0 pos-1-0 n0", "move pos-1-0 pos-0-0 n0", "create-block pos-0-0")
    with pytest.raises(InvalidPlanError, match=r"ends after 11 step.*: \(not \(has-block\)\) does not hold"):
        validate_plan(termes, problem, keeps_a_block)
