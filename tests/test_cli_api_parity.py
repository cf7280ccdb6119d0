"""The command line is a layer over the Python API: `dmptamp run`'s and `dmptamp sweep`'s options are the
API's parameters (`ExperimentSpec.of`'s run options, `StackSpec`'s fields, `experiment`'s and `sweep`'s
keywords), by the same names ('-' written '_'), with the same defaults; `simulate` takes the same names."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re

import pytest

import dmptamp
from dmptamp.api_checks import RUN_OPTIONS, TOWER_OPTIONS
from dmptamp.cli import build_parser
from dmptamp.experiments.spec import OPTION_CHECKS, ExperimentSpec, FaultSpec, ScenarioSpec, TaskSource
from dmptamp.experiments.stacking import StackSpec

# what the command line has that the API takes in another form: a path where the API takes a Policy; a
# window, which a script does not open; --scene, which the API says by the spec's type (StackSpec or not)
CLI_ONLY = {"policy", "viewer", "scene"}
API_ONLY = {"task_file"}   # the file a task was read from, for the JSON: the command line's --task


def subparser(name: str) -> argparse.ArgumentParser:
    [sub] = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices[name]


def options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    return {a.dest: a for a in parser._actions if a.option_strings and a.dest != "help"}


def keywords(function) -> set[str]:
    return {p.name for p in inspect.signature(function).parameters.values() if p.kind is p.KEYWORD_ONLY}


def api_run_options() -> set[str]:
    return set(OPTION_CHECKS) | keywords(dmptamp.experiment) | {f.name for f in dataclasses.fields(StackSpec)}


def test_every_run_option_is_an_api_parameter_of_the_same_name_and_back():
    cli = set(options(subparser("run")))
    assert cli - CLI_ONLY == api_run_options() - API_ONLY


def test_every_sweep_option_is_a_parameter_of_the_api_sweep():
    cli = set(options(subparser("sweep"))) | {"file"}
    assert cli - CLI_ONLY == keywords(dmptamp.sweep) | {"file"}


def test_the_report_command_is_the_api_report():
    assert set(options(subparser("report"))) | {"run_dir"} == {p for p in inspect.signature(dmptamp.report).parameters}


def test_simulate_takes_the_run_options_by_their_names():
    assert keywords(dmptamp.simulate) - {"max_actions", "options"} <= set(options(subparser("run")))
    assert set(RUN_OPTIONS) <= set(OPTION_CHECKS) and set(TOWER_OPTIONS) <= set(RUN_OPTIONS)
    with pytest.raises(dmptamp.InputError, match="fault_rate: not an option of simulate"):
        dmptamp.simulate(dmptamp.Task.on_grid(3, 3, initial={"cell11": "a"}, goal={"cell12": "a"}),
                         dmptamp.Policy.__new__(dmptamp.Policy), fault_rate=0.1)


def api_defaults() -> dict[str, object]:
    """Each run option's default in the API: the spec's parts' fields by their flat names."""
    spec, parts = ExperimentSpec(), {"source": TaskSource(), "faults": FaultSpec(), "scenario": ScenarioSpec()}
    flat = {"rows": ("source", "rows"), "cols": ("source", "cols"), "cubes": ("source", "cubes"),
            "vary_sizes": ("source", "vary_sizes"), "pitch": ("source", "pitch"), "faults": ("faults", "rate"),
            "fault_kinds": ("faults", "kinds"), "dynamic": ("scenario", "kinds"), "dynamic_rate": ("scenario", "rate"),
            "reactive": ("scenario", "reactive"), "detour": ("scenario", "detour")}
    defaults = {name: getattr(parts[part], field) for name, (part, field) in flat.items()}
    defaults |= {f.name: getattr(spec, f.name) for f in dataclasses.fields(spec) if f.name not in parts}
    defaults |= {f"stack_{f.name}": f.default for f in dataclasses.fields(StackSpec)}
    return defaults


def test_the_run_options_defaults_are_the_apis():
    """A default given to argparse equals the API's; one left None (so that the command can tell it was not
    given) names the API's default in its help."""
    api = api_defaults()
    checked = 0
    for dest, action in options(subparser("run")).items():
        default = api.get(dest, api.get(f"stack_{dest}"))
        if dest not in api and f"stack_{dest}" not in api or dest in ("runs", "cubes", "task"):
            continue   # runs: 20, or 1 with --task; cubes: all cells but one; task: none
        if action.default is not None and not isinstance(action, argparse._StoreTrueAction):
            assert action.default == default, dest
        elif isinstance(action, argparse._StoreTrueAction):
            assert default is False, dest
        elif isinstance(default, bool):
            on = "on" if default else "off"
            assert f"(default {on})" in action.help, (dest, action.help)
        elif isinstance(default, tuple) and default and all(isinstance(v, str) for v in default):
            assert "default: " + " ".join(default) in action.help, (dest, action.help)
        elif isinstance(default, tuple):
            shown = " ".join(f"{v:.2f}" for v in default)
            assert f"(default {shown}" in action.help or not default, (dest, action.help)
        else:
            assert re.search(rf"\(default {re.escape(str(default))}\b", action.help), (dest, action.help)
        checked += 1
    assert checked >= 15
    assert subparser("run").get_default("default_runs") == ExperimentSpec().runs


@pytest.mark.parametrize("options, words", [
    (dict(runs=0), "runs must be a whole number"), (dict(runs="2"), "runs must be a whole number"),
    (dict(seed=-1), "seed must be a whole number ≥ 0"), (dict(feedback="off"), "feedback must be True or False"),
    (dict(fault_kinds="slip"), "fault_kinds must be a list"), (dict(places="4"), "places and blocks are whole"),
    (dict(fault_kinds=("turn",)), "faults between stacks are slip, nudge, move"),
])
def test_a_stack_spec_checks_its_fields_as_the_command_line_does(options, words):
    with pytest.raises(dmptamp.InputError, match=words):
        StackSpec(**options)


@pytest.mark.parametrize("kwargs, words", [
    (dict(runs=3), "runs: not an option of simulate"), (dict(pitch=(0.1, 0.065)), "pitch: not an option"),
    (dict(max_actions="5"), "max_actions is a whole number"), (dict(max_actions=0), "max_actions is a whole"),
])
def test_simulate_refuses_what_is_not_its_option_before_anything_runs(kwargs, words):
    task = dmptamp.Task.on_grid(3, 3, initial={"cell11": "a"}, goal={"cell12": "a"})
    with pytest.raises(dmptamp.InputError, match=words):
        dmptamp.simulate(task, dmptamp.Policy.__new__(dmptamp.Policy), **kwargs)
