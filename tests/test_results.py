"""`dmptamp.results.load`: a run's JSON, its journal and a sweep's folder as DataFrames, and what it refuses."""

from __future__ import annotations

import json

import pytest

import dmptamp
from dmptamp.errors import InputError


@pytest.fixture(scope="module")
def run_json(tmp_path_factory, reduced_policy):
    out = tmp_path_factory.mktemp("results") / "run.json"
    outcome = dmptamp.experiment(reduced_policy, dmptamp.ExperimentSpec.of(runs=2, seed=5, faults=0.3), json=out)
    return out, outcome


def test_a_run_json_and_its_journal_give_the_same_tables(run_json):
    path, outcome = run_json
    tables = dmptamp.results.load(path)
    assert list(tables.runs.run) == [0, 1] and list(tables.runs.completed) == [r["completed"] for r in
                                                                                outcome.data["runs"]]
    assert len(tables.actions) == outcome.totals.actions.actions
    assert tables.actions.success.sum() == outcome.totals.actions.succeeded
    assert {"pick.r_c", "place.r_L", "tracking.max_mm", "step"} <= set(tables.actions.columns)
    assert (tables.events.type == "fault").sum() == outcome.totals.faults.faults_injected
    journal = dmptamp.results.load(path.with_name("run.json.jsonl"))
    assert journal.runs.sort_values("run").reset_index(drop=True)[["run", "seed", "completed"]].equals(
        tables.runs[["run", "seed", "completed"]])
    torn = path.with_name("torn.jsonl")
    torn.write_text(path.with_name("run.json.jsonl").read_text()[:-20])   # interrupted while writing the last run
    assert len(dmptamp.results.load(torn).runs) == 1


def test_what_is_no_result_is_refused_in_one_line(tmp_path):
    (tmp_path / "a.json").write_text("{not json")
    (tmp_path / "b.json").write_text(json.dumps({"seed": 0}))
    (tmp_path / "folder").mkdir()
    (tmp_path / "c.jsonl").write_text('{"format": "dmptamp-journal/2"}\n{"index": 0}\n{"index": 1, "run": {}}\n')
    (tmp_path / "d.jsonl").write_text('{"index": 0, "run": {}}\n')
    (tmp_path / "e.jsonl").write_text('{"format": "dmptamp-journal/2"}\n' + '{"index": 0, "run": {}}\n' * 2)
    (tmp_path / "f.json").write_text(json.dumps({"runs": [1, "x", None]}))
    (tmp_path / "g.json").write_text("[" * 100_000 + "]" * 100_000)
    for name, reason in (("a.json", "is not JSON"), ("b.json", "no list 'runs'"), ("folder", "without summary.json"),
                         ("c.jsonl", "line 2: not a journaled run"), ("missing.json", "no such file"),
                         ("d.jsonl", "does not start with a dmptamp journal's header"), ("e.jsonl", "in it twice"),
                         ("f.json", "not a run"), ("g.json", "nested deeper")):
        with pytest.raises(InputError, match=reason) as refused:
            dmptamp.results.load(tmp_path / name)
        assert "\n" not in str(refused.value)


def test_every_option_of_run_is_a_name_of_the_python_api():
    """`dmptamp run`'s options are `ExperimentSpec.of`'s options and `experiment`'s keywords, by the same names
    ('-' → '_'); what only a command line has, or only towers have yet, is listed here."""
    import dataclasses
    import inspect

    from dmptamp.experiments.spec import _PARTS, ExperimentSpec
    from test_cli_reference import _commands

    spec = {f.name for f in dataclasses.fields(ExperimentSpec)} - set(_PARTS)
    spec |= {key for _, keys in _PARTS.values() for key in keys}
    keywords = set(inspect.signature(dmptamp.experiment).parameters) - {"policy", "spec"}
    command_line_only = {"policy",    # the API takes a Policy (load_policy, cached_policy)
                         "viewer"}    # a window
    towers_only = {"scene", "places", "blocks", "feedback"}   # towers run through `simulate` in the API
    options = {a.dest for a in _commands()["run"]._actions if a.option_strings and a.dest != "help"}
    assert options - spec - keywords - command_line_only - towers_only == set()
    assert spec & keywords == set()


def test_the_api_checks_its_arguments_as_the_command_line_does(tmp_path, reduced_policy):
    spec = dmptamp.ExperimentSpec.of
    for options, reason in ((dict(vary_sizes="no"), "vary_sizes must be True or False"),
                            (dict(faults=True), "faults must be a probability"), (dict(fualts=0.2), "unknown"),
                            (dict(rows=30, cols=30, cubes=800), "cubes must be"), (dict(rows=12, cols=12), "144 cells"),
                            (dict(fault_kinds="slip"), "a list of fault kinds"), (dict(runs=10**12), "runs must be")):
        with pytest.raises(InputError, match=reason):
            spec(**options)
    ok = spec(runs=1)
    for kwargs, reason in ((dict(workers="2"), "workers is a whole number"), (dict(ray=True), "ray is"),
                           (dict(json=tmp_path / "x", video=tmp_path / "x"), "it would be overwritten"),
                           (dict(json=tmp_path / "y.json", video=tmp_path / "y.json.jsonl"), "it would be overwritten"),
                           (dict(json=tmp_path / "z.json", resume=True, figures=tmp_path / "f"), "figures need")):
        with pytest.raises(InputError, match=reason):
            dmptamp.experiment(reduced_policy, ok, **kwargs)
    with pytest.raises(InputError, match="takes a Policy"):
        dmptamp.experiment("policy.npz", ok)


def test_a_sweep_folder_is_read_as_its_summary_says_and_a_stale_cell_is_refused(tmp_path, reduced_policy):
    sweep = tmp_path / "s.toml"
    sweep.write_text("[sweep]\nruns = 1\nseed = 0\n[base]\nfaults = 0.6\n[vary]\ncubes = [6, 7]\n")
    out = tmp_path / "out"
    result = dmptamp.sweep(sweep, reduced_policy, out=out)
    events = dmptamp.results.load(out).events
    assert set(events.cubes) == {6, 7}                        # the cell's varied option, never an event's own
    assert "event.cubes" in events.columns or events.empty
    assert len(dmptamp.results.load(out).runs) == len(result.summary["cells"]) == 2
    three, before = tmp_path / "three.toml", (out / "summary.json").read_bytes()
    three.write_text("[sweep]\nruns = 1\nseed = 0\n[base]\nfaults = 0.6\n[vary]\ncubes = [6, 7, 8]\n")
    with pytest.raises(InputError, match=r"holds the results of another sweep \(its vary differ\)"):
        dmptamp.sweep(three, reduced_policy, out=out)           # replaced its cells and summary before
    assert (out / "summary.json").read_bytes() == before
    one = tmp_path / "one.toml"
    one.write_text("[sweep]\nruns = 1\nseed = 0\n[vary]\nfaults = [0.1]\n")
    with pytest.raises(InputError, match="cell-02.json of another sweep"):
        dmptamp.sweep(one, reduced_policy, out=out)
    (out / "cell-02.json").unlink()
    with pytest.raises(InputError, match="cell-02.json is missing"):
        dmptamp.results.load(out)
