"""Reading PDDL: the shipped domain, generated problems, competition (IPC) domains with :equality and
:negative-preconditions (tests/data/ipc), and every kind of bad input (with file:line)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmptamp.errors import InputError, PDDLError
from dmptamp.task import domain, domain_text, parse_domain, parse_problem, problem_text, read_domain, read_problem
from dmptamp.task.pddl import Domain, Problem
from dmptamp.world.grid import AIR, GridSpec, random_task

IPC = Path(__file__).parent / "data" / "ipc"
# (folder, problem file) of each task in tests/data/ipc; see the comment at the top of each file
IPC_TASKS = [("satellite", "problem.pddl"), ("satellite", "problem-2.pddl"), ("blocksworld-aima", "problem.pddl"),
             ("blocksworld-aima", "problem-2.pddl"), ("termes", "problem.pddl"), ("termes", "problem-2.pddl"),
             ("mprime", "problem.pddl")]


def ipc_files(folder: str, problem: str = "problem.pddl") -> tuple[Path, Path]:
    return IPC / folder / "domain.pddl", IPC / folder / problem


def ipc_task(folder: str, problem: str = "problem.pddl") -> tuple[Domain, Problem]:
    domain_file, problem_file = ipc_files(folder, problem)
    task_domain = read_domain(domain_file)
    return task_domain, read_problem(problem_file, task_domain)

GOOD_PROBLEM = """\
; a user-written problem: comments and upper case are fine
(define (problem tiny)
  (:domain GRID-REARRANGEMENT)
  (:objects cell11 cell12 - cell cube1 - cube)
  (:init (on cell11 cube1) (on cell12 air))
  (:goal (and (ON cell12 cube1))))
