"""The public API: `__all__` is what exists, `import dmptamp` needs no MuJoCo, and the README's
Python examples run exactly as they stand there."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dmptamp

ROOT = Path(__file__).resolve().parents[1]


def readme_examples() -> list[str]:
    """The ```python blocks of the README's "Python API" section, verbatim."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def python(code: str, cache: Path) -> subprocess.CompletedProcess:
    """Run `code` in a fresh interpreter from the repository root, with `cache` as the policy cache."""
    env = {"PATH": "/usr/bin:/bin", "DMPTAMP_CACHE": str(cache), "HOME": str(cache), "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def cache(tmp_path_factory, reduced_policy) -> Path:
    """A policy cache holding the session's reduced policy (trained with the thesis' DMP and r_c* settings)."""
    folder = tmp_path_factory.mktemp("policy-cache")
    reduced_policy.save(folder / "policy.npz")
    return folder


def test_all_names_exist_and_nothing_public_is_left_out():
    assert len(dmptamp.__all__) == len(set(dmptamp.__all__))
    for name in dmptamp.__all__:
        assert getattr(dmptamp, name) is not None, name
    public = {n for n in vars(dmptamp) if not n.startswith("_") and not isinstance(getattr(dmptamp, n), type(dmptamp))}
    assert public - {"annotations", "importlib", "TYPE_CHECKING", "Any"} <= set(dmptamp.__all__)
    with pytest.raises(AttributeError, match="no attribute 'Simulator'"):
        dmptamp.Simulator  # noqa: B018


def test_importing_the_package_loads_no_simulator_until_one_is_asked_for():
    code = ("import sys, dmptamp; assert 'mujoco' not in sys.modules and 'mink' not in sys.modules;"
            " dmptamp.Simulation; assert 'mujoco' in sys.modules; print(dmptamp.SimSettings.__module__)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "dmptamp.sim.settings"


def test_the_readme_has_both_examples():
    blocks = readme_examples()
    assert len(blocks) == 2
    assert 'assert "mujoco" not in sys.modules' in blocks[0] and "dmptamp.simulate(" in blocks[1]


def test_readme_example_a_plans_and_grounds_without_mujoco(cache):
    done = python(readme_examples()[0], cache)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("4 actions")                       # the swap needs a detour: 3 + 1 actions
    assert len(lines) == 5 and all(line.startswith("pickplace ") for line in lines[1:])


def test_readme_example_b_simulates_a_task_file(cache):
    done = python(readme_examples()[1], cache)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0] == "completed: True, 4 actions, 0 replans"


def test_ground_plan_follows_the_plan_from_where_each_action_ends(reduced_policy):
    task = dmptamp.read_task(ROOT / "examples" / "swap.toml")
    plan = dmptamp.plan(task)
    grounded = dmptamp.ground_plan(task, plan.actions, reduced_policy)
    assert [g.action for g in grounded] == plan.actions
    start = dmptamp.start_pose(task.layout, task.initial)
    assert np.allclose(grounded[0].pick.positions[0], start)
    for before, after in zip(grounded, grounded[1:], strict=False):
        assert np.allclose(after.pick.positions[0], before.place.positions[-1])   # a path starts where the last ended
    for g in grounded:   # each place ends on its target cell, within the DMP's goal deviation d_g (Fig. 3.5)
        assert np.linalg.norm(g.place.positions[-1][:2] - task.layout.xy(g.action.target)) < 1e-3
    data = grounded[0].to_json()
    assert set(data) == {"action", "pick", "place"} and np.array(data["pick"]["positions"]).shape == (201, 3)


def test_the_plan_result_serialises_as_the_cli_does():
    task = dmptamp.read_task(ROOT / "examples" / "swap.toml")
    data = dmptamp.plan(task).to_json()
    assert data["length"] == len(data["plan"]) == 4 and data["planner"] == "fd"
    assert set(data["seconds"]) == {"translate", "search", "wall"}


def test_cached_policy_trains_and_saves_when_missing_and_keeps_a_foreign_file(tmp_path, monkeypatch, reduced_policy):
    import dmptamp.api

    calls = []   # (dmptamp.api imported above: the package loads it on first use of a name, not yet if this is first)
    monkeypatch.setattr(dmptamp.api, "train_policy",
                        lambda config=None, *, seed=0: calls.append(seed) or reduced_policy)
    path = tmp_path / "p.npz"
    assert dmptamp.cached_policy(path, seed=4) is reduced_policy and calls == [4] and path.exists()
    loaded = dmptamp.cached_policy(path)                     # now it is there: loaded, not trained
    assert calls == [4] and np.allclose(loaded.theta(0.5, 1.0), reduced_policy.theta(0.5, 1.0))
    foreign = tmp_path / "foreign.npz"
    foreign.write_bytes(b"not a policy")
    assert dmptamp.cached_policy(foreign) is reduced_policy and foreign.read_bytes() == b"not a policy"


def test_the_usage_guides_gymnasium_example_runs(cache):
    text = (ROOT / "docs" / "gymnasium.md").read_text(encoding="utf-8")
    [block] = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    done = python(block, cache)
    assert done.returncode == 0, done.stderr
    first, second = done.stdout.splitlines()
    assert first.startswith("success True after ") and second.startswith("cost ") and second.endswith("collision False")


def test_arguments_of_the_wrong_kind_are_the_package_s_one_line_errors(reduced_policy, tmp_path):
    """A hostile tester's calls that raised AttributeError, TypeError or ValueError from deep inside."""
    from dmptamp.errors import InputError

    task = dmptamp.Task.on_grid(3, 3, initial={"cell11": "a"}, goal={"cell12": "a"})
    spec = dmptamp.ExperimentSpec.of(runs=1)
    calls = [(lambda: dmptamp.plan(None), "plan takes a Task or a StackTask"),
             (lambda: dmptamp.plan("task.toml"), "got str"),
             (lambda: dmptamp.load_policy(3), "is a path"),
             (lambda: dmptamp.train_policy("config.toml"), "config is a dmptamp.Config"),
             (lambda: dmptamp.ground_plan(task, ["pickplace cell11 cell12 a"], reduced_policy), "the plan's actions"),
             (lambda: dmptamp.ground_plan(task, dmptamp.plan(task).actions, None), "takes a Policy"),
             (lambda: dmptamp.experiment(reduced_policy, spec, json=str(tmp_path)), "it is a directory"),
             (lambda: dmptamp.read_task(None), "the task file's path")]
    for call, words in calls:
        with pytest.raises(InputError, match=re.escape(words)):
            call()


def test_a_grid_task_s_arguments_are_checked_before_its_cells_are_made():
    """Task.on_grid(10**6, 10**6) took 24 GB before it was killed; wrong kinds were TypeErrors or IndexErrors."""
    from dmptamp.errors import InputError

    one = {"cell11": "a"}
    for kwargs, words in (({"rows": 10**6, "cols": 10**6}, "the planners handle at most"),
                          ({"rows": "2", "cols": 3}, "rows is a whole number"),
                          ({"rows": 2.5, "cols": 3}, "rows is a whole number"),
                          ({"rows": 3, "cols": 3, "pitch": (0.1,)}, "two lengths in metres"),
                          ({"rows": 3, "cols": 3, "cube": None}, "two lengths in metres")):
        with pytest.raises(InputError, match=words):
            dmptamp.Task.on_grid(initial=one, goal=one, **kwargs)
    with pytest.raises(InputError, match="map cells to cubes"):
        dmptamp.Task.on_grid(3, 3, initial=["cell11"], goal=one)
    numpy_kinds = dmptamp.Task.on_grid(np.int64(3), 3, initial=one, goal=one, pitch=np.array([0.1, 0.15]))
    assert type(numpy_kinds.grid.rows) is int and numpy_kinds.grid.v_y == 0.15   # numpy's numbers, as before


def test_ground_plan_says_an_action_is_not_applicable_before_grounding_it(reduced_policy):
    """An action onto an occupied cell was refused by its r_c (the cube there in the way), not as inapplicable."""
    from dmptamp.errors import InvalidPlanError
    from dmptamp.task.strips import Action

    task = dmptamp.Task.on_grid(3, 3, initial={"cell11": "a", "cell12": "b"}, goal={"cell13": "a", "cell12": "b"})
    with pytest.raises(InvalidPlanError, match="is not applicable: cell12 is not an empty cell"):
        dmptamp.ground_plan(task, [Action.parse("pickplace cell11 cell12 a")], reduced_policy)