"""


def problem_error(text: str) -> str:
    with pytest.raises(PDDLError) as err:
        parse_problem(text, domain(), "p.pddl")
    return str(err.value)


def domain_error(text: str) -> str:
    with pytest.raises(PDDLError) as err:
        parse_domain(text, "d.pddl")
    return str(err.value)


def test_shipped_domain_is_table_3_1():
    d = domain()
    assert d.name == "grid-rearrangement" and d.constants == {AIR: "content"}
    assert d.predicates == {"on": ("cell", "content")}
    pickplace = d.actions["pickplace"]
    assert pickplace.parameters == (("?from", "cell"), ("?to", "cell"), ("?cube", "cube"))
    assert set(pickplace.precondition) == {("on", "?to", AIR), ("on", "?from", "?cube")}
    assert set(pickplace.add) == {("on", "?from", AIR), ("on", "?to", "?cube")}
    assert set(pickplace.delete) == {("on", "?to", AIR), ("on", "?from", "?cube")}
    assert d.is_subtype("cube", "content") and not d.is_subtype("cell", "content")


@pytest.mark.parametrize("rows, cols, cubes", [(1, 2, 1), (2, 3, 4), (3, 3, 8), (5, 5, 24), (2, 7, 5)])
def test_generated_problem_parses_to_its_states(rows, cols, cubes):
    grid = GridSpec(rows, cols)
    initial, goal = random_task(grid, cubes, np.random.default_rng(rows * cols))
    problem = parse_problem(problem_text(grid, initial, goal), domain(), "gen.pddl")
    assert problem.init == {("on", cell, cube or AIR) for cell, cube in initial.items()}
    assert set(problem.goal) == {("on", cell, cube or AIR) for cell, cube in goal.items()}
    assert sum(t == "cell" for t in problem.objects.values()) == rows * cols
    assert sum(t == "cube" for t in problem.objects.values()) == cubes


def test_generated_pddl_parses_with_unified_planning():
    from unified_planning.io import PDDLReader

    grid = GridSpec(3, 3)
    initial, goal = random_task(grid, 8, np.random.default_rng(1))
    up_problem = PDDLReader().parse_problem_string(domain_text(), problem_text(grid, initial, goal))
    assert len(up_problem.all_objects) == 9 + 8 + 1  # cells, cubes, air
    assert [a.name for a in up_problem.actions] == ["pickplace"]


def test_user_written_problem_with_comments_and_case():
    problem = parse_problem(GOOD_PROBLEM, domain(), "tiny.pddl")
    assert problem.goal == (("on", "cell12", "cube1"),)
    assert problem.goal_lines[("on", "cell12", "cube1")] == 6


@pytest.mark.parametrize("text, expected", [
    ("(define (problem p) (:domain grid-rearrangement)\n  (:objects cell11 - cell\n", "p.pddl:2: '(' is never closed"),
    ("(define (problem p) (:domain grid-rearrangement)\n (:objects cell11 - cell cube1 - cube)\n"
     " (:init (on cell11 air)\n (on cell11 cube1\n (on cell11 air))\n (:goal (and)))", "p.pddl:4: '(' is never closed"),
    ("(define (problem p) (:domain grid-rearrangement)\n (:objects cell11 - cell\n (:init)\n (:goal (and)))",
     "p.pddl:2: '(' is never closed"),
    ("\n)(define (problem p))", "p.pddl:2: unmatched ')'"),
    ("(define (problem p))\n)", "p.pddl:2: unexpected ')' after the end"),
    ("(define (problem p))\n(extra)", "p.pddl:2: unexpected '(' after the end"),
    ("define (problem p)", "p.pddl:1: expected '(' to start the definition"),
    ("", "p.pddl: empty file"),
    ("(define (domain p))", "p.pddl:1: expected (problem NAME)"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell)\n (:init)\n"
     " (:goal (and (onn cell11 air))))",
     "p.pddl:5: unknown predicate 'onn' (declared: on)"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell)\n (:init (on cell11 cube7))\n"
     " (:goal (and)))",
     "p.pddl:4: unknown object 'cube7'"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell cube1 - cube)\n"
     " (:init (on cube1 cell11))\n (:goal (and)))", "p.pddl:4: (on cube1 cell11): 'cube1' is a cube, but argument 1"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell)\n (:init (on cell11))\n"
     " (:goal (and)))",
     "p.pddl:4: 'on' takes 2 argument(s), got 1"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - room)\n (:init)\n (:goal (and)))",
     "p.pddl:3: unknown type 'room'"),
    ("(define (problem p)\n (:domain blocks)\n (:init)\n (:goal (and)))",
     "p.pddl:2: expected (:domain grid-rearrangement)"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects c1 c1 - cell)\n (:init)\n (:goal (and)))",
     "p.pddl:3: object 'c1' is declared twice"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects air - cell)\n (:init)\n (:goal (and)))",
     "p.pddl:3: object 'air' is a constant of the domain"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:init))", "p.pddl:1: the problem has no (:goal"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell)\n (:init)\n"
     " (:goal (not (on cell11 air))))",
     "p.pddl:5: negative goals need (:requirements :negative-preconditions); add it to the domain or the problem"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell)\n (:init)\n"
     " (:goal (and (on cell11 air)\n (not (= cell11 air)))))",
     "p.pddl:6: equality (= …) needs (:requirements :equality)"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:requirements :equality)\n (:objects cell11 - cell)\n"
     " (:init (= cell11 cell11))\n (:goal (and)))", "p.pddl:5: (= …) cannot be part of :init"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:requirements :adl)\n (:init)\n (:goal (and)))",
     "p.pddl:3: requirement ':adl' is not supported; dmptamp reads STRIPS domains with :strips, :typing, :equality "
     "and :negative-preconditions"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell11 - cell)\n (:init)\n"
     " (:goal (or (on cell11 air))))", "p.pddl:5: 'or' is not supported"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:objects cell-1! - cell)\n (:init)\n (:goal (and)))",
     "p.pddl:3: 'cell-1!' is not a valid object name"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:goals (and)))",
     "p.pddl:3: unknown problem section ':goals'"),
    ("(define (problem p)\n (:domain grid-rearrangement)\n (:init)\n (:init)\n (:goal (and)))",
     "p.pddl:4: ':init' appears twice"),
])
def test_bad_problem_says_file_line_and_what(text, expected):
    assert problem_error(text).startswith(expected)


DOMAIN_HEAD = "(define (domain d)\n (:requirements :strips :typing)\n (:types cell)\n (:predicates (p ?c - cell))\n"


def head(*requirements: str) -> str:
    """DOMAIN_HEAD with more requirements declared."""
    return DOMAIN_HEAD.replace(":typing", " ".join([":typing", *requirements]))


@pytest.mark.parametrize("text, expected", [
    ("(define (domain d)\n (:requirements :strips :fluents))", "d.pddl:2: requirement ':fluents' is not supported"),
    (DOMAIN_HEAD + " (:action a :parameters (?c - cell) :precondition (q ?c) :effect (p ?c)))",
     "d.pddl:5: unknown predicate 'q'"),
    (DOMAIN_HEAD + " (:action a :parameters (?c - cell) :precondition (p ?d) :effect (p ?c)))",
     "d.pddl:5: unknown variable '?d' in (p …); declare it in :parameters"),
    (DOMAIN_HEAD + " (:action a :parameters (?c - room) :effect (p ?c)))", "d.pddl:5: unknown type 'room'"),
    (DOMAIN_HEAD + " (:action a :parameters (?c - cell) :effect (when (p ?c) (p ?c))))",
     "d.pddl:5: 'when' is not supported"),
    (DOMAIN_HEAD + " (:action a :parameters (?c - cell) :cost 1))", "d.pddl:5: unexpected ':cost' in action 'a'"),
    (DOMAIN_HEAD + " (:action a :parameters (c - cell)))", "d.pddl:5: expected a variable like ?x"),
    ("(define (domain d)\n (:types a - b\n b - a))", "d.pddl:2: type 'a' is its own supertype"),
    ("(define (domain d)\n (:functions (f)))", "d.pddl:2: ':functions' is not supported"),
    # :negative-preconditions and :equality are read only where declared
    (DOMAIN_HEAD + " (:action a :parameters (?c - cell)\n  :precondition (and (p ?c)\n (not (p ?c))) :effect (p ?c)))",
     "d.pddl:7: negative preconditions need (:requirements :negative-preconditions); add it to the domain"),
    (DOMAIN_HEAD + " (:action a :parameters (?c ?d - cell)\n  :precondition (= ?c ?d) :effect (p ?c)))",
     "d.pddl:6: equality (= …) needs (:requirements :equality); add it to the domain"),
    (DOMAIN_HEAD + " (:action a :parameters (?c ?d - cell)\n  :precondition (not (= ?c ?d)) :effect (p ?c)))",
     "d.pddl:6: equality (= …) needs (:requirements :equality)"),
    (head(":equality") + " (:action a :parameters (?c ?d - cell) :effect (= ?c ?d)))",
     "d.pddl:5: (= …) cannot be an effect"),
    (head(":equality") + " (:action a :parameters (?c - cell) :precondition (= ?c)))",
     "d.pddl:5: '=' takes 2 argument(s), got 1"),
    (head(":equality") + " (:action a :parameters (?c - cell) :precondition (= ?c ?e)))",
     "d.pddl:5: unknown variable '?e' in (= …)"),
    (head(":negative-preconditions") + " (:action a :parameters (?c - cell) :precondition (not (not (p ?c)))))",
     "d.pddl:5: expected an atom, got '(not …)'"),
    (head(":negative-preconditions") + " (:action a :parameters (?c - cell) :precondition (not (p ?c) (p ?c))))",
     "d.pddl:5: (not …) takes exactly one atom"),
    (head(":negative-preconditions") + " (:action a :parameters (?c - cell) :precondition (not (or (p ?c) (p ?c)))))",
     "d.pddl:5: 'or' is not supported"),
    (head(":equality", ":negative-preconditions") + " (:action a :parameters (?c - cell) :precondition "
     "(forall (?d - cell) (p ?d))))", "d.pddl:5: 'forall' is not supported"),
])
def test_bad_domain_says_file_line_and_what(text, expected):
    assert domain_error(text).startswith(expected)


def test_missing_file_is_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read .*nothing.pddl"):
        read_domain(tmp_path / "nothing.pddl")


def test_deeply_nested_files_are_refused_not_crashed():
    from dmptamp.task.sexpr import MAX_DEPTH, read_sexpr

    deep = "(define " + "(and " * (MAX_DEPTH + 50) + ")" * (MAX_DEPTH + 51)
    with pytest.raises(PDDLError, match="nested more than"):
        read_sexpr(deep, "deep.pddl")
    unclosed = "(" * 3000
    with pytest.raises(PDDLError, match="nested more than"):
        read_sexpr(unclosed, "unclosed.pddl")


@pytest.mark.parametrize("folder, problem", IPC_TASKS)
def test_ipc_tasks_are_read(folder, problem):
    task_domain, task = ipc_task(folder, problem)
    assert task_domain.requirements & {":equality", ":negative-preconditions"}
    assert task.init and (task.goal or task.goal_negative)


def test_ipc_schemas_keep_negative_preconditions_and_inequalities_apart():
    satellite, problem = ipc_task("satellite")
    assert satellite.requirements == {":strips", ":equality", ":typing"}
    turn_to = satellite.actions["turn_to"]
    assert turn_to.precondition == (("pointing", "?s", "?d_prev"),)  # the positive atoms, as before
    assert turn_to.distinct == (("?d_new", "?d_prev"),) and turn_to.equal == () and turn_to.negative_precondition == ()
    assert problem.objects["star0"] == "direction"  # names are lower-cased
    blocks, _ = ipc_task("blocksworld-aima")
    assert blocks.actions["move"].distinct == (("?b", "?x"), ("?b", "?y"), ("?x", "?y"))
    termes, problem = ipc_task("termes")
    assert termes.requirements == {":typing", ":negative-preconditions"}
    assert termes.actions["place-block"].negative_precondition == (("is-depot", "?bpos"),)
    assert termes.actions["remove-block"].negative_precondition == (("has-block",),)
    assert problem.goal_negative == (("has-block",),) and ("has-block",) not in problem.goal
    lines = (IPC / "termes" / "problem.pddl").read_text().splitlines()
    assert lines[problem.goal_negative_lines[("has-block",)] - 1].strip() == "(not (has-block))"
    assert lines[problem.goal_lines[("height", "pos-2-1", "n2")] - 1].strip() == "(height pos-2-1 n2)"
    mprime, _ = ipc_task("mprime")
    assert mprime.actions["drink"].distinct == (("?n1", "?n2"),)


def test_an_ipc_domain_without_its_requirement_is_refused_at_the_line():
    text = (IPC / "termes" / "domain.pddl").read_text()
    stripped = text.replace("(:requirements :typing :negative-preconditions)", "(:requirements :typing)")
    assert stripped != text
    line = next(i for i, x in enumerate(text.splitlines(), start=1) if "(not (IS-DEPOT ?bpos))" in x)
    with pytest.raises(PDDLError, match=f"^termes.pddl:{line}: negative preconditions need "
                                        r"\(:requirements :negative-preconditions\)"):
        parse_domain(stripped, "termes.pddl")
    text = (IPC / "satellite" / "domain.pddl").read_text()
    line = next(i for i, x in enumerate(text.splitlines(), start=1) if "(not (= ?d_new ?d_prev))" in x)
    with pytest.raises(PDDLError, match=f"^satellite.pddl:{line}: equality .* needs \\(:requirements :equality\\)"):
        parse_domain(text.replace(":strips :equality :typing", ":strips :typing"), "satellite.pddl")


def test_the_problem_may_declare_negative_goals():
    text = GOOD_PROBLEM.replace("(:goal (and (ON cell12 cube1))))",
                                "(:requirements :negative-preconditions :equality)\n"
                                "  (:goal (and (ON cell12 cube1) (not (on cell11 cube1)) (not (= cell11 cell12)))))")
    problem = parse_problem(text, domain(), "tiny.pddl")
    assert problem.goal == (("on", "cell12", "cube1"),) and problem.goal_negative == (("on", "cell11", "cube1"),)
    assert problem.goal_distinct == (("cell11", "cell12"),)
    assert problem.goal_negative_lines == {("on", "cell11", "cube1"): 7}
    assert set(problem.goal_lines) == {("on", "cell12", "cube1")}
